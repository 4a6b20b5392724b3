"""Schema of the ``controller`` block: the kind, the ppfc gains and the baselines' blocks."""

from __future__ import annotations

import difflib
import re
from typing import Annotated, Any, Literal

from pydantic import Field, field_validator

from ppfc_mj.scenario.schema.types import (
    Float,
    Int,
    NonNegFloat,
    PosFloat,
    Strict,
    Vec3,
    per_axis,
)

__all__ = ["BUILTIN_CONTROLLERS", "ControllerConfig", "CONTROLLER_CONFIGS", "PPFCConfig"]


class ObserverConfig(Strict):
    enabled: bool = True
    gain_position: PosFloat = 250.0
    gain_attitude: PosFloat = 250.0


class NetworkConfig(Strict):
    enabled: bool = True
    n_nodes: Annotated[Int, Field(ge=1, le=1000)] = 9
    scale: PosFloat = 250.0
    gamma: NonNegFloat = 1.0
    leakage: NonNegFloat = 2.0
    position_span: PosFloat = 4.0
    position_width: PosFloat = 2.0
    attitude_span: PosFloat = 2.0
    attitude_width: PosFloat = 1.0


class ModelConfig(Strict):
    """``controller.model``: the mass and inertia every drone's controller believes it has
    (``null``: the true ones, each drone its own), to study parametric error; the plant keeps
    the true values."""

    mass: PosFloat | None = None  # kg
    inertia: Vec3 | None = None  # kg m^2, per-axis

    _axis = field_validator("inertia", mode="before")(per_axis)

    @field_validator("inertia")
    @classmethod
    def _positive(cls, v: Vec3 | None) -> Vec3 | None:
        if v is not None and any(x <= 0 for x in v):
            raise ValueError("every principal moment must be > 0")
        return v


class CommandFilterConfig(Strict):
    natural_frequency: PosFloat = 50.0
    damping: PosFloat = 1.0


class PIDConfig(Strict):
    """``controller.pid``: cascaded PID (``controller.kind: pid``, :mod:`ppfc_mj.control.pid`).

    Gains are per unit mass / inertia (accelerations), *per-axis*; ``null`` (the default) takes
    them from ``defaults``: ``crazyflie`` (gym-pybullet-drones' DSL PID per unit mass, PX4's
    attitude loop), ``px4`` (PX4's position cascade as one PID) or ``ppf_poles`` (the poles of
    the PPF law's linearization plus an integral pole at ``integral_pole_ratio`` times the
    natural frequency); ``docs/baselines.md``. ``observer: true`` adds the PPF controller's
    position disturbance observer (``controller.observer.gain_position``)."""

    defaults: Literal["crazyflie", "px4", "ppf_poles"] = "crazyflie"
    observer: bool = False
    kp: Vec3 | None = None  # 1/s^2: position error -> formation-error acceleration
    ki: Vec3 | None = None  # 1/s^3
    kd: Vec3 | None = None  # 1/s
    integral_pole_ratio: PosFloat = 0.2
    integral_limit: PosFloat = 2.0  # m/s^2: anti-windup, |ki * integral| <= this per axis
    angle_gain: Vec3 | None = None  # 1/s: attitude error -> rate setpoint
    rate_gain: Vec3 | None = None  # 1/s: rate error -> angular acceleration
    rate_integral: Vec3 | None = None  # 1/s^2: rate-loop integral action (0: none)
    rate_integral_limit: PosFloat = 5.0  # rad/s^2: anti-windup of the rate integral

    _axis = field_validator(
        "kp", "ki", "kd", "angle_gain", "rate_gain", "rate_integral", mode="before"
    )(per_axis)


class SMCConfig(Strict):
    """``controller.smc``: sliding-mode control with a boundary layer (``controller.kind: smc``,
    :mod:`ppfc_mj.control.smc`). ``null`` gains come from ``defaults`` (``docs/baselines.md``):
    ``crazyflie`` gives the linear part the Crazyflie PID's stiffness and the PX4 attitude poles
    of ``pid`` and sizes ``K = switching_margin * bound`` (``bound`` ``null``: from the
    scenario's documented disturbance, :mod:`ppfc_mj.runspec.design`), ``phi = K / layer_gain``;
    ``ppf_poles`` is the PPF law's linearization (``K = rho_inf beta``, ``phi = rho_inf o``)."""

    defaults: Literal["crazyflie", "ppf_poles"] = "crazyflie"
    bound: Vec3 | None = None  # m/s^2: sup |d| the switching term must dominate, per axis
    switching_margin: Annotated[Float, Field(gt=1.0)] = 1.5  # K / bound
    layer_gain: PosFloat = 10.0  # 1/s: K / phi, the linear gain inside the layer
    integral_surface: bool = False  # s = E_dot + 2 lambda E + lambda^2 int E
    integral_limit: PosFloat = 2.0  # m/s^2: |lambda^2 int E| <= this per axis
    observer: bool = False

    surface: Vec3 | None = None  # lambda, 1/s: s = E_dot + lambda E
    linear_gain: Vec3 | None = None  # k, 1/s: s_dot = -k s - K sat(s / phi)
    switching_gain: Vec3 | None = None  # K, m/s^2
    boundary_layer: Vec3 | None = None  # phi, m/s
    attitude_surface: Vec3 | None = None  # 1/s
    attitude_linear_gain: Vec3 | None = None  # 1/s
    attitude_switching_gain: Vec3 | None = None  # rad/s^2
    attitude_boundary_layer: Vec3 | None = None  # rad/s

    _axis = field_validator(
        "bound", "surface", "linear_gain", "switching_gain", "boundary_layer", "attitude_surface",
        "attitude_linear_gain", "attitude_switching_gain", "attitude_boundary_layer",
        mode="before",
    )(per_axis)  # fmt: skip


