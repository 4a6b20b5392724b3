"""Schema of the ``estimator`` block: what stands between the sensors and the controller.

``kind: noisy`` (the default) is the true state plus the ``sensors`` block's Gaussian noise;
``truth`` the true state; ``ekf`` and ``complementary`` estimate the state from an IMU and
position/attitude fixes (:mod:`ppfc_mj.world.imu`, :mod:`ppfc_mj.estimation`). The sensors'
numbers come from ``preset`` (:data:`~ppfc_mj.world.imu.SENSOR_PRESETS`), any key given here
overrides the preset's, and ``noise_scale`` multiplies every noise and bias term (the knob of
the noise-envelope sweep). ``docs/estimation.md`` documents every key.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from ppfc_mj.scenario.schema.types import Float, NonNegFloat, PosFloat, Strict

__all__ = ["EstimatorConfig", "ImuConfig", "PositionFixConfig", "AttitudeFixConfig"]


class ImuConfig(Strict):
    """``estimator.imu``: densities per sqrt(Hz), turn-on biases (1 sigma); None: the preset's."""

    accel_noise: NonNegFloat | None = None  # m/s^2/sqrt(Hz)
    accel_bias: NonNegFloat | None = None  # m/s^2
    accel_bias_walk: NonNegFloat | None = None  # m/s^3/sqrt(Hz)
    gyro_noise: NonNegFloat | None = None  # rad/s/sqrt(Hz)
    gyro_bias: NonNegFloat | None = None  # rad/s
    gyro_bias_walk: NonNegFloat | None = None  # rad/s^2/sqrt(Hz)


class PositionFixConfig(Strict):
    """``estimator.position_fix``: motion capture or GNSS; None: the preset's."""

    rate: PosFloat | None = None  # Hz (rounded to a whole number of control periods)
    noise: NonNegFloat | None = None  # m, 1 sigma per axis
    latency: NonNegFloat | None = None  # s (rounded to control periods)
    dropout: Annotated[Float, Field(ge=0, lt=1)] | None = None  # probability a fix is lost


class AttitudeFixConfig(Strict):
    """``estimator.attitude_fix``: motion-capture orientation or an AHRS; None: the preset's."""

    enabled: bool | None = None
    rate: PosFloat | None = None  # Hz
    noise: NonNegFloat | None = None  # rad, 1 sigma per axis
    latency: NonNegFloat | None = None  # s


class ComplementaryConfig(Strict):
    """``estimator.complementary``: the fixed-gain filters' crossover frequencies, rad/s."""

    position_bandwidth: PosFloat = 6.0
    attitude_bandwidth: PosFloat = 10.0
    bias_bandwidth: NonNegFloat = 0.5


class EstimatorConfig(Strict):
    """``estimator``: the kind, the sensors (a preset and overrides), the filter's settings."""

    kind: Literal["truth", "noisy", "ekf", "complementary"] = "noisy"
    preset: Literal["mocap_lab", "outdoor_gnss"] = "mocap_lab"
    noise_scale: NonNegFloat = 1.0
    imu: ImuConfig = ImuConfig()
    position_fix: PositionFixConfig = PositionFixConfig()
    attitude_fix: AttitudeFixConfig = AttitudeFixConfig()
    latency_compensation: bool = True
    complementary: ComplementaryConfig = ComplementaryConfig()

    @property
    def estimating(self) -> bool:
        """Whether a filter stands between the sensors and the controller."""
        return self.kind in ("ekf", "complementary")
