"""The scenario schema: every key, its type, range and default (pydantic, strict).

``docs/scenarios.md`` documents every key with unit and meaning. Unknown keys, NaN, booleans for
numbers and out-of-range values are rejected here; cross-field checks that need the built pieces
(topology reachability, ``|E(0)| < rho0``, ...) are made by :mod:`ppfc_mj.runspec`.

One module per part of a scenario: :mod:`.world` (physics, platforms, truth, sensors),
:mod:`.reference`, :mod:`.controller`, :mod:`.comm` (the channel between the drones); this one
holds the drones, the formation and the top level. Kinds: ``reference.path``, ``reference.yaw``
and ``controller`` are unions discriminated by their ``kind`` key; a new kind is one config
class (plus its implementation module, registered under the same name:
:mod:`ppfc_mj.reference`, :mod:`ppfc_mj.control`).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, get_args

from pydantic import Field, ValidationInfo, field_validator

from ppfc_mj.errors import ScenarioError
from ppfc_mj.scenario.formations import layout_problem
from ppfc_mj.scenario.schema.comm import CommunicationConfig
from ppfc_mj.scenario.schema.controller import (
    BUILTIN_CONTROLLERS,
    CONTROLLER_CONFIGS,
    ControllerConfig,
    GeometricConfig,
    PIDConfig,
    PPFCConfig,
    SMCConfig,
)
from ppfc_mj.scenario.schema.estimator import EstimatorConfig
from ppfc_mj.scenario.schema.faults import FaultConfig
from ppfc_mj.scenario.schema.reference import PATH_CONFIGS, YAW_CONFIGS, ReferenceConfig
from ppfc_mj.scenario.schema.safety import ObstacleConfig, SafetyFilterConfig
from ppfc_mj.scenario.schema.schedule import ScheduleEntry
from ppfc_mj.scenario.schema.types import (
    Float,
    Int,
    NonNegFloat,
    PosFloat,
    Seed,
    Strict,
    Vec3,
    per_axis,
)
from ppfc_mj.scenario.schema.world import (
    PhysicsConfig,
    PlatformConfig,
    PlatformOverride,
    SensorConfig,
    SinusoidConfig,
    TruthConfig,
)

__all__ = [
    "Scenario",
    "Bound",
    "EXPECTABLE",
    "EXPECT_REASON",
    "UNION_TAGS",
    "PATH_CONFIGS",
    "YAW_CONFIGS",
    "CONTROLLER_CONFIGS",
    "BUILTIN_CONTROLLERS",
    "ControllerConfig",
    "PPFCConfig",
    "PIDConfig",
    "SMCConfig",
    "GeometricConfig",
    "PhysicsConfig",
    "PlatformConfig",
    "PlatformOverride",
    "SinusoidConfig",
    "TruthConfig",
    "SensorConfig",
    "EstimatorConfig",
    "ReferenceConfig",
    "CommunicationConfig",
    "FaultConfig",
    "SafetyFilterConfig",
    "ObstacleConfig",
    "ScheduleEntry",
]

EXPECTABLE = (
    "safe",
    "min_distance_m",
    "collisions",
    "funnel_breaches",
    "max_funnel_ratio",
    "mse_position_m2",
    "mse_attitude_rad2",
    "mean_thrust_n",
    "convergence_time_s",
    "final_position_error_m",
    "obstacle_clearance_min_m",
    "obstacle_contacts",
    "filter_acted_fraction",
    "filter_correction_max_ms2",
)
"""Summary metrics a scenario may state an expectation for (``expect``); ``expect.because`` says
in words why (shown beside the verdict)."""
EXPECT_REASON = "because"


class DroneConfig(Strict):
    position: Vec3
    offset: Vec3 = (0.0, 0.0, 0.0)
    velocity: Vec3 = (0.0, 0.0, 0.0)
    attitude_deg: Vec3 = (0.0, 0.0, 0.0)
    body_rates_deg: Vec3 = (0.0, 0.0, 0.0)
    platform: PlatformOverride = PlatformOverride()


class EdgeConfig(Strict):
    receiver: Annotated[Int, Field(ge=0)]
    sender: Annotated[Int, Field(ge=0)]
    weight: PosFloat = 1.0
    both_ways: bool = False


class TopologyConfig(Strict):
    pinning: tuple[NonNegFloat, ...]
    edges: tuple[EdgeConfig, ...] = ()


class FunnelConfig(Strict):
    rho0: Vec3 = (2.5, 2.5, 2.5)
    rho_inf: Vec3 = (0.2, 0.2, 0.2)
    decay: Vec3 = (1.0, 1.0, 1.0)

    _axis = field_validator("rho0", "rho_inf", "decay", mode="before")(per_axis)


UNION_TAGS = frozenset(
    get_args(c.model_fields["kind"].annotation)[0] for c in (*PATH_CONFIGS, *YAW_CONFIGS)
) | {"bool", "Bound", "str", "[key]"}
"""Labels pydantic puts into error locations that are no scenario keys: the discriminated union
tags, the branches of ``expect``'s ``bool | Bound`` and the marker of a bad mapping key."""


