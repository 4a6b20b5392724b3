"""Compose N quadrotors into the arena with MuJoCo's MjSpec, and resolve names to ids once.

``models/quadrotor.xml`` is loaded once as an ``MjSpec``; for each drone its platform parameters
(mass, inertia, arm length, rotor radius, yaw coefficient, thrust limits, motor lag) and initial
pose are written into that spec, and a copy is attached into ``models/arena.xml`` under the
namespace ``drone{i}/`` (``drone0/base``, ``drone0/rotor0``, ``drone0/thrust0``...). Everything
downstream (rotor positions, yaw coefficients, masses, limits) is read back from the compiled
``MjModel`` (the closed loop builds its mixer from these), so the mixer and the physics cannot
disagree.

Rotor ``k`` of a drone is a site motor with ``gear = [0, 0, 1, 0, 0, s_k c_q]`` (thrust in N along
body z, yaw reaction ``s_k c_q`` N m per N); the spin signs ``s_k`` come from the template file.
With ``motor_time_constant = tau > 0`` the actuator becomes ``general`` with ``dyntype =
filterexact``, ``dynprm[0] = tau`` and ``actearly = true``: ``F' = (u - F) / tau``, integrated
exactly, and the force of a step is the filter state at its end (a thrust step reaches 63.2 % at
``t = tau``, no extra one-step delay). The filter state starts at hover thrust after
:meth:`Scene.reset`, and so it does in the model's keyframe ``initial`` (the initial poses, with
``ctrl`` and ``act`` at hover thrust), from which an exported scene hovers in plain MuJoCo.

Two rotor routes (``rotor_route``) give the same physics:

- ``"actuators"``: the site motors above; MuJoCo computes the rotor forces and their moments.
  A site transmission costs about (actuators x degrees of freedom) per step, so this route grows
  with the square of the drone count.
- ``"wrench"``: no actuators; each rotor site carries its parameters as user data
  (``site_user = [s_k c_q, limited, ctrl_lo, ctrl_hi, tau]``) and the plant applies the same
  rotor forces at the rotor sites as an external wrench (``xfrc_applied``) per drone, after
  integrating the motor lag exactly as MuJoCo's ``filterexact`` with ``actearly`` does
  (:meth:`Scene.rotor_force_next`). The scene then keeps the rotor command, filter state and
  force in :attr:`Scene.rotor_ctrl` / :attr:`Scene.rotor_act` / :attr:`Scene.rotor_force`, which
  play the part of ``data.ctrl`` / ``data.act`` / ``data.actuator_force``.

Rotor faults (:mod:`ppfc_mj.world.faults`): :attr:`Scene.rotor_factor`, :attr:`Scene.rotor_stuck`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from ppfc_mj._resources import models_dir
from ppfc_mj.errors import ScenarioError
from ppfc_mj.rotation import euler_zyx_to_quat_wxyz
from ppfc_mj.world.platform import HULL_HALF_HEIGHT_M, Platform
from ppfc_mj.world.rotors import clamp, lagged_force, rotor_output
from ppfc_mj.world.state import InitialState

__all__ = ["Scene", "build_scene", "ROTOR_ROUTES", "OPEN_CTRL_LIMIT"]

ROTOR_ROUTES = ("actuators", "wrench")
"""Ways to apply rotor thrusts: ``"actuators"`` = one site motor per rotor; ``"wrench"`` = the
same forces at the rotor sites as external wrenches (see the module docstring)."""

OPEN_CTRL_LIMIT = 1e6
"""ctrlrange value (N) standing for the open side of a one-sided rotor limit."""

_FLOOR_BIT = 1  # contype/conaffinity bit of the arena floor
_DRONE_BIT = 2  # bit the drones collide on among themselves
_DISC_HEIGHT = 0.008  # rotor discs' height above the rotor sites, m (visual only)
_MJMINVAL = 1e-15  # MuJoCo's mjMINVAL: the floor of a filter time constant
_ROTOR_USER = 5  # site_user entries of a rotor site on the wrench route


class Scene:
    """A compiled formation: spec, model, data and the ids of every drone's parts.

    Built by :func:`build_scene`. Arrays are indexed by drone ``i`` (and rotor ``k``); all numbers
    are read from the compiled model.

    Attributes:
        spec, model, data: the ``MjSpec``, its compiled ``MjModel`` and an ``MjData``.
        n_drones: number of drones ``n``.
        platforms, initial: the inputs, one per drone.
        body_ids: ``(n,)`` ids of ``drone{i}/base``.
        qpos_adr, qvel_adr: ``(n,)`` addresses of each free joint ``drone{i}/root``.
        rotor_route: ``"actuators"`` or ``"wrench"`` (read from the model: whether the thrust
            actuators exist).
        actuator_ids: ``(n, 4)`` ids of ``drone{i}/thrust{k}``; ``-1`` on the wrench route.
        rotor_site_ids: ``(n, 4)`` ids of ``drone{i}/rotor{k}``.
        rotor_xy: ``(n, 4, 2)`` rotor positions in the body frame, m (``model.site_pos``).
        yaw_coeff: ``(n, 4)`` yaw torque per newton ``s_k c_q``, m (``model.actuator_gear[:, 5]``,
            or ``site_user[:, 0]`` on the wrench route).
        rotor_wrench: ``(n, 4, 6)`` body-frame wrench ``[force, torque]`` about the centre of mass
            of one newton of rotor ``k``: thrust axis ``a_k`` (site z), torque
            ``(p_k - c) x a_k + s_k c_q a_k``; what a site motor with this gear applies.
        ctrl_limited, ctrl_lo, ctrl_hi: ``(n, 4)`` MuJoCo's ``ctrllimited`` and ``ctrlrange``.
        motor_tau: ``(n, 4)`` motor time constant, s; 0 for instantaneous rotors.
        lag_tau, lag_gain: ``(n, 4)`` the exact filter's time constant (floored at MuJoCo's
            ``mjMINVAL``) and gain ``1 - exp(-dt / tau)``; 1 and 0 for instantaneous rotors.
        rotor_ctrl, rotor_act, rotor_force: the rotor command ``(4n,)`` N, the motor filter state
            and the force of the last step ``(4n,)`` N: ``data.ctrl``, ``data.act`` and
            ``data.actuator_force`` on the actuator route, arrays of the scene on the wrench route.
        rotor_act_adr: ``(n, 4)`` index of each rotor's filter state in :attr:`rotor_act`, ``-1``
            for instantaneous rotors.
        rotor_factor: ``(n, 4)`` force per unit of motor state, 1 for an intact rotor, a weak
            rotor's ``thrust_factor`` (:mod:`ppfc_mj.world.faults`).
        rotor_stuck: ``(n, 4)`` a stuck rotor's command, N; NaN where the rotor is not stuck.
        mass: ``(n,)`` kg (``model.body_mass``); inertia: ``(n, 3)`` kg m^2 (``body_inertia``).
        thrust_min, thrust_max: ``(n,)`` rotor limits, N; ``-inf`` / ``+inf`` where open.
        geom_drone: ``(ngeom,)`` drone index of each geom, -1 for the arena's geoms.
        contiguous: True when the drones' free joints are the only joints, in drone order, so
            :meth:`qpos_view` / :meth:`qvel_view` are ``(n, 7)`` / ``(n, 6)`` views (always the
            case for scenes from :func:`build_scene`).
    """

    def __init__(
        self,
        spec: mujoco.MjSpec,
        model: mujoco.MjModel,
        platforms: Sequence[Platform],
        initial: Sequence[InitialState],
    ) -> None:
        self.spec = spec
        self.model = model
        self.data = mujoco.MjData(model)
        self.platforms = tuple(platforms)
        self.initial = tuple(initial)
        n = self.n_drones = len(self.platforms)

        def ids(kind: mujoco.mjtObj, fmt: str, count: int) -> np.ndarray:
            out = np.empty((n, count), dtype=np.intp)
            for i in range(n):
                for k in range(count):
                    name = fmt.format(i=i, k=k)
                    out[i, k] = mujoco.mj_name2id(model, kind, name)
                    if out[i, k] < 0:
                        raise RuntimeError(f"compiled scene lacks {kind.name} '{name}'")
            return out

        self.body_ids = ids(mujoco.mjtObj.mjOBJ_BODY, "drone{i}/base", 1)[:, 0]
        joint_ids = ids(mujoco.mjtObj.mjOBJ_JOINT, "drone{i}/root", 1)[:, 0]
        self.qpos_adr = model.jnt_qposadr[joint_ids].copy()
        self.qvel_adr = model.jnt_dofadr[joint_ids].copy()
        has_actuators = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "drone0/thrust0")
        self.rotor_route = "actuators" if has_actuators >= 0 else "wrench"
        self.rotor_site_ids = ids(mujoco.mjtObj.mjOBJ_SITE, "drone{i}/rotor{k}", 4)
        self.rotor_xy = model.site_pos[self.rotor_site_ids, :2].copy()
        self.mass = model.body_mass[self.body_ids].copy()
        self.inertia = model.body_inertia[self.body_ids].copy()
        if self.rotor_route == "actuators":
            self.actuator_ids = ids(mujoco.mjtObj.mjOBJ_ACTUATOR, "drone{i}/thrust{k}", 4)
            act = self.actuator_ids
            self.yaw_coeff = model.actuator_gear[act, 5].copy()
            self.ctrl_limited = model.actuator_ctrllimited[act].astype(bool)
            self.ctrl_lo = model.actuator_ctrlrange[act, 0].copy()
            self.ctrl_hi = model.actuator_ctrlrange[act, 1].copy()
            exact = model.actuator_dyntype[act] == mujoco.mjtDyn.mjDYN_FILTEREXACT
            self.motor_tau = np.where(exact, model.actuator_dynprm[act, 0], 0.0)
            self.rotor_act_adr = model.actuator_actadr[act].astype(np.intp)
        else:
            if model.nuser_site < _ROTOR_USER:
                raise RuntimeError("wrench-route scene lacks the rotor parameters in site_user")
            user = model.site_user[self.rotor_site_ids]  # (n, 4, _ROTOR_USER)
            self.actuator_ids = np.full((n, 4), -1, dtype=np.intp)
            self.yaw_coeff = user[:, :, 0].copy()
            self.ctrl_limited = user[:, :, 1] > 0.5
            self.ctrl_lo = user[:, :, 2].copy()
            self.ctrl_hi = user[:, :, 3].copy()
            self.motor_tau = user[:, :, 4].copy()
            lagged = self.motor_tau > 0
            self.rotor_act_adr = np.where(lagged, np.arange(4 * n).reshape(n, 4), -1)
        self.rotor_wrench = self._unit_rotor_wrenches()
        self._lagged = self.rotor_act_adr >= 0
        # MuJoCo's exact filter: tau floored at mjMINVAL, gain 1 - exp(-dt / tau); 1 and 0 for
        # instantaneous rotors.
        self.lag_tau = np.where(self._lagged, np.maximum(_MJMINVAL, self.motor_tau), 1.0)
        self.lag_gain = np.where(self._lagged, 1 - np.exp(-model.opt.timestep / self.lag_tau), 0.0)

        limited = self.ctrl_limited
        lo = np.where(limited, self.ctrl_lo, -np.inf)
        hi = np.where(limited, self.ctrl_hi, np.inf)
        lo[lo <= -OPEN_CTRL_LIMIT] = -np.inf
        hi[hi >= OPEN_CTRL_LIMIT] = np.inf
        self.thrust_min = lo[:, 0].copy()
        self.thrust_max = hi[:, 0].copy()

        drone_of_body = np.full(model.nbody, -1, dtype=np.intp)
        drone_of_body[self.body_ids] = np.arange(n)
        self.geom_drone = drone_of_body[model.body_rootid[model.geom_bodyid]]

        self._qpos0 = np.array(
            [(*s.position, *euler_zyx_to_quat_wxyz(np.array(s.attitude))) for s in self.initial]
        )
        self._qvel0 = np.array([(*s.velocity, *s.body_rates) for s in self.initial])
        self.contiguous = bool(
            model.nq == 7 * n
            and model.nv == 6 * n
            and np.array_equal(self.qpos_adr, 7 * np.arange(n))
            and np.array_equal(self.qvel_adr, 6 * np.arange(n))
        )
        if self.rotor_route == "actuators":
            self.rotor_ctrl = self.data.ctrl
            self.rotor_act = self.data.act
            self.rotor_force = self.data.actuator_force
        else:
            self.rotor_ctrl = np.zeros(4 * n)
            self.rotor_act = np.zeros(4 * n)
            self.rotor_force = np.zeros(4 * n)
        self.rotor_factor = np.ones((n, 4))
        self.rotor_stuck = np.full((n, 4), np.nan)
        act_route = self.rotor_route == "actuators"
        self._gain0 = model.actuator_gainprm[self.actuator_ids, 0].copy() if act_route else None
        self.reset()

    def _unit_rotor_wrenches(self) -> np.ndarray:
        """``(n, 4, 6)`` body-frame wrench about the centre of mass per newton of each rotor."""
        m = self.model
        axis = np.zeros((self.n_drones, 4, 3))
        for i in range(self.n_drones):
            for k in range(4):
                mat = np.empty(9)
                mujoco.mju_quat2Mat(mat, m.site_quat[self.rotor_site_ids[i, k]])
                axis[i, k] = mat.reshape(3, 3)[:, 2]  # site z in the body frame
        lever = m.site_pos[self.rotor_site_ids] - m.body_ipos[self.body_ids][:, None, :]
        out = np.empty((self.n_drones, 4, 6))
        out[:, :, :3] = axis
        out[:, :, 3:] = np.cross(lever, axis) + self.yaw_coeff[:, :, None] * axis
        return out

    def rotor_force_next(self, out: np.ndarray | None = None) -> np.ndarray:
        """``(n, 4)`` force each rotor applies during the next ``mj_step``, N: the motors' state
        :meth:`rotor_state_next` times :attr:`rotor_factor` (MuJoCo's actuator force is its
        gain times its state)."""
        state = self.rotor_state_next(out)
        state[...] = rotor_output(self.rotor_factor, state)
        return state

    def rotor_state_next(self, out: np.ndarray | None = None) -> np.ndarray:
        """``(n, 4)`` each motor's state during the next ``mj_step`` (intact rotor: its force), N.

        What MuJoCo's actuator computes (``mj_fwdActuation``): the command clamped to
        ``ctrlrange`` where ``ctrllimited``; for lagged rotors the filter state at the end of the
        step (``filterexact`` with ``actearly``): ``act_dot = (u - act) / tau``,
        ``F = act + act_dot tau (1 - exp(-dt / tau))``.
        """
        n = self.n_drones
        ids = self.actuator_ids if self.rotor_route == "actuators" else np.arange(4 * n)
        u = self.rotor_ctrl[ids.reshape(n, 4)]
        u = np.where(self.ctrl_limited, clamp(u, self.ctrl_lo, self.ctrl_hi), u)
        if out is None:
            out = np.empty((n, 4))
        out[...] = u
        if self._lagged.any():
            lag = self._lagged
            act = self.rotor_act[self.rotor_act_adr[lag]]
            out[lag] = lagged_force(u[lag], act, self.lag_tau[lag], self.lag_gain[lag])
        return out

    def reset(self) -> None:
        """``mj_resetData``, write the initial states into ``qpos``/``qvel``, then ``mj_forward``.

        ``qpos`` gets position and quaternion (wxyz); ``qvel`` the world-frame linear velocity and
        the body-frame angular velocity. Time and controls return to 0; lagged motors start
        spinning at hover thrust ``m g / 4`` (clipped to the rotor limits), as in flight. Every
        rotor is intact again (:attr:`rotor_factor` 1, the actuators' gains as built, nothing
        stuck).
        """
        self.rotor_factor[...] = 1.0
        self.rotor_stuck[...] = np.nan
        if self._gain0 is not None:
            self.model.actuator_gainprm[self.actuator_ids, 0] = self._gain0
        mujoco.mj_resetData(self.model, self.data)
        for j in range(7):
            self.data.qpos[self.qpos_adr + j] = self._qpos0[:, j]
        for j in range(6):
            self.data.qvel[self.qvel_adr + j] = self._qvel0[:, j]
        act_adr = self.rotor_act_adr  # (n, 4), -1 without lag
        lagged = self._lagged
        if self.rotor_route == "wrench":
            self.rotor_ctrl[:] = 0.0
            self.rotor_act[:] = 0.0
        if lagged.any():
            hover = np.clip(
                self.hover_thrust[:, None], self.thrust_min[:, None], self.thrust_max[:, None]
            )
            self.rotor_act[act_adr[lagged]] = np.broadcast_to(hover, act_adr.shape)[lagged]
        mujoco.mj_forward(self.model, self.data)
        if self.rotor_route == "wrench":  # what mj_forward leaves in actuator_force
            self.rotor_force[:] = self.rotor_force_next().ravel()

    @property
    def hover_thrust(self) -> np.ndarray:
        """``(n,)`` per-rotor thrust that holds each drone at hover, ``m g / 4``, N."""
        return self.mass * -self.model.opt.gravity[2] / 4.0

    def qpos_view(self) -> np.ndarray:
        """``(n, 7)`` view of ``data.qpos`` (position m, quaternion wxyz) per drone."""
        self._require_contiguous()
        view = self.data.qpos.reshape(self.n_drones, 7)
        assert np.shares_memory(view, self.data.qpos)
        return view

    def qvel_view(self) -> np.ndarray:
        """``(n, 6)`` view of ``data.qvel`` (world linear m/s, body angular rad/s) per drone."""
        self._require_contiguous()
        view = self.data.qvel.reshape(self.n_drones, 6)
        assert np.shares_memory(view, self.data.qvel)
        return view

    def _require_contiguous(self) -> None:
        if not self.contiguous:
            raise RuntimeError(
                "qpos/qvel views need the drones' free joints to be the model's only joints, "
                "in drone order"
            )

    def to_xml(self) -> str:
        """The whole scene as one standalone MJCF string."""
        return self.spec.to_xml()

    def export(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_xml` to ``path`` (loadable by ``mujoco.MjModel.from_xml_path``)."""
        out = Path(path)
        out.write_text(self.to_xml())
        return out