class GeometricConfig(Strict):
    """``controller.geometric``: Lee, Leok and McClamroch's SE(3) tracking controller
    (``controller.kind: geometric``, :mod:`ppfc_mj.control.geometric`). Gains per unit mass
    and inertia (``k_x / m``, ``k_v / m``, ``k_R / J``, ``k_Omega / J``), *per-axis*; ``null``
    gains come from ``defaults`` (``rotorpy``: RotorPy's SE(3) gains; ``ppf_poles``: the rule of
    ``docs/baselines.md``). ``observer: true`` adds the PPF
    controller's position disturbance observer (``controller.observer.gain_position``)."""

    defaults: Literal["rotorpy", "ppf_poles"] = "rotorpy"
    observer: bool = False
    kx: Vec3 | None = None  # 1/s^2
    kv: Vec3 | None = None  # 1/s
    kr: Vec3 | None = None  # 1/s^2
    komega: Vec3 | None = None  # 1/s

    _axis = field_validator("kx", "kv", "kr", "komega", mode="before")(per_axis)


BUILTIN_CONTROLLERS = ("ppfc", "pid", "smc", "geometric")
"""The controller kinds that ship; ``module:Class`` names a user's controller (``docs/api.md``)."""
_USER_KIND = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


class ControllerConfig(Strict):
    """``controller``: which controller flies (``kind``), the keys of every controller, and each
    kind's gain block. The top-level gains (``kp1`` ... ``attitude_model``) are the ``ppfc``
    block (:mod:`ppfc_mj.control.ppfc`), at the top so that files without ``kind`` keep their
    meaning; ``pid``, ``smc`` and ``geometric`` hold theirs, and ``params`` a user controller's.
    Switching ``kind`` (``--set controller.kind=pid``) keeps every block: only the one of the
    flying kind is used."""

    kind: str = "ppfc"
    # The closed loop's and every controller's keys.
    on_breach: Literal["stop", "continue"] = "stop"
    breach_clamp: Annotated[Float, Field(gt=0.5, lt=1.0)] = 0.999
    max_tilt_deg: Annotated[Float, Field(gt=0, lt=90)] = 75.0
    min_vertical_thrust: Annotated[Float, Field(gt=0, le=1)] = 0.1
    backend: Literal["numba", "numpy"] = "numba"
    engine: Literal["auto", "callback", "loop"] = "auto"
    # ppfc: the paper's controller.
    kp1: Vec3 = (2.0, 2.0, 1.0)
    kp2: Vec3 = (10.0, 1.0, 0.4)
    ka1: Vec3 = (2.0, 2.0, 2.0)
    ka2: Vec3 = (20.0, 50.0, 30.0)
    beta_position: NonNegFloat = 0.5
    beta_attitude: NonNegFloat = 0.5
    width_position: PosFloat = 0.5
    width_attitude: PosFloat = 0.5
    thrust_mode: Literal["paper", "norm"] = "paper"
    # The baselines' collective thrust from their thrust vector (docs/baselines.md).
    thrust_mapping: Literal["projected", "tilt_compensated", "norm"] = "tilt_compensated"
    coupling: Literal["inverse", "distributed"] | None = None  # None: build decides
    position_law: Literal["normalized", "literal"] = "normalized"
    observer: ObserverConfig = ObserverConfig()
    network: NetworkConfig = NetworkConfig()
    command_filter: CommandFilterConfig = CommandFilterConfig()
    roll_pitch_yaw: Literal["reference", "measured"] = "reference"
    attitude_model: Literal["paper", "rigid_body"] = "paper"
    model: ModelConfig = ModelConfig()  # what the controller believes of the airframe
    # The baselines' gain blocks, and a user controller's parameters.
    pid: PIDConfig = PIDConfig()
    smc: SMCConfig = SMCConfig()
    geometric: GeometricConfig = GeometricConfig()
    params: dict[str, Any] = {}

    _axis = field_validator("kp1", "kp2", "ka1", "ka2", mode="before")(per_axis)

    @field_validator("kp1", "kp2", "ka1", "ka2")
    @classmethod
    def _positive_gains(cls, v: Vec3) -> Vec3:
        if any(g <= 0 for g in v):
            raise ValueError("every gain must be > 0")
        return v

    @field_validator("kind")
    @classmethod
    def _known_kind(cls, v: str) -> str:
        if v in BUILTIN_CONTROLLERS or _USER_KIND.match(v):
            return v
        close = difflib.get_close_matches(v, BUILTIN_CONTROLLERS, n=1, cutoff=0.5)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise ValueError(
            f"unknown kind {v!r}{hint} (kinds: {', '.join(BUILTIN_CONTROLLERS)}; or "
            "module:Class, a controller of your own)"
        )


PPFCConfig = ControllerConfig  # the ppfc keys are the controller block's top level
CONTROLLER_CONFIGS = (ControllerConfig,)
