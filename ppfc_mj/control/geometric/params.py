"""The geometric controller's parameters, and their defaults.

Gains are per unit mass and inertia, per axis (x, y, z of the world for ``kx``, ``kv``; body
roll, pitch, yaw for ``kr``, ``komega``). ``None`` in ``controller.geometric`` takes them from
``geometric.defaults``: ``rotorpy`` (the default, :data:`ROTORPY`: a published practice, per
unit mass and inertia so the closed-loop frequencies carry over), or ``ppf_poles``, the PPF
law's linearized poles (:mod:`ppfc_mj.control.gain_rule`): ``kx = l1 l2`` and
``kv = l1 + l2`` of the position poles, ``kr = l1 l2`` and ``komega = l1 + l2`` of the attitude
poles, so each axis has the closed loop ``e_ddot + (l1 + l2) e_dot + l1 l2 e = 0`` of the PPF
law near its operating point.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppfc_mj.control.gain_rule import ppf_poles
from ppfc_mj.control.laws.cascade import THRUST_MAPPINGS

__all__ = ["GeometricGains", "ROTORPY"]

ROTORPY = {
    "kx": (6.5, 6.5, 15.0),
    "kv": (4.0, 4.0, 9.0),
    "kr": (544.0, 544.0, 544.0),
    "komega": (46.64, 46.64, 46.64),
}
"""``geometric.defaults: rotorpy``: RotorPy's SE(3) controller gains (``rotorpy/controllers/
quadrotor_control.py``, Hummingbird), per unit mass (``kp_pos``, ``kd_pos``) and per unit
inertia (``kp_att``, ``kd_att``)."""

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class GeometricGains:
    """Gains and settings of the geometric controller.

    Attributes:
        kx, kv: position gains per unit mass, 1/s^2 and 1/s (``k_x / m``, ``k_v / m``).
        kr, komega: attitude gains per unit inertia, 1/s^2 and 1/s (``k_R / J``,
            ``k_Omega / J``), per body axis.
        filter_frequency, filter_damping: the command filter of the thrust direction (rad/s,
            -), the PPF law's ``controller.command_filter``.
        max_tilt_deg, min_vertical_thrust: ``limit_thrust_vector``'s limits (deg; fraction of
            ``m g``).
        coupling: ``inverse`` or ``distributed`` (``controller.coupling``, resolved by build).
        thrust_mapping: ``controller.thrust_mapping`` (Lee et al.'s own is ``projected``).
        observer, observer_gain: the position disturbance observer (``geometric.observer``) and
            its gain, 1/s (``controller.observer.gain_position``).
    """

    kx: Vec3
    kv: Vec3
    kr: Vec3
    komega: Vec3
    filter_frequency: float = 50.0
    filter_damping: float = 1.0
    max_tilt_deg: float = 75.0
    min_vertical_thrust: float = 0.1
    coupling: str = "inverse"
    thrust_mapping: str = "tilt_compensated"
    observer: bool = False
    observer_gain: float = 250.0

    @property
    def thrust_code(self) -> int:
        """The index of :attr:`thrust_mapping` in ``THRUST_MAPPINGS``."""
        return THRUST_MAPPINGS.index(self.thrust_mapping)

    def __post_init__(self) -> None:
        for name in ("kx", "kv", "kr", "komega"):
            value = getattr(self, name)
            if len(value) != 3 or not all(np.isfinite(value)) or min(value) <= 0:
                raise ValueError(f"geometric.{name} must be three gains > 0, got {value}")
        if not 0.0 < self.max_tilt_deg < 90.0:
            raise ValueError(f"max_tilt_deg must be in (0, 90), got {self.max_tilt_deg}")
        if not 0.0 < self.min_vertical_thrust <= 1.0:
            raise ValueError(
                f"min_vertical_thrust must be in (0, 1], got {self.min_vertical_thrust}"
            )

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> GeometricGains:
        """The gains of a ``controller`` block (a plain mapping): ``geometric``'s keys, each
        ``None`` from the rule of the block's ``ppfc`` gains."""
        block = config["geometric"]
        if block.get("defaults", "rotorpy") == "rotorpy":
            rule = dict(ROTORPY)
        else:
            position, attitude = ppf_poles(config)
            rule = {
                "kx": position.stiffness,
                "kv": position.damping_gain,
                "kr": attitude.stiffness,
                "komega": attitude.damping_gain,
            }
        gains = {
            name: tuple(float(x) for x in (default if block[name] is None else block[name]))
            for name, default in rule.items()
        }
        return cls(
            **gains,
            filter_frequency=config["command_filter"]["natural_frequency"],
            filter_damping=config["command_filter"]["damping"],
            max_tilt_deg=config["max_tilt_deg"],
            min_vertical_thrust=config["min_vertical_thrust"],
            coupling=config.get("coupling") or "inverse",
            thrust_mapping=config.get("thrust_mapping", "tilt_compensated"),
            observer=bool(block.get("observer", False)),
            observer_gain=float(config["observer"]["gain_position"]),
        )
