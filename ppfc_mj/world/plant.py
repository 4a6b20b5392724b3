"""The truth side of the testbed: state read-out, truth effects, rotors, contacts, divergence.

The controller sees only what the sensors make of :class:`~ppfc_mj.world.state.DroneState` and
sends rotor thrusts; what the plant adds on top of MuJoCo's rigid-body dynamics is the sum of the
truth effects (:class:`~ppfc_mj.world.effects.Truth`) and is never shown to it. The paper's plant
(control-law note, "Plant")::

    X_ddot  = u_s/m + f1 + Delta_f1 + d_X,      Delta_f1 = -0.01 X_dot,     d_X  = 0.1 sin t
    Xi_ddot = B u_r + f2 + Delta_f2 + d_Xi,     Delta_f2 = -0.012 Xi_dot,   d_Xi = 0.1 sin t

The effects enter as an external wrench on each drone's base (``data.xfrc_applied``, world frame,
at the centre of mass): ``force_world = c_f X_dot + f_exo(t)`` and ``torque_body = c_t Xi_dot +
t_exo(t)``, the torque rotated to the world frame as ``R @ torque_body``. A wind
(``truth.wind``) adds the drag of the airspeed ``X_dot - wind`` to ``force_world``
(:func:`~ppfc_mj.world.effects.wind.airspeed_drag`) and sets ``world["wind"]``.

Rotor thrusts reach the bodies by the scene's route (:mod:`ppfc_mj.world.scene`): through
MuJoCo's site motors, or, on the ``"wrench"`` route, as the same rotor forces applied at the
rotor sites: :meth:`Plant.apply_rotors` then adds ``R @ sum_k F_k w_k`` (``w_k`` the unit rotor
wrench of ``Scene.rotor_wrench``) to the truth wrench in ``xfrc_applied`` before ``mj_step``.

With ``truth.downwash`` the truth force of each drone also has the downward push of the wakes
of the drones above it (:mod:`ppfc_mj.world.effects.downwash`). Rotor faults
(:mod:`ppfc_mj.world.faults`) enter through :meth:`Plant.apply_fault`.

Every formula is a law (:mod:`ppfc_mj.rotation`, :mod:`ppfc_mj.world.rotors`,
:func:`~ppfc_mj.world.effects.base.truth_wrench`) that the compiled step calls too, and every
method's loop over the drones for the compiled step is written beside the numpy code it mirrors:
:meth:`Plant.read` in :func:`~ppfc_mj.world.state.read_state`, :meth:`Plant.apply_truth` in
:func:`~ppfc_mj.world.effects.base.effect_wrenches`,
:func:`~ppfc_mj.world.effects.wind.add_airspeed_drag`,
:func:`~ppfc_mj.world.effects.downwash.add_downwash` and
:func:`~ppfc_mj.world.effects.base.truth_to_xfrc`, the rotors' methods in
:mod:`ppfc_mj.world.rotors`.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ppfc_mj.rotation import (
    body_rates_to_euler_rates,
    matrix_to_euler_zyx,
    quat_wxyz_to_matrix,
    rotate,
)
from ppfc_mj.world.effects.base import Truth, truth_wrench
from ppfc_mj.world.effects.downwash import Downwash
from ppfc_mj.world.effects.wind import airspeed_drag
from ppfc_mj.world.faults import RotorFault
from ppfc_mj.world.rotors import clamp, rotor_body_wrench, rotor_output
from ppfc_mj.world.scene import Scene
from ppfc_mj.world.state import DroneState

__all__ = [
    "Plant",
    "divergence_reason",
    "DIVERGENCE_WARNINGS",
    "DIVERGED_POSITION_M",
    "SINGULAR_PITCH_DEG",
]

DIVERGENCE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADCTRL,  # a huge rotor command: MuJoCo zeroes every control
)
"""MuJoCo warnings after which the simulation is not trusted (the run is 'diverged')."""

DIVERGED_POSITION_M = 1e4
"""A drone farther than this from the origin (m) means the run diverged."""

SINGULAR_PITCH_DEG = 87.0
"""A drone pitched beyond this (deg) is where its ZYX Euler angles are singular (``cos theta ->
0``: the Euler rates, the paper's attitude model and the controller's inputs blow up); the run
ends there, naming the drone, instead of flying on with meaningless numbers."""


class Plant:
    """MuJoCo plus the truth effects, for all drones of a :class:`~ppfc_mj.world.scene.Scene`.

    Attributes:
        scene: the scene it drives.
        truth: the summed truth effects.
        state: the :class:`DroneState` that :meth:`read` refreshes in place.
        force_world: ``(n, 3)`` true external force applied last (effects), world frame, N.
        torque_body: ``(n, 3)`` true external torque applied last, body frame, N m.
        world: the values of the world series of the run (``ppfc_mj.sim.result.WORLD_SERIES``)
            by name, ``(n, w)`` each, as the effects set them last.
        downwash: the downwash model (``None``: off).
    """

    def __init__(self, scene: Scene, truth: Truth, downwash: Downwash | None = None) -> None:
        if not scene.contiguous:
            raise ValueError("Plant needs a scene whose only joints are the drones' free joints")
        n = scene.n_drones
        if truth.n != n:
            raise ValueError(f"truth effects for {truth.n} drones, the scene has {n}")
        self.scene = scene
        self.truth = truth
        self.model = scene.model
        self.data = scene.data
        self.state = DroneState.zeros(n)
        self.force_world = np.zeros((n, 3))
        self.torque_body = np.zeros((n, 3))
        self.torque_world = np.zeros((n, 3))
        self.world: dict[str, np.ndarray] = {}
        self.downwash = downwash
        if downwash is not None:
            self.world["downwash"] = np.zeros((n, 1))
        self._qpos = scene.qpos_view()
        self._qvel = scene.qvel_view()
        self._body_ids = scene.body_ids
        self.wrench_route = scene.rotor_route == "wrench"
        # Index of each rotor in scene.rotor_ctrl / rotor_force (data.ctrl / actuator_force).
        self._rotor_ids = (
            np.arange(4 * n).reshape(n, 4) if self.wrench_route else scene.actuator_ids
        )
        self.ctrl_contiguous = bool(
            scene.rotor_ctrl.shape[0] == 4 * n
            and np.array_equal(self._rotor_ids.ravel(), np.arange(4 * n))
        )
        self._act_adr = scene.rotor_act_adr  # (n, 4), -1 for ideal rotors
        self._lagged = self._act_adr >= 0
        self._rotor_next = np.zeros((n, 4))  # the motors' state in the coming step (wrench route)
        self._force_next = np.zeros((n, 4))  # ... and the rotors' force
        self.read()

    @property
    def time(self) -> float:
        """Simulation time, s."""
        return float(self.data.time)

    def read(self) -> DroneState:
        """Refresh :attr:`state` from ``qpos``/``qvel`` and return it.

        Uses only the generalized coordinates: after ``mj_step``, ``data.xmat``/``xpos`` still
        describe the state before the step, ``qpos``/``qvel`` the state after it.
        """
        s = self.state
        np.copyto(s.position, self._qpos[:, 0:3])
        np.copyto(s.quat_wxyz, self._qpos[:, 3:7])
        np.copyto(s.velocity, self._qvel[:, 0:3])
        np.copyto(s.body_rate, self._qvel[:, 3:6])
        quat_wxyz_to_matrix(s.quat_wxyz, out=s.rotation)
        matrix_to_euler_zyx(s.rotation, out=s.euler)
        body_rates_to_euler_rates(s.euler, s.body_rate, out=s.euler_rate)
        return s

    def _current(self) -> DroneState:
        s = self.state
        fresh = (
            np.array_equal(s.position, self._qpos[:, 0:3])
            and np.array_equal(s.quat_wxyz, self._qpos[:, 3:7])
            and np.array_equal(s.velocity, self._qvel[:, 0:3])
            and np.array_equal(s.body_rate, self._qvel[:, 3:6])
        )
        return s if fresh else self.read()

    def apply_truth(
        self, t: float, exogenous: np.ndarray | None = None, wind: np.ndarray | None = None
    ) -> None:
        """Write the truth effects of every drone into ``data.xfrc_applied``.

        Sets :attr:`force_world` ``= c_f X_dot + f_exo`` (plus, in a wind, the airspeed drag
        ``-(k_lin + k_quad |v_a|) v_a``, ``v_a = X_dot - wind``; less the downwash on z, where the
        run has it: :attr:`world` ``["downwash"]``) and :attr:`torque_body` ``= c_t Xi_dot +
        t_exo`` from the current ``qpos``/``qvel``; ``xfrc_applied`` gets ``[force_world, R @
        torque_body]``.

        Args:
            t: time, s (normally :attr:`time`); the exogenous part and the wind are evaluated
                there...
            exogenous: ...unless given: its ``(m, 6)`` row (``m`` = 1 or ``n``), as the closed
                loop passes it from its block of samples;
            wind: the same for the wind, ``(m, 3)`` m/s (ignored in still air).
        """
        s = self._current()
        exo = self.truth.exogenous(np.array([t]))[0] if exogenous is None else exogenous
        self.force_world[...] = truth_wrench(self.truth.damping_force, s.velocity, exo[:, 0:3])
        if self.truth.windy:
            w = self.truth.wind(np.array([t]))[0] if wind is None else wind
            w = np.broadcast_to(w, s.velocity.shape)
            k, v = self.truth.air_drag, s.velocity
            drag = airspeed_drag(k[:, 0], k[:, 1], v[:, 0], v[:, 1], v[:, 2],
                                 w[:, 0], w[:, 1], w[:, 2])  # fmt: skip
            self.force_world += np.stack(drag, axis=1)
            self.world["wind"] = np.array(w)
        if self.downwash is not None:  # the wakes of the drones above: their last rotor forces
            push = self.downwash.force(s.position, self.scene.rotor_force[self._rotor_ids])
            self.world["downwash"][:, 0] = push
            self.force_world[:, 2] -= push
        self.torque_body[...] = truth_wrench(self.truth.damping_torque, s.euler_rate, exo[:, 3:6])
        tb = self.torque_body
        self.torque_world[...] = np.stack(rotate(s.rotation, tb[:, 0], tb[:, 1], tb[:, 2]), 1)
        xfrc = self.data.xfrc_applied
        xfrc[self._body_ids, 0:3] = self.force_world
        xfrc[self._body_ids, 3:6] = self.torque_world

    def set_thrusts(self, thrusts: np.ndarray) -> None:
        """Command rotor thrusts, ``(n, 4)`` N, into ``data.ctrl`` (clamped by ctrlrange there);
        a stuck rotor gets its stuck command instead (:meth:`apply_fault`).

        Raises:
            ValueError: on a wrong shape or a non-finite thrust (MuJoCo would silently zero it).
        """
        f = np.asarray(thrusts, dtype=float)
        if f.shape != self._rotor_ids.shape:
            raise ValueError(f"thrusts must have shape {self._rotor_ids.shape}, got {f.shape}")
        if not np.isfinite(f).all():
            bad = np.flatnonzero(~np.isfinite(f).all(axis=1)).tolist()
            raise ValueError(f"non-finite rotor thrust commanded for drones {bad}")
        stuck = ~np.isnan(self.scene.rotor_stuck)  # NaN: not stuck
        if stuck.any():
            f = np.where(stuck, self.scene.rotor_stuck, f)
        if self.ctrl_contiguous:
            self.scene.rotor_ctrl[:] = f.ravel()
        else:
            self.scene.rotor_ctrl[self._rotor_ids] = f

    def rotor_thrusts(self) -> np.ndarray:
        """``(n, 4)`` rotor forces applied in the last step (after limits and lag), N."""
        return self.scene.rotor_force[self._rotor_ids]

    def measured_thrusts(self) -> np.ndarray:
        """``(n, 4)`` rotor thrusts as a drone measures them now (motor-speed telemetry), N.

        Lagged motors report their current state (``data.act``); ideal rotors produce exactly
        their command, clipped to the rotor limits; each times the rotor's factor (a weak rotor
        reports what it really gives). This is what the disturbance observer is fed:
        fed the *commanded* thrust instead, it takes the motor lag for a disturbance and, with an
        observer gain far above ``1 / tau``, destabilises the loop (measured on realistic.yaml).
        """
        sc = self.scene
        out = clamp(sc.rotor_ctrl[self._rotor_ids], sc.thrust_min[:, None], sc.thrust_max[:, None])
        if self._lagged.any():
            out[self._lagged] = sc.rotor_act[self._act_adr[self._lagged]]
        return rotor_output(sc.rotor_factor, out)

    def apply_rotors(self) -> None:
        """Wrench route: add the rotor forces of the coming step to ``xfrc_applied`` (after
        :meth:`apply_truth`). No-op on the actuator route (MuJoCo's motors do it)."""
        if not self.wrench_route:
            return
        s = self._current()
        state = self.scene.rotor_state_next(out=self._rotor_next)
        f = self._force_next
        f[...] = rotor_output(self.scene.rotor_factor, state)
        body = rotor_body_wrench(f, self.scene.rotor_wrench)
        force = np.stack(rotate(s.rotation, body[:, 0], body[:, 1], body[:, 2]), axis=1)
        torque = np.stack(rotate(s.rotation, body[:, 3], body[:, 4], body[:, 5]), axis=1)
        xfrc = self.data.xfrc_applied
        xfrc[self._body_ids, 0:3] = self.force_world + force
        xfrc[self._body_ids, 3:6] = self.torque_world + torque

    def advance_rotors(self) -> None:
        """Wrench route, after ``mj_step``: the motors' filter state and force of that step."""
        if not self.wrench_route:
            return
        if self._lagged.any():
            self.scene.rotor_act[self._act_adr[self._lagged]] = self._rotor_next[self._lagged]
        self.scene.rotor_force[:] = self._force_next.ravel()

    def apply_fault(self, fault: RotorFault) -> None:
        """From now on, the rotor of ``fault`` is weak or stuck (:mod:`ppfc_mj.world.faults`).

        Weak: :attr:`Scene.rotor_factor` and, on the actuator route, the actuator's gain
        (``model.actuator_gainprm``; :meth:`Scene.reset` restores both). Stuck: its command in
        ``data.ctrl`` (``rotor_ctrl``) is the stuck value now and at every later command.
        """
        sc, i, k = self.scene, fault.drone, fault.rotor
        if fault.kind == "weak":
            sc.rotor_factor[i, k] = fault.thrust_factor
            if not self.wrench_route:
                self.model.actuator_gainprm[sc.actuator_ids[i, k], 0] = fault.thrust_factor
        else:
            sc.rotor_stuck[i, k] = fault.value
            sc.rotor_ctrl[self._rotor_ids[i, k]] = fault.value

    def step(self) -> None:
        """One physics step: :meth:`apply_rotors`, ``mujoco.mj_step``, :meth:`advance_rotors`."""
        self.apply_rotors()
        mujoco.mj_step(self.model, self.data)
        self.advance_rotors()

    def drone_contacts(self) -> np.ndarray:
        """``(k, 2)`` sorted unique pairs ``i < j`` of drones touching now; ``(0, 2)`` if none."""
        ncon = self.data.ncon
        if ncon == 0:
            return np.zeros((0, 2), dtype=np.intp)
        drones = self.scene.geom_drone[self.data.contact.geom[:ncon]]
        between = (drones >= 0).all(axis=1) & (drones[:, 0] != drones[:, 1])
        if not between.any():
            return np.zeros((0, 2), dtype=np.intp)
        return np.unique(np.sort(drones[between], axis=1), axis=0)

    def divergence(self) -> tuple[str, tuple[int, ...]]:
        """Why the simulation can no longer be trusted (from :attr:`state`) and the drones it
        concerns, or ``("", ())``."""
        return divergence_reason(self.data, self.state)


def divergence_reason(data: mujoco.MjData, state: DroneState) -> tuple[str, tuple[int, ...]]:
    """An unstable-simulation warning, a non-finite state, a runaway drone or one pitched to the
    Euler angles' singularity (:data:`SINGULAR_PITCH_DEG`), and the drones concerned; or
    ``("", ())``."""
    for w in DIVERGENCE_WARNINGS:
        if data.warning[w].number:
            return f"MuJoCo warning {mujoco.mjtWarning(w).name} (simulation unstable)", ()
    bad = ~(np.isfinite(state.position).all(axis=1) & np.isfinite(state.velocity).all(axis=1))
    if bad.any():
        return "NaN or inf in the drone state", tuple(np.flatnonzero(bad).tolist())
    far = np.abs(state.position).max(axis=1) > DIVERGED_POSITION_M
    if far.any():
        return f"a drone is more than {DIVERGED_POSITION_M:g} m away", tuple(
            np.flatnonzero(far).tolist()
        )
    sin_pitch = np.abs(state.rotation[:, 2, 0])
    singular = sin_pitch > np.sin(np.radians(SINGULAR_PITCH_DEG))
    if singular.any():
        i = int(np.argmax(sin_pitch))
        deg = np.degrees(np.arcsin(min(1.0, sin_pitch[i])))
        return (
            f"drone{i} pitched to {deg:.1f} deg, where its Euler angles are singular (beyond "
            f"{SINGULAR_PITCH_DEG:g} deg the attitude law's inputs are meaningless)",
            tuple(np.flatnonzero(singular).tolist()),
        )
    return "", ()