class FormationConfig(Strict):
    """A generated formation (:mod:`ppfc_mj.scenario.formations`): replaces ``drones`` and
    ``topology``."""

    kind: Literal["grid", "v", "ring", "polygon"]
    count: Annotated[Int, Field(ge=1, le=1024)]
    spacing: PosFloat = 1.0
    topology: Literal["chain", "nearest"] = "nearest"
    v_angle_deg: Annotated[Float, Field(gt=0, lt=90)] = 45.0
    jitter: NonNegFloat = 0.0
    centre: bool = False
    sides: Int | None = Field(default=None, validate_default=True)

    @field_validator("centre")
    @classmethod
    def _centre(cls, centre: bool, info: ValidationInfo) -> bool:
        if centre and info.data.get("kind") in ("grid", "v"):
            raise ValueError("only a ring or a polygon has a centre")
        return centre

    @field_validator("sides")
    @classmethod
    def _layout(cls, sides: int | None, info: ValidationInfo) -> int | None:
        """A ring's or polygon's ``centre`` and ``sides`` fit ``count`` (formations.py)."""
        d = info.data
        if {"kind", "count", "spacing", "centre"} <= d.keys():
            reason = layout_problem(d["kind"], d["count"], d["spacing"], centre=d["centre"],
                                    sides=sides)  # fmt: skip
            if reason:
                raise ValueError(reason)
        return sides


class SafetyConfig(Strict):
    distance: PosFloat = 0.25
    obstacle_clearance: PosFloat = 0.125  # m: a drone centre's distance to obstacle surfaces
    require_certificate: bool = False
    allow_close_start: bool = False


class LoggingConfig(Strict):
    rate: PosFloat = 100.0


class MetricsConfig(Strict):
    settling_band: PosFloat = 0.05
    steady_after: NonNegFloat | None = None  # s; None: 10 s, or the last half of a shorter run

    def steady_start(self, duration: float) -> float:
        """Start (s) of the steady window: ``steady_after``, else ``min(10, duration / 2)``."""
        return self.steady_after if self.steady_after is not None else min(10.0, duration / 2)


class Bound(Strict):
    min: Float | None = None
    max: Float | None = None


class Scenario(Strict):
    """A validated scenario (schema only; :func:`ppfc_mj.runspec.build` makes its parts and runs
    the cross-field checks)."""

    name: Annotated[str, Field(min_length=1)]
    description: str = ""
    duration: Annotated[Float, Field(gt=0, le=3600)] = 40.0
    seed: Seed = 0
    physics: PhysicsConfig = PhysicsConfig()
    platform: PlatformConfig = PlatformConfig()
    truth: TruthConfig = TruthConfig()
    sensors: SensorConfig = SensorConfig()
    estimator: EstimatorConfig = EstimatorConfig()  # sensors -> estimate (schema.estimator)
    reference: ReferenceConfig = ReferenceConfig()
    drones: tuple[DroneConfig, ...] = Field(min_length=1)
    topology: TopologyConfig
    formation: FormationConfig | None = None  # generated drones and topology
    funnel: FunnelConfig = FunnelConfig()
    controller: ControllerConfig = ControllerConfig()
    communication: CommunicationConfig | None = None  # the channel between the drones
    faults: tuple[FaultConfig, ...] = ()  # rotors that weaken or stick (schema.faults)
    safety: SafetyConfig = SafetyConfig()
    safety_filter: SafetyFilterConfig = SafetyFilterConfig()  # the collision-avoidance filter
    obstacles: tuple[ObstacleConfig, ...] = ()  # static spheres and cylinders (schema.safety)
    formation_schedule: tuple[ScheduleEntry, ...] = ()  # reconfiguration (schema.schedule)
    logging: LoggingConfig = LoggingConfig()
    metrics: MetricsConfig = MetricsConfig()
    expect: dict[str, bool | Bound | str] = {}  # str: only ``because`` (load._check_expect)
    reproduces: Literal["paper"] | None = None  # the paper's Table 3 beside the measured values

    # Where it came from (not scenario keys).
    source_file: str | None = Field(default=None, exclude=True)
    source_text: str = Field(default="", exclude=True)
    overrides: tuple[str, ...] = Field(default=(), exclude=True)  # --set, --seed, --duration

    @property
    def n_drones(self) -> int:
        return len(self.drones)

    @property
    def physics_steps_per_control(self) -> int:
        return int(round(1.0 / (self.physics.timestep * self.physics.control_rate)))

    @property
    def physics_steps_per_log(self) -> int:
        return max(1, int(round(1.0 / (self.physics.timestep * self.logging.rate))))

    def with_overrides(self, *, seed: int | None = None, duration: float | None = None) -> Scenario:
        """A copy with ``seed`` and/or ``duration`` replaced (CLI ``--seed`` / ``--duration``)."""
        update: dict[str, Any] = {}
        given = [f"{k}={v}" for k, v in (("seed", seed), ("duration", duration)) if v is not None]
        if given:
            update["overrides"] = (*self.overrides, *given)
        if seed is not None:
            if seed < 0:
                raise ScenarioError(self.source_file, "seed", f"must be >= 0 (got {seed})")
            update["seed"] = seed
        if duration is not None:
            if not (math.isfinite(duration) and 0 < duration <= 3600):
                raise ScenarioError(
                    self.source_file,
                    "duration",
                    f"must be a finite value in (0, 3600] s (got {duration})",
                )
            update["duration"] = duration
        return self.model_copy(update=update)