def build_scene(
    platforms: Sequence[Platform],
    initial: Sequence[InitialState],
    *,
    timestep: float = 0.001,
    gravity: float = 9.8,
    floor_collisions: bool = False,
    rotor_route: str = "actuators",
) -> Scene:
    """Compose one quadrotor per platform into the arena and compile it.

    Args:
        platforms: one validated :class:`Platform` per drone.
        initial: one :class:`InitialState` per drone, same length.
        timestep: physics step, s.
        gravity: magnitude of gravity along -z, m/s^2 (paper: 9.8).
        floor_collisions: whether the drones collide with the floor; they always collide with
            each other.
        rotor_route: how rotor thrusts reach the bodies: ``"actuators"`` (site motors) or
            ``"wrench"`` (the same forces as external wrenches; no actuators in the model).

    Raises:
        ScenarioError: a ``ValueError`` naming the bad argument, before MuJoCo sees anything.
    """
    platforms = tuple(platforms)
    initial = tuple(initial)
    if len(platforms) < 1:
        raise ScenarioError(None, "platforms", "need at least one drone")
    if len(platforms) != len(initial):
        raise ScenarioError(
            None,
            "initial",
            f"{len(initial)} initial states for {len(platforms)} platforms",
        )
    for i, p in enumerate(platforms):
        if not isinstance(p, Platform):
            raise ScenarioError(None, f"platforms[{i}]", f"not a Platform: {type(p).__name__}")
    for i, s in enumerate(initial):
        if not isinstance(s, InitialState):
            raise ScenarioError(None, f"initial[{i}]", f"not an InitialState: {type(s).__name__}")
    if not (math.isfinite(timestep) and timestep > 0):
        raise ScenarioError(None, "timestep", f"must be a finite value > 0 s, got {timestep}")
    if not math.isfinite(gravity):
        raise ScenarioError(None, "gravity", f"must be finite, got {gravity}")
    if rotor_route not in ROTOR_ROUTES:
        raise ScenarioError(
            None, "rotor_route", f"unknown route '{rotor_route}'; known: {list(ROTOR_ROUTES)}"
        )

    models = models_dir()
    arena = mujoco.MjSpec.from_file(str(models / "arena.xml"))
    arena.copy_during_attach = True
    arena.option.timestep = timestep
    arena.option.gravity = [0.0, 0.0, -gravity]
    drone = _DroneTemplate(
        mujoco.MjSpec.from_file(str(models / "quadrotor.xml")), actuators=rotor_route == "actuators"
    )
    if rotor_route == "wrench":
        arena.nuser_site = _ROTOR_USER
    frame = arena.worldbody.add_frame()
    for i, (platform, state) in enumerate(zip(platforms, initial, strict=True)):
        drone.configure(platform, state, floor_collisions)
        # Frame.attach_body, not MjSpec.attach: with one MjSpec.attach per drone, to_xml() of
        # the parent grows steeply with N (30 s at 256 drones in mujoco 4.0.1; 0.3 s this way).
        frame.attach_body(drone.base, f"drone{i}/", "")
    _add_initial_key(arena, platforms, initial, gravity, with_ctrl=rotor_route == "actuators")
    model = arena.compile()
    return Scene(arena, model, platforms, initial)


