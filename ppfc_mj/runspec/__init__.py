"""From a scenario to the frozen parameter records of a run, with every cross-check.

:func:`build` is the one place that reads a :class:`~ppfc_mj.scenario.Scenario` and turns it
into the records the parts are made from: a platform and an initial state per drone, the
formation offsets, the topology, the funnel, the controller's kind, context and parameters, the
reference, the truth effects, the sensor model and the step timing (:class:`RunSpec`). Everything
downstream (the scene, the plant, the controller, the analysis, the recording) reads the
:class:`RunSpec`; nothing goes back to the scenario file. Cross-field problems (a topology that
does not reach every drone, ``|E(0)| >= rho0``, rates that do not divide the physics rate...)
raise :class:`~ppfc_mj.ScenarioError` naming the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ppfc_mj import reference
from ppfc_mj.control.base import (
    REQUIRED_TELEMETRY,
    Controller,
    ControllerContext,
    ControllerLookupError,
    controller_class,
    has_compiled_step,
)
from ppfc_mj.control.laws.funnel import Funnel
from ppfc_mj.control.topology import Topology, TopologyError
from ppfc_mj.errors import PlatformError, ScenarioError
from ppfc_mj.estimation.filters import EstimatorSpec
from ppfc_mj.reference.schedule import FormationSchedule
from ppfc_mj.runspec.checks import (
    check_communication,
    check_expectations,
    check_heading,
    check_initial_spacing,
    check_rates,
    check_reference,
    initial_formation_error,
)
from ppfc_mj.runspec.design import disturbance_bound
from ppfc_mj.runspec.estimator import estimator_of
from ppfc_mj.runspec.safety import obstacles_of, safety_params
from ppfc_mj.runspec.schedule import schedule_of
from ppfc_mj.scenario import Scenario
from ppfc_mj.scenario.schema.wind import MAX_ALTITUDE_M
from ppfc_mj.world.comm import ChannelSpec
from ppfc_mj.world.effects import RunFacts, TruthEffect, build_effects
from ppfc_mj.world.effects.downwash import Downwash
from ppfc_mj.world.faults import RotorFault
from ppfc_mj.world.imu import SensorParams
from ppfc_mj.world.obstacles import Obstacle
from ppfc_mj.world.platform import Platform
from ppfc_mj.world.sensors import SensorModel, sensor_kinds
from ppfc_mj.world.state import InitialState

__all__ = ["RunSpec", "Timing", "build"]


@dataclass(frozen=True)
class Timing:
    """Steps of a run: ``n_steps`` physics steps of ``dt``; control every ``every_ctrl`` steps,
    a logged row every ``every_log`` steps (``n_rows`` rows at most)."""

    dt: float
    n_steps: int
    every_ctrl: int
    every_log: int

    @property
    def control_dt(self) -> float:
        return self.dt * self.every_ctrl

    @property
    def n_rows(self) -> int:
        return self.n_steps // self.every_log + 1


@dataclass(frozen=True)
class RunSpec:
    """Everything a run is made of, built once from a scenario (see the module docstring)."""

    scenario: Scenario
    platforms: tuple[Platform, ...]
    initial: tuple[InitialState, ...]
    offsets: np.ndarray  # (n, 3) formation offsets h_i, m (path frame if the reference turns)
    topology: Topology
    funnel: Funnel
    controller_kind: str
    controller_context: ControllerContext
    controller_params: Any
    reference: reference.Reference
    effects: tuple[TruthEffect, ...]
    sensors: SensorModel
    timing: Timing
    world_series: tuple[str, ...] = ()  # the WORLD_SERIES this run logs (ppfc_mj.sim.result)
    channel: ChannelSpec | None = None  # the drones' channel (distributed coupling only)
    faults: tuple[RotorFault, ...] = ()  # rotor faults, in the order they take effect
    downwash: Downwash | None = None  # truth.downwash (None: off)
    obstacles: tuple[Obstacle, ...] = ()  # static obstacles in the arena
    schedule: FormationSchedule | None = None  # formation_schedule (None: static offsets)
    estimator: EstimatorSpec | None = None  # estimator.kind ekf | complementary (else None)
    imu: SensorParams | None = None  # the sensors that estimator reads

    @property
    def filtered(self) -> bool:
        """Whether the run has the safety filter (``safety_filter.kind: cbf``)."""
        return self.controller_context.safety is not None

    @property
    def n_drones(self) -> int:
        return len(self.platforms)

    @property
    def mass(self) -> np.ndarray:
        return np.array([p.mass for p in self.platforms])

    @property
    def inertia(self) -> np.ndarray:
        return np.array([p.inertia for p in self.platforms])


def _err(s: Scenario, key: str, reason: str) -> ScenarioError:
    return ScenarioError(s.source_file, key, reason)


def build(s: Scenario) -> RunSpec:
    """The :class:`RunSpec` of a validated scenario.

    Raises:
        ScenarioError: a cross-field problem, naming the key path.
    """
    check_rates(s)
    check_reference(s)
    check_expectations(s)
    coupling, delay_steps, every = check_communication(s)
    platforms = _platforms(s)
    check_initial_spacing(s, platforms)
    topo = _topology(s)
    fun = _funnel(s)
    offsets = np.array([d.offset for d in s.drones], dtype=float)
    turns = s.reference.formation_heading == "path"
    ref = reference.from_params(
        s.reference.path.model_dump(), s.reference.yaw.model_dump(), turns=turns
    )
    if turns:
        check_heading(s, ref)
    e0 = initial_formation_error(s, topo, ref, offsets)
    ratio0 = np.abs(e0) / fun.rho0
    if np.any(ratio0 >= 1.0):
        i, k = np.unravel_index(int(np.argmax(ratio0)), ratio0.shape)
        raise _err(
            s, "funnel.rho0",
            f"|E(0)| = {abs(e0[i, k]):.3f} m >= rho0 = {fun.rho0[i, k]:g} m for drone{i} axis "
            f"{'xyz'[k]}: the funnel must contain the initial formation error "
            f"(largest |E(0)| is {np.abs(e0).max():.3f} m)",
        )  # fmt: skip
    mass = np.array([p.mass for p in platforms])
    inertia = np.array([p.inertia for p in platforms])
    ph = s.physics
    timing = Timing(
        dt=ph.timestep,
        n_steps=int(round(s.duration / ph.timestep)),
        every_ctrl=s.physics_steps_per_control,
        every_log=s.physics_steps_per_log,
    )
    kind = s.controller.kind
    cls = _controller(s)
    try:
        design = {"coupling": coupling, "disturbance_bound": disturbance_bound(s, ref, mass)}
        params = cls.params_from({**s.controller.model_dump(), **design})
    except ValueError as exc:
        raise _err(s, "controller", str(exc)) from None
    except Exception as exc:  # a user's controller (module:Class) failed to read its block
        if ":" not in kind:
            raise
        first = (str(exc).strip().splitlines() or [""])[0]
        raise _err(s, "controller.params", f"{kind}.params_from raised "
                   f"{type(exc).__name__}: {first}") from None  # fmt: skip
    n, believed = len(mass), s.controller.model  # what the controller believes (default: truth)
    nominal_mass = mass if believed.mass is None else np.full_like(mass, believed.mass)
    nominal_inertia = inertia if believed.inertia is None else np.tile(believed.inertia, (n, 1))
    obstacles = obstacles_of(s)
    context = ControllerContext(topo, fun, nominal_mass, nominal_inertia, ph.gravity,
                                1.0 / ph.control_rate,
                                safety_params(s, platforms, obstacles))  # fmt: skip
    channel = None
    if coupling == "distributed":  # perfect without a communication block
        loss = s.communication.loss if s.communication is not None else 0.0
        channel = ChannelSpec.of(topo.coupling, timing.control_dt, delay_steps, every, loss)
    dw = s.truth.downwash
    downwash = None if dw is None else Downwash.of(dw.spread, platforms)
    facts = RunFacts(ph.timestep, s.seed, np.array([d.position for d in s.drones], dtype=float))
    _check_wind_altitude(s, facts.positions)
    effects = build_effects(s.truth.model_dump(), mass, inertia, facts)
    estimated = estimator_of(s)
    return RunSpec(
        scenario=s,
        platforms=platforms,
        initial=_initial_states(s),
        offsets=offsets,
        topology=topo,
        funnel=fun,
        controller_kind=kind,
        controller_context=context,
        controller_params=params,
        reference=ref,
        effects=effects,
        sensors=sensor_kinds()[s.sensors.kind].from_config(s.sensors.model_dump()),
        timing=timing,
        world_series=(("wind",) if s.truth.wind is not None else ())
        + (("downwash",) if downwash is not None else ())
        + (("comm_age",) if s.communication is not None else ()),
        channel=channel,
        faults=_faults(s, platforms, timing),
        downwash=downwash,
        obstacles=obstacles,
        schedule=schedule_of(s, offsets),
        imu=None if estimated is None else estimated[0],
        estimator=None if estimated is None else estimated[1],
    )


def _faults(s: Scenario, platforms: tuple[Platform, ...], timing: Timing) -> tuple[RotorFault, ...]:
    """``faults``, checked against the run (drone, rotor), sorted by their step (faults of one
    step in the file's order). A fault at or after the end of the run is left out: it never
    happens (a shortened run, ``--duration``); ``ppfc-mj run`` says so."""
    out = []
    n = len(platforms)
    for k, f in enumerate(s.faults):
        key = f"faults[{k}]"
        if f.drone >= n:
            raise _err(s, f"{key}.drone", f"drone {f.drone} does not exist (drones are 0..{n - 1})")
        if f.rotor > 3:
            raise _err(s, f"{key}.rotor", f"rotor {f.rotor} does not exist (rotors are 0..3)")
        step = int(round(f.time / timing.dt))
        if step >= timing.n_steps:
            continue
        p = platforms[f.drone]
        lo = -math.inf if p.thrust_min is None else p.thrust_min
        hi = math.inf if p.thrust_max is None else p.thrust_max
        detail = RotorFault.describe(f.drone, f.rotor, f.kind, f.thrust_factor, f.value, lo, hi)
        out.append(RotorFault(f.drone, f.rotor, step, step * timing.dt, f.kind, f.thrust_factor,
                              f.value, detail))  # fmt: skip
    return tuple(sorted(out, key=lambda f: f.step))


def _check_wind_altitude(s: Scenario, positions: np.ndarray) -> None:
    """The turbulence's default altitude (the drones' mean initial one) within the Dryden
    low-altitude model (an explicit ``altitude`` is checked by the schema)."""
    wind = s.truth.wind
    if wind is None or wind.turbulence is None or wind.turbulence.altitude is not None:
        return
    h = float(positions[:, 2].mean())
    if h > MAX_ALTITUDE_M:
        raise _err(
            s, "truth.wind.turbulence.altitude",
            f"the drones' mean initial altitude {h:g} m is above the {MAX_ALTITUDE_M:g} m "
            "(1000 ft) of the low-altitude Dryden model: give altitude",
        )  # fmt: skip


def _controller(s: Scenario) -> type[Controller]:
    """The class of ``controller.kind``, checked against the telemetry contract and the
    backend (see :mod:`ppfc_mj.control.base`)."""
    kind = s.controller.kind
    try:
        cls = controller_class(kind)
    except ControllerLookupError as exc:
        raise _err(s, "controller.kind", str(exc)) from None
    widths = dict(cls.telemetry_widths)
    lacking = [name for name in REQUIRED_TELEMETRY if widths.get(name) != 3]
    if lacking:
        raise _err(
            s, "controller.kind",
            f"{kind}: telemetry_widths must hold {', '.join(lacking)} with 3 values per drone "
            f"(every controller logs {', '.join(REQUIRED_TELEMETRY)}: docs/api.md)",
        )  # fmt: skip
    if s.controller.backend == "numba" and not has_compiled_step(cls):
        raise _err(
            s, "controller.backend",
            f"controller '{kind}' has no compiled step: use controller.backend: numpy",
        )  # fmt: skip
    return cls


def _platforms(s: Scenario) -> tuple[Platform, ...]:
    """One :class:`Platform` per drone: the scenario's ``platform`` with per-drone overrides."""
    try:
        default = Platform(**s.platform.model_dump(exclude={"preset"}))
    except PlatformError as exc:
        raise _err(s, f"platform.{exc.key}", exc.reason) from None
    out = []
    for i, drone in enumerate(s.drones):
        override = drone.platform.model_dump(exclude_none=True)
        try:
            out.append(replace(default, **override) if override else default)
        except PlatformError as exc:
            raise _err(s, f"drones[{i}].platform.{exc.key}", exc.reason) from None
    return tuple(out)


