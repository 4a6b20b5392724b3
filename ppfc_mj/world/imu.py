"""The sensors an estimator reads: an IMU, a position fix and an optional attitude fix.

The plant knows the truth; :class:`SensorSuite` makes what a drone's sensors would report of it
at every control step (``estimator.kind: ekf | complementary``; :mod:`ppfc_mj.estimation` turns
the readings into the state the controller sees):

- IMU, read once per control step (its rate is ``physics.control_rate``):
  the accelerometer's specific force in the body frame ``f = R^T (a - g) + b_a + n_a`` (m/s^2)
  and the gyroscope's body rates ``w_m = w + b_g + n_g`` (rad/s). ``a`` is the mean
  acceleration over the last control period (``(v_c - v_{c-1}) / T``: what a delta-velocity IMU
  integrates), ``g = (0, 0, -gravity)``. White noise of density ``accel_noise``
  (m/s^2/sqrt(Hz)) and ``gyro_noise`` (rad/s/sqrt(Hz)): per-sample standard deviation
  ``density / sqrt(T)``. Biases: a turn-on value drawn once (standard deviation ``accel_bias``
  m/s^2, ``gyro_bias`` rad/s) that walks with ``accel_bias_walk`` (m/s^3/sqrt(Hz)) and
  ``gyro_bias_walk`` (rad/s^2/sqrt(Hz)): ``b += walk sqrt(T) z`` each control step.
- Position fix (motion capture, GNSS): every ``fix_every`` control steps, the true position of
  ``fix_delay`` control steps earlier plus white noise of ``fix_noise`` m; each fix of each
  drone is lost with probability ``dropout``.
- Attitude fix (motion-capture orientation, an AHRS): every ``att_every`` control steps, the
  true attitude of ``att_delay`` steps earlier rotated by a small random rotation
  (``att_noise`` rad per axis).

All draws come from the run's own generator ``default_rng([seed, SENSOR_STREAM])``, so the
main generator (``sensors``' Gaussian noise, the controllers) is unchanged.
:data:`SENSOR_PRESETS` holds the named sets of these numbers (``estimator.preset``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppfc_mj.rotation import quat_exp, quat_mul

__all__ = [
    "SensorParams",
    "Readings",
    "SensorSuite",
    "SENSOR_PRESETS",
    "SENSOR_STREAM",
]

SENSOR_STREAM = 0x696D75  # "imu": the suite's generator is default_rng([seed, this])

SENSOR_PRESETS: dict[str, dict[str, dict[str, float | bool]]] = {
    # A Crazyflie-class quadrotor (BMI088-class IMU) in a motion-capture lab (Vicon/OptiTrack).
    "mocap_lab": {
        "imu": {
            "accel_noise": 2.0e-3,
            "accel_bias": 0.05,
            "accel_bias_walk": 1.0e-4,
            "gyro_noise": 3.0e-4,
            "gyro_bias": 5.0e-3,
            "gyro_bias_walk": 1.0e-5,
        },
        "position_fix": {"rate": 100.0, "noise": 1.0e-3, "latency": 0.01, "dropout": 0.01},
        "attitude_fix": {"enabled": True, "rate": 100.0, "noise": 5.0e-3, "latency": 0.01},
    },  # fmt: skip
    # Outdoors: RTK-class GNSS at 10 Hz with 100 ms latency, a consumer IMU and an AHRS-class
    # attitude reference (accelerometer tilt and magnetometer heading) at 50 Hz.
    "outdoor_gnss": {
        "imu": {
            "accel_noise": 4.0e-3,
            "accel_bias": 0.1,
            "accel_bias_walk": 5.0e-4,
            "gyro_noise": 5.0e-4,
            "gyro_bias": 1.0e-2,
            "gyro_bias_walk": 5.0e-5,
        },
        "position_fix": {"rate": 10.0, "noise": 0.02, "latency": 0.1, "dropout": 0.05},
        "attitude_fix": {"enabled": True, "rate": 50.0, "noise": 0.017, "latency": 0.0},
    },  # fmt: skip
}
"""Named sensor sets (``estimator.preset``); units as in the module docstring."""


@dataclass(frozen=True)
class SensorParams:
    """The sensors of a run, resolved to SI units and control steps (module docstring)."""

    control_dt: float  # s
    gravity: float  # m/s^2 (the true one)
    accel_noise: float
    accel_bias: float
    accel_bias_walk: float
    gyro_noise: float
    gyro_bias: float
    gyro_bias_walk: float
    fix_every: int
    fix_noise: float
    fix_delay: int
    dropout: float
    att_enabled: bool
    att_every: int
    att_noise: float
    att_delay: int


@dataclass
class Readings:
    """What the sensors report at one control step.

    Attributes:
        accel: ``(n, 3)`` specific force, body frame, m/s^2. gyro: ``(n, 3)`` body rates, rad/s.
        fix: ``(n, 3)`` position fix, world frame, m; fix_ok: ``(n,)`` 1.0 where one arrived.
        att: ``(n, 4)`` attitude fix (quaternion wxyz); att_ok: ``(n,)`` 1.0 where one arrived.
    """

    accel: np.ndarray
    gyro: np.ndarray
    fix: np.ndarray
    fix_ok: np.ndarray
    att: np.ndarray
    att_ok: np.ndarray


class SensorSuite:
    """The sensors of ``n`` drones (module docstring); :meth:`read` once per control step."""

    def __init__(self, params: SensorParams, n: int, seed: int, velocity0: np.ndarray) -> None:
        self.p, self.n = params, n
        self.rng = np.random.default_rng([seed, SENSOR_STREAM])
        self.accel_bias = params.accel_bias * self.rng.standard_normal((n, 3))
        self.gyro_bias = params.gyro_bias * self.rng.standard_normal((n, 3))
        self._v_prev = np.array(velocity0, dtype=float).reshape(n, 3)
        depth = max(params.fix_delay, params.att_delay) + 1
        self._pos_hist = np.zeros((depth, n, 3))
        self._quat_hist = np.zeros((depth, n, 4))
        self._sd = 1.0 / np.sqrt(params.control_dt)
        self._walk = np.sqrt(params.control_dt)
        self._g = np.array([0.0, 0.0, -params.gravity])
        zeros = np.zeros((n, 3))
        quat = np.tile([1.0, 0, 0, 0], (n, 1))
        self.readings = Readings(zeros, zeros.copy(), zeros.copy(), np.zeros(n), quat, np.zeros(n))

    def read(self, c: int, position: np.ndarray, velocity: np.ndarray, rotation: np.ndarray,
             quat_wxyz: np.ndarray, body_rate: np.ndarray) -> Readings:  # fmt: skip
        """The readings of control step ``c`` from the true state then (world frame; body rates
        in the body frame)."""
        p, n, rng, out = self.p, self.n, self.rng, self.readings
        z = rng.standard_normal((4, n, 3))
        accel = (velocity - self._v_prev) / p.control_dt if c > 0 else np.zeros((n, 3))
        self._v_prev = velocity.copy()
        specific = np.einsum("nji,nj->ni", rotation, accel - self._g)  # R^T (a - g)
        out.accel[...] = specific + self.accel_bias + p.accel_noise * self._sd * z[0]
        out.gyro[...] = body_rate + self.gyro_bias + p.gyro_noise * self._sd * z[1]
        self.accel_bias += p.accel_bias_walk * self._walk * z[2]
        self.gyro_bias += p.gyro_bias_walk * self._walk * z[3]
        depth = len(self._pos_hist)
        self._pos_hist[c % depth] = position
        self._quat_hist[c % depth] = quat_wxyz
        drop = rng.random((2, n))
        zf = rng.standard_normal((2, n, 3))
        out.fix_ok[:] = 0.0
        if c % p.fix_every == 0 and c >= p.fix_delay:
            out.fix[...] = self._pos_hist[(c - p.fix_delay) % depth] + p.fix_noise * zf[0]
            out.fix_ok[:] = drop[0] >= p.dropout
        out.att_ok[:] = 0.0
        if p.att_enabled and c % p.att_every == 0 and c >= p.att_delay:
            q = self._quat_hist[(c - p.att_delay) % depth]
            e = quat_exp(*(p.att_noise * zf[1]).T)
            out.att[...] = np.stack(quat_mul(*q.T, *e), axis=-1)
            out.att_ok[:] = drop[1] >= p.dropout
        return out