class _DroneTemplate:
    """The quadrotor spec, rewritten in place for each drone before it is copied in."""

    def __init__(self, spec: mujoco.MjSpec, actuators: bool = True) -> None:
        self.spec = spec
        for key in list(spec.keys):  # the single-drone "hover" keyframe has the wrong sizes
            spec.delete(key)
        self.base = spec.body("base")
        self.hull = spec.geom("hull")
        self.sites = [spec.site(f"rotor{k}") for k in range(4)]
        self.arms = [spec.geom(f"arm{k}") for k in range(4)]
        self.discs = [spec.geom(f"rotor_disc{k}") for k in range(4)]
        self.actuators = [spec.actuator(f"thrust{k}") for k in range(4)]
        # Layout from the file: unit directions of the rotor sites and the spin signs.
        xy = np.array([s.pos[:2] for s in self.sites])
        self.directions = xy / np.linalg.norm(xy, axis=1, keepdims=True)
        self.spin = np.sign([a.gear[5] for a in self.actuators])
        if not np.all(np.abs(self.spin) == 1):
            raise RuntimeError("quadrotor.xml: every thrust actuator needs a nonzero yaw gear")
        self.with_actuators = actuators
        if not actuators:  # wrench route: the rotor parameters go into the sites' user data
            spec.nuser_site = _ROTOR_USER
            for a in self.actuators:
                spec.delete(a)
            self.actuators = []

    def configure(self, p: Platform, s: InitialState, floor_collisions: bool) -> None:
        """Write platform ``p`` and initial pose ``s`` into the template (every field, always)."""
        self.base.pos = list(s.position)
        self.base.quat = euler_zyx_to_quat_wxyz(np.array(s.attitude)).tolist()
        self.base.mass = p.mass
        self.base.inertia = list(p.inertia)
        self.base.ipos = [0.0, 0.0, 0.0]
        self.hull.size = [p.collision_radius, HULL_HALF_HEIGHT_M, 0.0]
        self.hull.contype = _DRONE_BIT
        self.hull.conaffinity = _DRONE_BIT | (_FLOOR_BIT if floor_collisions else 0)
        limited = (
            mujoco.mjtLimited.mjLIMITED_TRUE if p.limited else mujoco.mjtLimited.mjLIMITED_FALSE
        )
        lo = -OPEN_CTRL_LIMIT if p.thrust_min is None else p.thrust_min
        hi = OPEN_CTRL_LIMIT if p.thrust_max is None else p.thrust_max
        lag = p.motor_time_constant > 0
        for k in range(4):
            x, y = p.arm_length * self.directions[k]
            self.sites[k].pos = [x, y, 0.0]
            self.arms[k].fromto = [0.0, 0.0, 0.0, x, y, 0.0]
            self.discs[k].pos = [x, y, _DISC_HEIGHT]
            self.discs[k].size = [p.rotor_radius, self.discs[k].size[1], 0.0]
            if not self.with_actuators:
                self.sites[k].userdata = [
                    self.spin[k] * p.yaw_coefficient,
                    1.0 if p.limited else 0.0,
                    lo if p.limited else 0.0,
                    hi if p.limited else 0.0,
                    p.motor_time_constant if lag else 0.0,
                ]
                continue
            a = self.actuators[k]
            a.gear = [0.0, 0.0, 1.0, 0.0, 0.0, self.spin[k] * p.yaw_coefficient]
            a.ctrllimited = limited
            a.ctrlrange = [lo, hi] if p.limited else [0.0, 0.0]
            a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            a.gainprm[0] = 1.0
            a.biastype = mujoco.mjtBias.mjBIAS_NONE
            a.biasprm[:3] = 0.0
            a.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT if lag else mujoco.mjtDyn.mjDYN_NONE
            a.dynprm[0] = p.motor_time_constant if lag else 1.0
            a.actearly = lag


