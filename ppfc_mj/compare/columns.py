"""The comparison's columns: what each row holds, as the table, JSON and CSV show it."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Column", "COLUMNS", "SUMMARY_KEYS", "VERDICT"]


@dataclass(frozen=True)
class Column:
    """A column of the table: the row's key, its heading, unit and number format."""

    key: str
    label: str
    unit: str = ""
    fmt: str = ""


COLUMNS = (
    Column("mse_position_m2", "MSE pos", "m^2", ".4g"),
    Column("mse_attitude_rad2", "MSE att", "rad^2", ".4g"),
    Column("mean_thrust_n", "thrust", "N", ".2f"),
    Column("convergence_time_s", "conv.", "s", ".2f"),
    Column("min_distance_m", "min dist", "m", ".3f"),
    Column("closest_pair", "closest pair"),
    Column("max_funnel_ratio", "max |E|/rho", "", ".3f"),
    Column("funnel_breaches", "breaches", "", "d"),
    Column("collisions", "contacts", "", "d"),
    Column("peak_position_error_transient_m", "transient peak", "m", ".3f"),
    Column("final_position_error_m", "steady max", "m", ".3f"),
    Column("rms_position_steady_m", "steady RMS", "m", ".4f"),
    Column("peak_rotor_command_n", "peak rotor", "N", ".1f"),
    Column("safety_filter", "filter"),
    Column("filter_acted_fraction", "filter acted", "", ".3f"),
    Column("verdict", "verdict"),
)
"""The table's columns after ``controller`` (the JSON and CSV rows hold these keys, the closest
pair as ``min_distance_pair`` and ``min_distance_time_s``, plus status, backend and wall time)."""
SUMMARY_KEYS = (
    "status", "mse_position_m2", "mse_attitude_rad2", "mean_thrust_n", "convergence_time_s",
    "min_distance_m", "min_distance_pair", "min_distance_time_s", "max_funnel_ratio",
    "funnel_breaches", "collisions", "peak_position_error_transient_m",
    "final_position_error_m", "rms_position_steady_m", "steady_after_s", "safe", "wall_time_s",
    "safety_filter", "filter_acted_fraction", "filter_correction_max_ms2",
)  # fmt: skip
VERDICT = {True: "SAFE", False: "UNSAFE", None: "UNKNOWN"}
