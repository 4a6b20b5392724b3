"""The parts of a closed loop, made from a :class:`~ppfc_mj.runspec.RunSpec`, and its inputs.

:func:`make_parts` composes the scene, the plant with its truth effects, the mixer (from the
compiled model's rotor geometry and limits) and the controller. :class:`Inputs` holds what
depends on time only, sampled in blocks of steps: the reference, the truth effects' exogenous
part, the wind, the sensor noise and which messages of the channel arrive. Both backends read
the same blocks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppfc_mj.control.base import Controller, controller_class
from ppfc_mj.control.mixer import Mixer
from ppfc_mj.reference import COLUMNS
from ppfc_mj.reference.heading import formation_slot
from ppfc_mj.runspec import RunSpec
from ppfc_mj.sim.neighbours import Watch, watch_for
from ppfc_mj.world.comm import COMM_STREAM
from ppfc_mj.world.effects import Truth
from ppfc_mj.world.plant import Plant
from ppfc_mj.world.scene import Scene, build_scene

__all__ = ["LoopParts", "make_parts", "make_scene", "mixer_for", "Inputs", "composite_model"]


@dataclass
class LoopParts:
    """Scene, plant, mixer and controller of one run, all built from ``spec``, and which
    distances it tracks (:mod:`ppfc_mj.sim.neighbours`)."""

    spec: RunSpec
    scene: Scene
    plant: Plant
    mixer: Mixer
    controller: Controller
    watch: Watch


def make_scene(spec: RunSpec) -> Scene:
    """The composed MuJoCo scene: the model ``run`` steps and ``export-model`` writes."""
    ph = spec.scenario.physics
    return build_scene(
        spec.platforms,
        spec.initial,
        timestep=ph.timestep,
        gravity=ph.gravity,
        floor_collisions=ph.floor_collisions,
        rotor_route=ph.rotor_route,
        obstacles=spec.obstacles,
    )


def mixer_for(scene: Scene) -> Mixer:
    """The mixer of the compiled model's rotor positions, yaw gears and thrust limits."""
    return Mixer(scene.rotor_xy, scene.yaw_coeff, scene.thrust_min, scene.thrust_max)


def make_parts(spec: RunSpec) -> LoopParts:
    scene = make_scene(spec)
    plant = Plant(scene, Truth(spec.effects, spec.n_drones), spec.downwash)
    mixer = mixer_for(scene)
    controller = controller_class(spec.controller_kind)(
        spec.controller_context, spec.controller_params
    )
    initial = np.array([s.position for s in spec.initial], dtype=float).reshape(-1, 3)
    watch = watch_for(initial, spec.scenario.safety.distance)
    return LoopParts(spec, scene, plant, mixer, controller, watch)


