"""The PPF controller's parameters, with the paper's values as defaults."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["PPFCGains", "NetworkParams"]


@dataclass(frozen=True)
class NetworkParams:
    """RBF network settings (paper: gamma = 1, Gamma = 2, L = 250; inputs/centres unspecified)."""

    enabled: bool = True
    n_nodes: int = 9
    scale: float = 250.0  # the paper's L for the networks
    gamma: float = 1.0
    leakage: float = 2.0  # Gamma
    position_span: float = 4.0  # centres on [-span, span] m/s (input: velocity)
    position_width: float = 2.0
    attitude_span: float = 2.0  # rad/s (input: Euler rates)
    attitude_width: float = 1.0


@dataclass(frozen=True)
class PPFCGains:
    """Every gain of the paper; defaults are the paper's values (``beta`` is not given there)."""

    kp1: tuple[float, float, float] = (2.0, 2.0, 1.0)
    kp2: tuple[float, float, float] = (10.0, 1.0, 0.4)
    ka1: tuple[float, float, float] = (2.0, 2.0, 2.0)
    ka2: tuple[float, float, float] = (20.0, 50.0, 30.0)
    beta_position: float = 0.5
    beta_attitude: float = 0.5
    width_position: float = 0.5  # o_iX
    width_attitude: float = 0.5  # o_iXi
    observer_enabled: bool = True
    observer_gain_position: float = 250.0  # the paper's L_iX in the NDO
    observer_gain_attitude: float = 250.0  # the paper's L_iXi in the NDO
    network: NetworkParams = field(default_factory=NetworkParams)
    filter_frequency: float = 50.0  # rad/s, command filter for (phi_d, theta_d)
    filter_damping: float = 1.0
    thrust_mode: str = "paper"  # "paper": u_z / (c_phi c_theta); "norm": |u_s|
    coupling: str = "inverse"  # "inverse" (H^-1, paper) or "distributed" (h_ii, neighbours)
    position_law: str = "normalized"  # or "literal" (see control/laws/position.py)
    breach_clamp: float = 0.999  # |iota| is clamped here after a breach so the law stays finite
    max_tilt_deg: float = 75.0  # largest tilt of the thrust the position law may ask for
    min_vertical_thrust: float = 0.1  # floor of u_z as a fraction of m g
    roll_pitch_yaw: str = "reference"  # yaw in the roll/pitch inversion: "reference" (paper)
    # or "measured" (the drone's own yaw, which R e3 actually depends on)
    attitude_model: str = "paper"  # "paper" (u_r = I a, f2) or "rigid_body" (control/laws/attitude)

    def __post_init__(self) -> None:
        if not 0.0 < self.max_tilt_deg < 90.0:
            raise ValueError(f"max_tilt_deg must be in (0, 90), got {self.max_tilt_deg}")
        if not 0.0 < self.min_vertical_thrust <= 1.0:
            raise ValueError(
                f"min_vertical_thrust must be in (0, 1], got {self.min_vertical_thrust}"
            )
        for name, allowed in (
            ("thrust_mode", ("paper", "norm")),
            ("coupling", ("inverse", "distributed")),
            ("position_law", ("normalized", "literal")),
            ("roll_pitch_yaw", ("reference", "measured")),
            ("attitude_model", ("paper", "rigid_body")),
        ):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