def _initial_states(s: Scenario) -> tuple[InitialState, ...]:
    """Initial position, velocity, attitude (deg -> rad) and body rates (deg/s -> rad/s)."""
    return tuple(
        InitialState(
            position=d.position,
            velocity=d.velocity,
            attitude=tuple(math.radians(a) for a in d.attitude_deg),
            body_rates=tuple(math.radians(w) for w in d.body_rates_deg),
        )
        for d in s.drones
    )


def _topology(s: Scenario) -> Topology:
    n = s.n_drones
    pin = s.topology.pinning
    if len(pin) != n:
        raise _err(s, "topology.pinning", f"has {len(pin)} entries for {n} drones")
    edges = []
    for k, e in enumerate(s.topology.edges):
        for key in ("receiver", "sender"):
            if getattr(e, key) >= n:
                raise _err(
                    s, f"topology.edges[{k}].{key}", f"drone {getattr(e, key)} does not exist "
                    f"(drones are 0..{n - 1})"
                )  # fmt: skip
        if e.receiver == e.sender:
            raise _err(s, f"topology.edges[{k}]", "a drone cannot be its own neighbour")
        edges.append((e.receiver, e.sender, e.weight))
        if e.both_ways:
            edges.append((e.sender, e.receiver, e.weight))
    try:
        return Topology.from_edges(n, dict(enumerate(pin)), edges)
    except TopologyError as exc:
        raise _err(s, "topology", str(exc)) from None


def _funnel(s: Scenario) -> Funnel:
    n, f = s.n_drones, s.funnel
    arr = {k: np.tile(np.asarray(getattr(f, k), dtype=float), (n, 1))
           for k in ("rho0", "rho_inf", "decay")}  # fmt: skip
    for k, v in arr.items():
        if np.any(v <= 0):
            raise _err(s, f"funnel.{k}", "must be > 0 on every axis")
    if np.any(arr["rho_inf"] > arr["rho0"]):
        raise _err(s, "funnel.rho_inf", "must not exceed rho0")
    return Funnel(**arr)
