"""The channel between the drones (``communication``): what a drone holds of its neighbours.

With ``controller.coupling: distributed`` each drone forms its own formation error from messages
(``docs/scenarios.md``, "communication"); this module carries them, on both backends: the
:class:`Channel` on numpy arrays (vectorised over the edges) and :func:`exchange`, its loops for
the compiled kernel. Both do, once per control step ``c`` and before the controller computes:

- **send**: on its send steps (``c`` a multiple of ``every``) drone ``j`` broadcasts
  ``m_j = [X_tilde_j, X_tilde_dot_j, a_j]`` (9 values: its measured tracking error
  ``X_meas - X_d`` and its rate, and ``a_j`` its coupled acceleration ``X_tilde_ddot_j`` of the
  previous control step). The tracking error, not the position: a delayed message is then free
  of the reference's motion since it was sent;
- **deliver**: over each edge (receiver ``i`` hears sender ``j``: ``h_ij != 0``), the message
  sent at step ``s`` arrives at step ``s + k`` unless it is lost; the receiver holds the newest
  message that arrived (with a constant delay they arrive in order, so that is the one that
  just did). Whether it arrives is time-only random: one flag per control step and edge, drawn
  in blocks with the other time-only inputs (:class:`ppfc_mj.sim.parts.Inputs`), from its own
  generator ``default_rng([seed, COMM_STREAM])``; the flag of step ``c`` decides the message
  arriving at ``c``;
- **start-up**: at step 0 every drone holds its neighbours' step-0 messages (a handshake
  before take-off), whatever the delay and the loss;
- **received**: ``received_i = sum_j h_ij m_ij`` ``(n, 9)``, over the messages ``m_ij`` that
  drone ``i`` holds (``h_ij < 0``: minus the edge weight), what the controller gets
  (``Measurement.received``; the compiled ``compute``'s ``received``);
- **age**: ``age_i = max_j (c - s_ij) T``, ``s_ij`` the send step of the message held, ``T``
  the control period; 0 for a drone that hears no one (the world series ``comm_age``).

Memory: the messages sent over the last ``k + 1`` control steps (``(k + 1, n, 9)``, a ring)
and one held message per edge: ``O(edges + n k)``. With ``controller.coupling: distributed`` and
no ``communication`` block the same code runs with a perfect channel (``k = 0``, every step, no
loss), where ``received`` is exactly the neighbours' current values.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppfc_mj.lawkit import compiled_part

__all__ = ["ChannelSpec", "Channel", "exchange", "COMM_STREAM", "MESSAGE"]

COMM_STREAM = 0x636F6D6D  # "comm": the arrival flags' generator is default_rng([seed, this])
MESSAGE = 9  # values per message: X_tilde, X_tilde_dot, a (3 each)


@dataclass(frozen=True, eq=False)
class ChannelSpec:
    """The channel of a run, built from the topology and the ``communication`` block.

    Attributes:
        n_drones: drones of the formation.
        receiver, sender: ``(E,)`` the edges, ordered by receiver then sender: one for each
            off-diagonal ``h_ij != 0`` of ``H``.
        weight: ``(E,)`` ``h_ij`` of each edge (``-a_ij``).
        delay_steps: ``k``, the delay in control periods.
        every: control steps between two messages of a drone (``control_rate / rate``).
        loss: probability that a message is lost.
        period: the control period, s.
    """

    n_drones: int
    receiver: np.ndarray
    sender: np.ndarray
    weight: np.ndarray
    period: float
    delay_steps: int = 0
    every: int = 1
    loss: float = 0.0

    @classmethod
    def of(
        cls, h: np.ndarray, period: float, delay_steps: int = 0, every: int = 1,
        loss: float = 0.0,
    ) -> ChannelSpec:  # fmt: skip
        """The channel over the edges of ``H = Lap + B`` (``Topology.coupling``);
        ``delay_steps = 0``, ``every = 1``, ``loss = 0``: the perfect channel."""
        h = np.asarray(h, dtype=float)
        off = h - np.diag(np.diag(h))
        receiver, sender = np.nonzero(off)  # row-major: by receiver, then sender
        return cls(
            h.shape[0], receiver.astype(np.int64), sender.astype(np.int64),
            off[receiver, sender].astype(float), float(period), int(delay_steps), int(every),
            float(loss),
        )  # fmt: skip

    @property
    def n_edges(self) -> int:
        return int(self.receiver.shape[0])

    @property
    def ptr(self) -> np.ndarray:
        """``(n + 1,)``: the edges of receiver ``i`` are ``ptr[i] .. ptr[i + 1] - 1``."""
        counts = np.bincount(self.receiver, minlength=self.n_drones)
        return np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)

    @property
    def lossy(self) -> bool:
        return self.loss > 0.0

    @property
    def perfect(self) -> bool:
        return self.delay_steps == 0 and self.every == 1 and not self.lossy


class Channel:
    """The channel on numpy arrays (the module docstring says what one step does).

    Attributes:
        received: ``(n, 9)`` ``sum_j h_ij m_ij`` after the last :meth:`exchange`.
        age: ``(n, 1)`` s, the age of the oldest message each drone holds.
    """

    def __init__(self, spec: ChannelSpec) -> None:
        self.spec = spec
        n, e = spec.n_drones, spec.n_edges
        self.sent = np.zeros((spec.delay_steps + 1, n, MESSAGE))  # ring: step c in c % (k + 1)
        self.held = np.zeros((e, MESSAGE))
        self.held_step = np.zeros(e, dtype=np.int64)  # the send step of the held message
        self.received = np.zeros((n, MESSAGE))
        self.age = np.zeros((n, 1))

    def exchange(
        self, c: int, message: np.ndarray, arrived: np.ndarray | None = None
    ) -> np.ndarray:
        """Control step ``c``: send ``message`` ``(n, 9)`` (on a send step), deliver what
        arrives (``arrived``: ``(E,)`` this step's flags, ``None``: no loss) and return
        ``received`` ``(n, 9)``."""
        s, k = self.spec, self.spec.delay_steps
        if c % s.every == 0:
            self.sent[c % (k + 1)] = message
        if c == 0:  # the handshake: every neighbour's step-0 message
            self.held[:] = self.sent[0][s.sender]
            self.held_step[:] = 0
        elif c >= k and (c - k) % s.every == 0:
            new = slice(None) if arrived is None else np.asarray(arrived, dtype=bool)
            self.held[new] = self.sent[(c - k) % (k + 1)][s.sender[new]]
            self.held_step[new] = c - k
        self.received[:] = 0.0
        np.add.at(self.received, s.receiver, s.weight[:, None] * self.held)
        self.age[:] = 0.0
        np.maximum.at(self.age[:, 0], s.receiver, (c - self.held_step) * s.period)
        return self.received


@compiled_part
def exchange(c, pos, x_d, vel, v_d, accel, arrived, par, ptr, sender, weight, sent, held,
             held_step, received, age, period):  # fmt: skip
    """:meth:`Channel.exchange` for the kernel: the message of drone ``j`` is made here from
    its measured ``pos``, ``vel``, desired ``x_d``, ``v_d`` and last coupled acceleration
    ``accel`` (``(n, 3)`` each); ``par = [active, k, every, lossy]``; ``arrived`` this step's
    flags (1.0: arrives; read only when lossy); the rest :class:`Channel`'s arrays."""
    k, every, lossy = par[1], par[2], par[3] != 0
    n = ptr.shape[0] - 1
    if c % every == 0:
        slot = sent[c % (k + 1)]
        for j in range(n):
            for q in range(3):
                slot[j, q] = pos[j, q] - x_d[j, q]
                slot[j, 3 + q] = vel[j, q] - v_d[j, q]
                slot[j, 6 + q] = accel[j, q]
    if c == 0:  # the handshake
        for e in range(sender.shape[0]):
            for q in range(held.shape[1]):
                held[e, q] = sent[0, sender[e], q]
            held_step[e] = 0
    elif c >= k and (c - k) % every == 0:
        src = sent[(c - k) % (k + 1)]
        for e in range(sender.shape[0]):
            if lossy and arrived[e] == 0.0:
                continue
            for q in range(held.shape[1]):
                held[e, q] = src[sender[e], q]
            held_step[e] = c - k
    for i in range(n):
        oldest = 0.0
        for q in range(received.shape[1]):
            received[i, q] = 0.0
        for e in range(ptr[i], ptr[i + 1]):
            w = weight[e]
            for q in range(received.shape[1]):
                received[i, q] += w * held[e, q]
            oldest = max(oldest, (c - held_step[e]) * period)
        age[i, 0] = oldest