def _add_initial_key(
    spec: mujoco.MjSpec,
    platforms: Sequence[Platform],
    initial: Sequence[InitialState],
    gravity: float,
    with_ctrl: bool = True,
) -> None:
    """Keyframe ``initial``: the initial states with every rotor holding hover thrust ``m g / 4``.

    Hover thrust is clipped to the rotor limits. On the actuator route ``ctrl`` is that thrust
    and so is ``act``, the filter state of every lagged rotor (one per rotor with
    ``motor_time_constant > 0``, in actuator order): the motors are already spinning, as after
    :meth:`Scene.reset`. With ``act`` left at 0 a lagged drone would start with its motors
    stopped and drop ``g tau (t - tau (1 - exp(-t / tau)))`` (21 mm in 0.1 s at tau = 30 ms)
    when the exported model is stepped from this keyframe. The wrench route has no actuators:
    its keyframe holds the poses only.

    For stepping or viewing an exported scene; :meth:`Scene.reset` writes the states itself.
    """
    qpos, qvel, ctrl, act = [], [], [], []
    for p, s in zip(platforms, initial, strict=True):
        qpos += [*s.position, *euler_zyx_to_quat_wxyz(np.array(s.attitude))]
        qvel += [*s.velocity, *s.body_rates]
        hover = p.mass * gravity / 4
        lo = -math.inf if p.thrust_min is None else p.thrust_min
        hi = math.inf if p.thrust_max is None else p.thrust_max
        ctrl += [min(max(hover, lo), hi)] * 4
        if p.motor_time_constant > 0:
            act += [min(max(hover, lo), hi)] * 4
    key = spec.add_key()
    key.name = "initial"
    key.qpos = qpos
    key.qvel = qvel
    if with_ctrl:
        key.ctrl = ctrl
        if act:
            key.act = act
