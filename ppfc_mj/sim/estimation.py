"""The sensors and the estimator of an estimating run (``estimator.kind: ekf | complementary``)
on the numpy loop: read state -> sensors (:class:`~ppfc_mj.world.imu.SensorSuite`, which knows
the truth) -> estimator (:mod:`ppfc_mj.estimation`, which sees only the readings) -> the
:class:`~ppfc_mj.control.base.Measurement` the controller gets. On the compiled backend the
filter is its compiled twin (:class:`~ppfc_mj.estimation.compiled.CompiledFilter`); the
controller is the numpy loop's."""

from __future__ import annotations

import numpy as np

from ppfc_mj.control.base import Measurement
from ppfc_mj.estimation.filters import make_estimator
from ppfc_mj.rotation import euler_zyx_to_quat_wxyz
from ppfc_mj.runspec import RunSpec
from ppfc_mj.world.imu import SensorSuite
from ppfc_mj.world.state import DroneState

__all__ = ["Estimation"]


class Estimation:
    """The suite and the estimator of ``spec``, both started at the drones' initial state."""

    def __init__(self, spec: RunSpec) -> None:
        assert spec.estimator is not None and spec.imu is not None
        p0 = np.array([d.position for d in spec.initial], dtype=float)
        v0 = np.array([d.velocity for d in spec.initial], dtype=float)
        q0 = euler_zyx_to_quat_wxyz(np.array([d.attitude for d in spec.initial], dtype=float))
        self.suite = SensorSuite(spec.imu, spec.n_drones, spec.scenario.seed, v0)
        if spec.scenario.controller.backend == "numba":  # the compiled twin of the filter
            from ppfc_mj.estimation.compiled import CompiledFilter  # loads numba only here

            self.filter = CompiledFilter(spec.estimator, p0, v0, q0)
        else:
            self.filter = make_estimator(spec.estimator, p0, v0, q0)

    @property
    def logged(self) -> dict[str, np.ndarray]:
        """The estimator's series now (``ESTIMATES``)."""
        return self.filter.logged

    def measure(self, c: int, state: DroneState) -> Measurement:
        """What control step ``c`` hands the controller: the estimate from the readings."""
        rd = self.suite.read(c, state.position, state.velocity, state.rotation, state.quat_wxyz,
                             state.body_rate)  # fmt: skip
        e = self.filter.step(c, rd)
        return Measurement(e.position, e.velocity, e.euler, e.euler_rate, e.rotation)
