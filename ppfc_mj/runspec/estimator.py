"""The ``estimator`` block resolved: the sensors' numbers (preset, overrides, ``noise_scale``)
and the estimator's model of them, both from the same values (the estimator is tuned to the
sensors' datasheet)."""

from __future__ import annotations

from typing import Any

from ppfc_mj.errors import ScenarioError
from ppfc_mj.estimation.filters import EstimatorSpec
from ppfc_mj.scenario import Scenario
from ppfc_mj.world.imu import SENSOR_PRESETS, SensorParams

__all__ = ["estimator_of", "resolved_sensors"]

_NOISE = {  # the terms noise_scale multiplies
    "imu": ("accel_noise", "accel_bias", "accel_bias_walk", "gyro_noise", "gyro_bias",
            "gyro_bias_walk"),
    "position_fix": ("noise",),
    "attitude_fix": ("noise",),
}  # fmt: skip


def resolved_sensors(s: Scenario) -> dict[str, dict[str, Any]]:
    """``imu``, ``position_fix``, ``attitude_fix``: the preset's values, the keys the scenario
    gives in their place, the noise terms times ``noise_scale``."""
    e = s.estimator
    out: dict[str, dict[str, Any]] = {}
    for block, preset in SENSOR_PRESETS[e.preset].items():
        given = getattr(e, block).model_dump(exclude_none=True)
        values = {**preset, **given}
        for key in _NOISE[block]:
            values[key] = float(values[key]) * e.noise_scale
        out[block] = values
    return out


def _steps(s: Scenario, key: str, seconds: float, *, period: bool) -> int:
    """``seconds`` in control periods: a period is at least one, a latency may be zero."""
    steps = int(round(seconds * s.physics.control_rate))
    if period and steps < 1:
        raise ScenarioError(s.source_file, key, f"{1 / seconds:g} Hz is faster than the control "
                            f"rate {s.physics.control_rate:g} Hz")  # fmt: skip
    return steps


def estimator_of(s: Scenario) -> tuple[SensorParams, EstimatorSpec] | None:
    """The sensors and the estimator of an estimating run (``ekf``, ``complementary``), else
    ``None``. The IMU is read at every control step."""
    e = s.estimator
    if e.kind in ("truth", "ekf", "complementary") and any(
        v > 0 for k, v in s.sensors.model_dump().items() if k != "kind"
    ):
        why = f"its Gaussian noise is for estimator.kind noisy, not {e.kind}: set it to zero"
        raise ScenarioError(s.source_file, "sensors", why)
    if not e.estimating:
        return None
    r = resolved_sensors(s)
    imu, fix, att = r["imu"], r["position_fix"], r["attitude_fix"]
    dt = 1.0 / s.physics.control_rate
    fix_every = _steps(s, "estimator.position_fix.rate", 1.0 / fix["rate"], period=True)
    att_every = _steps(s, "estimator.attitude_fix.rate", 1.0 / att["rate"], period=True)
    fix_delay = _steps(s, "estimator.position_fix.latency", fix["latency"], period=False)
    att_delay = _steps(s, "estimator.attitude_fix.latency", att["latency"], period=False)
    enabled = bool(att["enabled"])
    sensors = SensorParams(
        dt, s.physics.gravity, imu["accel_noise"], imu["accel_bias"], imu["accel_bias_walk"],
        imu["gyro_noise"], imu["gyro_bias"], imu["gyro_bias_walk"], fix_every, fix["noise"],
        fix_delay, fix["dropout"], enabled, att_every, att["noise"], att_delay,
    )  # fmt: skip
    c = e.complementary
    spec = EstimatorSpec(
        e.kind, dt, s.physics.gravity,
        qa=imu["accel_noise"] ** 2 / dt, qb=imu["accel_bias_walk"] ** 2 * dt,
        qg=imu["gyro_noise"] ** 2 / dt, qgb=imu["gyro_bias_walk"] ** 2 * dt,
        accel_bias_var=imu["accel_bias"] ** 2, gyro_bias_var=imu["gyro_bias"] ** 2,
        fix_var=fix["noise"] ** 2, fix_delay=fix_delay, fix_period=fix_every * dt,
        att_var=att["noise"] ** 2, att_delay=att_delay, att_period=att_every * dt,
        compensate=e.latency_compensation, position_bandwidth=c.position_bandwidth,
        attitude_bandwidth=c.attitude_bandwidth, bias_bandwidth=c.bias_bandwidth,
    )  # fmt: skip
    return sensors, spec
