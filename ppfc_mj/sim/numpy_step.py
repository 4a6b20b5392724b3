"""The readable reference backend (``controller.backend: numpy``): one step on numpy arrays.

:meth:`NumpyStep.step` does, for every drone at once, what the compiled kernel does
(:mod:`ppfc_mj.sim.compiled`), in the same order and through the same laws: the state after the
previous ``mj_step``, the watched pairs' minima, every drone's nearest neighbour and its
minimum, the divergence check; on control steps the measurement, the channel's messages
(distributed coupling), the controller, the mixer, the rotor commands and the controller's
commit with the thrust the rotors produce; the truth effects; the logged row.
:meth:`NumpyStep.advance` is the physics step.
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.control.base import Desired, Measurement, logged_telemetry, logged_values
from ppfc_mj.control.laws.composite import composite_arrays
from ppfc_mj.reference.heading import slots
from ppfc_mj.rotation import body_rates_to_euler_rates, euler_zyx_to_matrix
from ppfc_mj.sim.estimation import Estimation
from ppfc_mj.sim.events import Code
from ppfc_mj.sim.neighbours import nearest_by_blocks, nearest_from_pairs, uses_grid
from ppfc_mj.sim.parts import Inputs, LoopParts, composite_model
from ppfc_mj.sim.result import series_shapes
from ppfc_mj.world.comm import Channel
from ppfc_mj.world.faults import RotorFault
from ppfc_mj.world.rotors import rotor_body_wrench
from ppfc_mj.world.sensors import corrupt
from ppfc_mj.world.state import DroneState

__all__ = ["NumpyStep", "measure"]


def measure(state: DroneState, noise: np.ndarray | None) -> Measurement:
    """What the sensors report: the true state plus the corruption ``noise`` ``(4, n, 3)``
    (position, velocity, Euler angles, Euler rates); the rotation of the noisy angles."""
    if noise is None:
        return Measurement(state.position, state.velocity, state.euler, state.euler_rate,
                           state.rotation)  # fmt: skip
    euler = corrupt(state.euler, noise[2])
    return Measurement(
        corrupt(state.position, noise[0]), corrupt(state.velocity, noise[1]), euler,
        corrupt(state.euler_rate, noise[3]), euler_zyx_to_matrix(euler),
    )  # fmt: skip


class NumpyStep:
    """The reference step for the parts of one run (their scene must have been reset)."""

    def __init__(self, parts: LoopParts, rng: np.random.Generator) -> None:
        spec = parts.spec
        self.parts, self.inputs = parts, Inputs(spec, parts.plant.truth, rng)
        n, rows = spec.n_drones, spec.timing.n_rows
        self.estimator = None if spec.estimator is None else Estimation(spec)
        shapes = series_shapes(n, logged_telemetry(parts.controller), spec.world_series,
                               self.estimator is not None)  # fmt: skip
        self.series_buffers = {
            name: np.full((rows, *shape), np.nan) for name, shape in shapes.items()
        }
        self.pairs, self._cutoff, self._grid = parts.watch.pairs, parts.watch.cutoff, uses_grid(n)
        self._ii, self._jj = self.pairs[:, 0], self.pairs[:, 1]
        self.min_distance = np.full(len(self._ii), np.inf)
        self.min_distance_time = np.zeros(len(self._ii))
        self.near, self.partner = np.full(n, np.inf), np.full(n, -1, dtype=np.int64)
        self.drone_min = (np.full(n, np.inf), np.full(n, -1, dtype=np.int64), np.zeros(n))
        self.in_breach = np.zeros((n, 3), dtype=bool)
        self.new_breach = np.zeros((n, 3), dtype=bool)
        self.thrusts = np.zeros((n, 4))
        self.wrench = np.zeros((n, 4))
        self.rows = 0
        self.channel = None if spec.channel is None else Channel(spec.channel)
        self._stop_on_breach = spec.scenario.controller.on_breach == "stop"
        self._composite_model = composite_model(spec, parts.scene)

    def series(self, rows: int) -> dict[str, np.ndarray]:
        return {name: v[:rows] for name, v in self.series_buffers.items()}

    @property
    def iota(self) -> np.ndarray:
        return self.parts.controller.telemetry()["iota"]

    def step(self, k: int) -> int:
        """Everything of physics step ``k`` around ``mj_step``; returns :class:`Code` bits."""
        p, inputs = self.parts, self.inputs
        plant, tm = p.plant, p.spec.timing
        b = k - inputs.start
        if not 0 <= b < inputs.block:
            return Code.INPUTS
        state = plant.read()
        t = k * tm.dt
        log_now = k % tm.every_log == 0
        self._track_distances(state, 0.0 if k == 0 else (k - 1) * tm.dt + tm.dt)
        if k > 0 and plant.divergence()[0]:
            return Code.DIVERGED
        code = 0
        if k % tm.every_ctrl == 0 and k < tm.n_steps:
            meas, desired = self.sense(k, state)
            ctrl = p.controller
            if self.channel is not None:
                meas.received = self._exchange(k // tm.every_ctrl, b // tm.every_ctrl, meas,
                                               desired)  # fmt: skip
            self.wrench = ctrl.compute(t, meas, desired)
            np.greater(ctrl.breach, self.in_breach, out=self.new_breach)
            if self.new_breach.any():
                code |= Code.NEW_BREACH | (Code.STOP if self._stop_on_breach else 0)
            self.thrusts = p.mixer.wrench_to_thrusts(self.wrench)
            if not np.isfinite(self.thrusts).all():
                return code | Code.BAD_THRUST
            plant.set_thrusts(self.thrusts)
            # The controller integrates the wrench the rotors really produce (motor telemetry).
            ctrl.commit(p.mixer.thrusts_to_wrench(plant.measured_thrusts()), meas)
            self.in_breach |= ctrl.breach
        plant.apply_truth(t, inputs.exogenous[b], inputs.wind[b] if inputs.windy else None)
        if log_now:
            self._log_row(state, inputs.reference[b], inputs.motion_row(b))
        return code

    def sense(self, k: int, state: DroneState) -> tuple[Measurement, Desired]:
        """What control step ``k`` (inside the current block of inputs) measures of ``state``,
        and the drones' desired states then (without the channel's messages)."""
        p, inputs, tm = self.parts, self.inputs, self.parts.spec.timing
        b = k - inputs.start
        ref, n = inputs.reference[b], p.spec.n_drones
        desired = Desired(
            *slots(ref, p.spec.offsets, inputs.motion_row(b)), np.full(n, ref[9]),
            np.full(n, ref[10]), np.full(n, ref[11]),
        )  # fmt: skip
        if self.estimator is not None:
            return self.estimator.measure(k // tm.every_ctrl, state), desired
        meas = measure(state, inputs.noise[b // tm.every_ctrl] if inputs.noisy else None)
        return meas, desired

    def _exchange(self, c: int, row: int, meas: Measurement, desired: Desired) -> np.ndarray:
        """Control step ``c`` of the channel (``row`` of the block's arrival flags): every
        drone's message ``[X_tilde, X_tilde_dot, a]``, what each receives, the message age."""
        accel = getattr(self.parts.controller, "coupled_accel", None)
        if accel is None:
            accel = np.zeros_like(meas.position)
        message = np.hstack(
            [meas.position - desired.position, meas.velocity - desired.velocity, accel]
        )
        inputs = self.inputs
        received = self.channel.exchange(c, message, inputs.arrivals[row] if inputs.lossy else None)
        self.parts.plant.world["comm_age"] = self.channel.age
        return received.copy()

    def apply_fault(self, fault: RotorFault) -> None:
        """From now on the rotor of ``fault`` is weak or stuck (``Plant.apply_fault``)."""
        self.parts.plant.apply_fault(fault)

    def refill(self, start: int) -> None:
        """Sample the inputs' block that begins at step ``start``."""
        self.inputs.fill(start)

    def advance(self) -> None:
        """The physics step (rotor wrench on the wrench route, ``mj_step``, motor states)."""
        self.parts.plant.step()

    def _track_distances(self, state: DroneState, t: float) -> None:
        """The watched pairs' minima; each drone's nearest neighbour and its minimum."""
        pos = state.position
        diff = pos[self._ii] - pos[self._jj]
        d = np.sqrt(diff[:, 0] * diff[:, 0] + diff[:, 1] * diff[:, 1] + diff[:, 2] * diff[:, 2])
        closer = d < self.min_distance
        if closer.any():
            self.min_distance[closer] = d[closer]
            self.min_distance_time[closer] = t
        if self._grid:
            self.near, self.partner = nearest_by_blocks(pos, self._cutoff)
        else:
            self.near, self.partner = nearest_from_pairs(len(pos), self.pairs, d)
        best, who, when = self.drone_min
        closer = self.near < best
        best[closer], who[closer], when[closer] = self.near[closer], self.partner[closer], t

    def _log_row(self, state: DroneState, ref: np.ndarray, motion: np.ndarray) -> None:
        """One sample of the truth, the commands and the controller's telemetry."""
        p, row, out = self.parts, self.rows, self.series_buffers
        scene, plant = p.scene, p.plant
        out["position"][row] = state.position
        out["quat_wxyz"][row] = state.quat_wxyz
        out["velocity"][row] = state.velocity
        out["euler"][row] = state.euler
        out["desired_position"][row] = slots(ref, p.spec.offsets, motion)[0]
        out["d_true_position"][row] = plant.force_world / scene.mass[:, None]
        out["d_true_attitude"][row] = body_rates_to_euler_rates(
            state.euler, plant.torque_body / scene.inertia
        )
        # The composite disturbances of the coming physics step: the rotor forces that step
        # applies (Scene.rotor_force_next), the truth effects just applied, the state now.
        body = rotor_body_wrench(scene.rotor_force_next(), scene.rotor_wrench)
        nominal, gravity, lift, rigid = self._composite_model
        out["d_composite_position"][row], out["d_composite_attitude"][row] = composite_arrays(
            body, plant.force_world, plant.torque_body, state.rotation, state.euler,
            state.euler_rate, scene.mass, scene.inertia, nominal, gravity, lift, rigid,
        )  # fmt: skip
        out["wrench"][row] = self.wrench
        out["rotor_command"][row] = self.thrusts
        out["rotor_thrust"][row] = plant.rotor_thrusts()
        out["nearest_distance"][row, :, 0] = self.near
        out["nearest_partner"][row, :, 0] = self.partner
        for name in p.spec.world_series:  # the world's effects' values (Plant.world)
            out[name][row] = plant.world[name]
        if self.estimator is not None:  # the estimate of the last control step
            for name, value in self.estimator.logged.items():
                out[name][row] = value
        for name, value in logged_values(p.controller).items():
            out[name][row] = value
        self.rows += 1