def _control_steps_per_block(n: int) -> int:
    """Control steps of noise held at once: 256, fewer for large formations (memory)."""
    return int(max(16, min(256, 65536 // max(n, 1))))


class Inputs:
    """Time-only inputs of the steps ``start .. start + block - 1``, refilled block by block.

    Attributes:
        reference: ``(block, COLUMNS)`` reference rows (``ppfc_mj.reference.COLUMNS``), one per
            physics step.
        exogenous: ``(block, m, 6)`` the truth effects' exogenous force and torque.
        wind: ``(block, m, 3)`` the wind at the drones, m/s (``m`` = n with turbulence, else 1;
            empty in still air).
        motion: ``(block, n, 9)`` what ``formation_schedule`` adds to every drone's slot of the
            static offsets: position, velocity, acceleration (:mod:`ppfc_mj.reference.schedule`;
            one row of zeros without a schedule: :meth:`motion_row`).
        noise: ``(block / every_ctrl, 4, n, 3)`` sensor corruption, one per control step
            (empty without noise).
        arrivals: ``(block / every_ctrl, E)`` 1.0 where the message arriving over edge ``e``
            of the channel (:mod:`ppfc_mj.world.comm`) at that control step is not lost, 0.0
            where it is; drawn from its own generator ``default_rng([seed, COMM_STREAM])``
            (empty without loss).
        start: the first physics step of the current block; ``block`` its length. A step
            outside the current block returns ``Code.INPUTS`` and is called again after
            :meth:`fill`.

    The arrays may be given (views into a compiled backend's buffer); they are filled in place.
    """

    def __init__(
        self,
        spec: RunSpec,
        truth: Truth,
        rng: np.random.Generator,
        reference: np.ndarray | None = None,
        exogenous: np.ndarray | None = None,
        noise: np.ndarray | None = None,
        arrivals: np.ndarray | None = None,
        wind: np.ndarray | None = None,
        motion: np.ndarray | None = None,
    ) -> None:
        n, timing = spec.n_drones, spec.timing
        chunk = _control_steps_per_block(n)
        self.block = chunk * timing.every_ctrl
        self.spec, self.truth, self.rng = spec, truth, rng
        self.noisy = spec.sensors.noisy
        self.windy = truth.windy
        shapes = self.shapes(spec, truth)
        self.reference = np.zeros(shapes["reference"]) if reference is None else reference
        self.exogenous = np.zeros(shapes["exogenous"]) if exogenous is None else exogenous
        self.noise = np.zeros(shapes["noise"]) if noise is None else noise
        self.arrivals = np.zeros(shapes["arrivals"]) if arrivals is None else arrivals
        channel = spec.channel
        self.lossy = channel is not None and channel.lossy
        self.loss = channel.loss if self.lossy else 0.0
        self.comm_rng = np.random.default_rng([spec.scenario.seed, COMM_STREAM])
        self.wind = np.zeros(shapes["wind"]) if wind is None else wind
        self.moving = spec.schedule is not None
        self.motion = np.zeros(shapes["motion"]) if motion is None else motion
        self.start = -self.block  # no block yet: the first step asks for one

    @staticmethod
    def shapes(spec: RunSpec, truth: Truth) -> dict[str, tuple[int, ...]]:
        n, chunk = spec.n_drones, _control_steps_per_block(spec.n_drones)
        block = chunk * spec.timing.every_ctrl
        channel = spec.channel
        edges = 0 if channel is None else channel.n_edges
        return {
            "reference": (block, COLUMNS),
            "exogenous": (block, truth.width, 6),
            "noise": (chunk if spec.sensors.noisy else 0, 4, n, 3),
            "arrivals": (chunk if channel is not None and channel.lossy else 0, edges),
            "wind": (block if truth.windy else 0, truth.wind_width, 3),
            "motion": (block if spec.schedule is not None else 1, n, 9),
        }

    def fill(self, start: int) -> None:
        """Sample the block that begins at physics step ``start``."""
        t = (start + np.arange(self.block)) * self.spec.timing.dt
        self.spec.reference.table(t, out=self.reference)
        self.truth.exogenous(t, out=self.exogenous)
        if self.windy:
            self.truth.wind(t, out=self.wind)
        if self.noisy:
            self.spec.sensors.draw(self.rng, self.noise)
        if self.moving:
            self.spec.schedule.motion(t, self._static_slots, self.motion)
        if self.lossy:  # a message arrives with probability 1 - loss
            self.arrivals[...] = self.comm_rng.random(self.arrivals.shape) >= self.loss
        self.start = start

    def motion_row(self, b: int) -> np.ndarray:
        """``(n, 9)``: the schedule's motion at row ``b`` of the block (zeros without one)."""
        return self.motion[min(b, self.motion.shape[0] - 1)]

    def _static_slots(self, t: np.ndarray) -> np.ndarray:
        """``(T, n, 9)``: every drone's slot of the static offsets at the times ``t``."""
        ref = self.spec.reference.table(t)
        values = formation_slot(ref[:, None, :], self.spec.offsets[None])
        return np.stack(np.broadcast_arrays(*values), axis=-1)


def composite_model(spec: RunSpec, scene: Scene) -> tuple[np.ndarray, float, float, float]:
    """The model the composite disturbances are measured against
    (:mod:`ppfc_mj.control.laws.composite`): ``nominal`` ``(n, 4)`` ``[m_hat, I_hat]`` of the
    controller's context, the true gravity, the controller's lift ``g_hat`` and ``rigid``
    (1.0 for ``controller.attitude_model: rigid_body``, else 0.0: the paper's model)."""
    ctx = spec.controller_context
    nominal = np.column_stack(
        [np.asarray(ctx.mass, dtype=float).reshape(-1), np.asarray(ctx.inertia, dtype=float)]
    )
    rigid = float(spec.scenario.controller.attitude_model == "rigid_body")
    return nominal, float(-scene.model.opt.gravity[2]), float(ctx.gravity), rigid
