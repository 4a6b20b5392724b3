"""What an agent observes at a control step, made from the drones' measurements only.

Every value comes from the :class:`~ppfc_mj.control.base.Measurement` the scenario's sensors
report (noise included) and from the desired states, never from the truth. Per agent ``i``
(``(3,)`` unless noted, world frame, SI units):

========================  ==================================================================
``time``                  ``(1,)`` s, the control step's time
``position``              measured position ``X_i``, m
``velocity``              measured velocity, m/s
``euler``                 measured ZYX Euler angles ``(phi, theta, psi)``, rad
``euler_rate``            measured Euler rates, rad/s
``tracking_error``        ``X_tilde_i = X_i - X_id``, m (``X_id``: reference plus offset)
``tracking_error_rate``   ``X_tilde_dot_i``, m/s
``formation_error``       ``E_i = (H X_tilde)_i``, m: what the funnel bounds (``H = Lap + B``:
                          drone ``i``'s own and its graph neighbours' tracking errors)
``formation_error_rate``  ``E_dot_i = (H X_tilde_dot)_i``, m/s
``funnel``                ``rho_i(t)`` per axis, m: a breach is ``|E_i| >= rho_i``
``desired_accel``         ``X_id_ddot``, m/s^2
``desired_yaw``           ``(psi_d, psi_d_dot, psi_d_ddot)``, rad, rad/s, rad/s^2
``neighbour_position``    ``(D, 3)`` ``X_j - X_i`` of the drones ``i`` hears over the formation
                          graph (``adjacency[i, j] > 0``), in index order, zero-padded to ``D``,
                          the graph's largest in-degree (at least 1), m
``neighbour_velocity``    ``(D, 3)`` ``X_j_dot - X_i_dot``, m/s, padded the same way
``neighbour_mask``        ``(D,)`` 1.0 where a row of the two above is a neighbour, else 0.0
``nearest_distance``      ``(1,)`` distance to the nearest other drone (among the watched
                          pairs: every pair up to 16 drones), m; ``inf`` without one
``nearest_relative``      ``X_k - X_i`` of that drone ``k``, m (zeros without one)
========================  ==================================================================
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.control.base import Desired, Measurement
from ppfc_mj.control.laws.funnel import Funnel, funnel_value
from ppfc_mj.control.topology import Topology
from ppfc_mj.sim.neighbours import nearest_from_pairs

__all__ = ["Observer", "OBSERVATION_KEYS"]

OBSERVATION_KEYS = (
    "time", "position", "velocity", "euler", "euler_rate", "tracking_error",
    "tracking_error_rate", "formation_error", "formation_error_rate", "funnel", "desired_accel",
    "desired_yaw", "neighbour_position", "neighbour_velocity", "neighbour_mask",
    "nearest_distance", "nearest_relative",
)  # fmt: skip
"""The keys of an agent's observation, in order (the module docstring says what each holds)."""


class Observer:
    """Builds the observations of the agent drones ``agents`` (indices) of one formation.

    Args:
        topology: the formation graph; funnel: the scenario's funnel; pairs: ``(P, 2)`` the
            watched drone pairs (``ppfc_mj.sim.neighbours``); agents: ``(A,)`` indices.
    """

    def __init__(
        self, topology: Topology, funnel: Funnel, pairs: np.ndarray, agents: np.ndarray
    ) -> None:
        self.coupling, self.funnel, self.pairs = topology.coupling, funnel, pairs
        self.agents = agents
        heard = [np.flatnonzero(row > 0) for row in topology.adjacency]
        self.degree = max(1, max((len(h) for h in heard), default=0))
        n = len(heard)
        self.neighbours = np.zeros((n, self.degree), dtype=np.int64)
        self.mask = np.zeros((n, self.degree))
        for i, h in enumerate(heard):
            self.neighbours[i, : len(h)] = h
            self.mask[i, : len(h)] = 1.0

    def shapes(self) -> dict[str, tuple[int, ...]]:
        """Each key's shape for one agent."""
        d = self.degree
        wide = {"time": (1,), "nearest_distance": (1,), "neighbour_mask": (d,)}
        wide.update({"neighbour_position": (d, 3), "neighbour_velocity": (d, 3)})
        return {key: wide.get(key, (3,)) for key in OBSERVATION_KEYS}

    def observe(self, t: float, meas: Measurement, desired: Desired) -> dict[str, np.ndarray]:
        """``(A, ...)`` per key: every agent's observation at time ``t`` (fresh arrays)."""
        ag = self.agents
        pos, vel = meas.position, meas.velocity
        xt, vt = pos - desired.position, vel - desired.velocity
        err, err_dot = self.coupling @ xt, self.coupling @ vt
        f = self.funnel
        rho = np.broadcast_to(funnel_value(f.rho0, f.rho_inf, f.decay, t)[0], pos.shape)
        nb, mask = self.neighbours[ag], self.mask[ag][:, :, None]
        diff = pos[self.pairs[:, 0]] - pos[self.pairs[:, 1]]
        near, partner = nearest_from_pairs(len(pos), self.pairs, np.sqrt((diff * diff).sum(1)))
        near, partner = near[ag], partner[ag]
        found = (partner >= 0)[:, None]
        yaw = np.column_stack([desired.yaw, desired.yaw_rate, desired.yaw_accel])
        return {
            "time": np.full((len(ag), 1), float(t)),
            "position": pos[ag].copy(),
            "velocity": vel[ag].copy(),
            "euler": meas.euler[ag].copy(),
            "euler_rate": meas.euler_rate[ag].copy(),
            "tracking_error": xt[ag],
            "tracking_error_rate": vt[ag],
            "formation_error": err[ag],
            "formation_error_rate": err_dot[ag],
            "funnel": rho[ag].copy(),
            "desired_accel": np.array(desired.accel[ag], dtype=float),
            "desired_yaw": yaw[ag],
            "neighbour_position": (pos[nb] - pos[ag][:, None, :]) * mask,
            "neighbour_velocity": (vel[nb] - vel[ag][:, None, :]) * mask,
            "neighbour_mask": self.mask[ag].copy(),
            "nearest_distance": near[:, None].copy(),
            "nearest_relative": np.where(found, pos[np.maximum(partner, 0)] - pos[ag], 0.0),
        }
