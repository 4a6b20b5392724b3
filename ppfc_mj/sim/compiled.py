"""The compiled backend (``controller.backend: numba``): the kernel's buffers for one run.

:class:`CompiledBackend` packs the run's parts (scene, plant, mixer, controller) into the
buffers of :mod:`ppfc_mj.sim.kernel` and the controller's own, and steps the kernel once per
physics step; it reads every number from the same objects the numpy backend uses.
"""

from __future__ import annotations

from functools import partial

import numpy as np
from mujoco import mj_step

from ppfc_mj.control.base import logged_telemetry
from ppfc_mj.jitkit import Layout, external
from ppfc_mj.sim.kernel import (
    BLOCK_START,
    N_FPAR,
    N_PAR,
    PROFILE_PARTS,
    ROW,
    Field,
    IntField,
    kernel_for,
)
from ppfc_mj.sim.neighbours import table_size, uses_grid
from ppfc_mj.sim.parts import Inputs, LoopParts, composite_model
from ppfc_mj.sim.result import PLANT_SERIES, WORLD_SERIES, series_shapes
from ppfc_mj.world.comm import MESSAGE
from ppfc_mj.world.faults import RotorFault
from ppfc_mj.world.plant import DIVERGED_POSITION_M, DIVERGENCE_WARNINGS, SINGULAR_PITCH_DEG

__all__ = ["CompiledBackend"]


class CompiledBackend:
    """The kernel's buffers for one run, and :meth:`step` / :meth:`advance`.

    Args:
        parts: the run's parts (their scene reset); rng: the run's generator (sensor noise).
        profiled: the kernel that counts its parts' cycles (``ppfc-mj bench --profile``).
    """

    def __init__(self, parts: LoopParts, rng: np.random.Generator, profiled: bool = False) -> None:
        spec, scene, plant, mixer = parts.spec, parts.scene, parts.plant, parts.mixer
        if not (scene.contiguous and plant.ctrl_contiguous):
            raise ValueError("the fast path needs drones as the model's only joints and rotors")
        compiled = type(parts.controller).compiled()
        if compiled is None:
            raise ValueError(
                f"controller '{spec.controller_kind}' has no compiled step: "
                "use controller.backend: numpy"
            )
        n, tm, watch = spec.n_drones, spec.timing, parts.watch
        self.pairs, p, grid = watch.pairs, len(watch.pairs), uses_grid(n)
        widths = logged_telemetry(parts.controller)
        telemetry = compiled.logged(getattr(parts.controller, "safety", None) is not None)
        shapes = series_shapes(n, widths, spec.world_series)
        self._shapes = shapes
        ins = Inputs.shapes(spec, plant.truth)
        n3, n4 = (n, 3), (n, 4)
        channel = spec.channel
        edges = 0 if channel is None else channel.n_edges
        depth = 0 if channel is None else channel.delay_steps + 1
        floats = {field: n3 for field in Field}
        floats.update(
            {
                Field.PAR: (N_FPAR,),
                Field.REF: ins["reference"],
                Field.EXO: ins["exogenous"],
                Field.NOISE: ins["noise"],
                Field.WIND_IN: ins["wind"],
                Field.MOTION: ins["motion"],
                Field.AIR_DRAG: (n, 2),
                Field.QUAT: n4,
                Field.ROTATION: (n, 3, 3),
                Field.M_ROTATION: (n, 3, 3),
                Field.WRENCH: n4,
                Field.THRUSTS: n4,
                Field.APPLIED: n4,
                Field.INV: (n, 4, 4),
                Field.ALLOC: (n, 4, 4),
                Field.THRUST_MIN: (n,),
                Field.THRUST_MAX: (n,),
                Field.MASS: (n,),
                Field.ROTOR_WRENCH: (n, 4, 6),
                Field.CTRL_LO: n4,
                Field.CTRL_HI: n4,
                Field.LAG_TAU: n4,
                Field.LAG_GAIN: n4,
                Field.ROTOR_NEXT: n4,
                Field.PAIR_MIN: (3, p),
                Field.NEAR: (n,),
                Field.DRONE_MIN: (2, n),
                Field.SCRATCH: (8,),
                Field.DOWNWASH: (n, 1),
                Field.COMM_AGE: (n, 1),
                Field.COMM_RECEIVED: (n, MESSAGE),
                Field.COMM_SENT: (depth, n, MESSAGE),
                Field.COMM_HELD: (edges, MESSAGE),
                Field.COMM_WEIGHT: (edges,),
                Field.COMM_ARRIVALS: ins["arrivals"],
                Field.ROTOR_FACTOR: n4,
                Field.ROTOR_STUCK: n4,
                Field.FORCE_NEXT: n4,
                Field.MEASURED: n4,
                Field.BODY_NEXT: (n, 6),
                Field.NOMINAL: n4,
                Field.DOWNWASH_PAR: (n if spec.downwash is not None else 0, 3),  # none: off
                Field.PROFILE: (len(PROFILE_PARTS) + 2,),  # [on, parts..., last counter]
            }
        )
        ints = {
            IntField.PAR: (N_PAR,),
            IntField.ACT_ADR: n4,
            IntField.CTRL_LIMITED: n4,
            IntField.LIMITED: (n,),
            IntField.BODY_IDS: (n,),
            IntField.PAIR_I: (p,),
            IntField.PAIR_J: (p,),
            IntField.IN_BREACH: n3,
            IntField.NEW_BREACH: n3,
            IntField.LOG_COLS: (len(PLANT_SERIES),),
            IntField.WORLD_COLS: (len(WORLD_SERIES),),
            IntField.TEL: (len(telemetry), 2),
            IntField.WARN_IDS: (len(DIVERGENCE_WARNINGS),),
            IntField.EXT: (7, 3),
            IntField.PARTNER: (n,),
            IntField.DRONE_MIN_J: (n,),
            IntField.CELL: (n, 3) if grid else (0, 3),
            IntField.HEAD: (table_size(n),) if grid else (0,),
            IntField.CHAIN: (n,) if grid else (0,),
            IntField.COMM_PAR: (4,),
            IntField.COMM_PTR: (n + 1,),
            IntField.COMM_SENDER: (edges,),
            IntField.COMM_HELD_STEP: (edges,),
        }
        b = self.buffers = Layout(floats, ints)
        self.inputs = Inputs(
            spec, plant.truth, rng, b.fv(Field.REF), b.fv(Field.EXO), b.fv(Field.NOISE),
            b.fv(Field.COMM_ARRIVALS), b.fv(Field.WIND_IN), b.fv(Field.MOTION),
        )  # fmt: skip
        if channel is not None:  # the channel's edges and [active, k, every, lossy]
            b.iv(IntField.COMM_PAR)[:] = [1, channel.delay_steps, channel.every, channel.lossy]
            b.iv(IntField.COMM_PTR)[:] = channel.ptr
            b.iv(IntField.COMM_SENDER)[:] = channel.sender
            b.fv(Field.COMM_WEIGHT)[:] = channel.weight
        nominal, gravity, lift, rigid = composite_model(spec, scene)
        b.fv(Field.PAR)[:] = [
            tm.dt, DIVERGED_POSITION_M, np.sin(np.radians(SINGULAR_PITCH_DEG)), watch.cutoff,
            gravity, lift, rigid,
        ]  # fmt: skip
        b.fv(Field.NOMINAL)[...] = nominal
        b.iv(IntField.PAR)[:] = [
            n,
            tm.n_steps,
            tm.every_ctrl,
            tm.every_log,
            self.inputs.start,
            plant.truth.width,
            spec.sensors.noisy,
            plant.wrench_route,
            0,
            spec.scenario.controller.on_breach == "stop",
            self.inputs.block,
            grid,
            plant.truth.wind_width if plant.truth.windy else 0,
        ]
        for field, value in (
            (Field.OFFSETS, spec.offsets),
            (Field.DAMP_F, plant.truth.damping_force),
            (Field.DAMP_T, plant.truth.damping_torque),
            (Field.AIR_DRAG, plant.truth.air_drag),
            (Field.INV, mixer.inverse),
            (Field.ALLOC, mixer.allocation),
            (Field.THRUST_MIN, mixer.thrust_min),
            (Field.THRUST_MAX, mixer.thrust_max),
            (Field.MASS, scene.mass),
            (Field.INERTIA, scene.inertia),
            (Field.ROTOR_WRENCH, scene.rotor_wrench),
            (Field.CTRL_LO, scene.ctrl_lo),
            (Field.CTRL_HI, scene.ctrl_hi),
            (Field.LAG_TAU, scene.lag_tau),
            (Field.LAG_GAIN, scene.lag_gain),
            (Field.ROTOR_FACTOR, scene.rotor_factor),
            (Field.ROTOR_STUCK, scene.rotor_stuck),
        ):
            b.fv(field)[...] = value
        if spec.downwash is not None:  # reach, area, spread
            dw = spec.downwash
            b.fv(Field.DOWNWASH_PAR)[...] = np.stack([dw.reach, dw.area, np.full(n, dw.spread)], 1)
        b.fv(Field.PAIR_MIN)[:2], b.fv(Field.DRONE_MIN)[0] = np.inf, np.inf
        for field, value in (
            (IntField.ACT_ADR, scene.rotor_act_adr),
            (IntField.CTRL_LIMITED, scene.ctrl_limited),
            (IntField.LIMITED, mixer.limited),
            (IntField.BODY_IDS, scene.body_ids),
            (IntField.PAIR_I, self.pairs[:, 0]),
            (IntField.PAIR_J, self.pairs[:, 1]),
            (IntField.DRONE_MIN_J, -1),
            (IntField.WARN_IDS, [int(w) for w in DIVERGENCE_WARNINGS]),
        ):
            b.iv(field)[...] = value
        sizes = [int(np.prod(s)) for s in shapes.values()]
        cols = dict(zip(shapes, np.cumsum([0, *sizes])[:-1].tolist(), strict=True))
        total = sum(sizes)
        b.iv(IntField.LOG_COLS)[:] = [cols[k] for k in PLANT_SERIES]
        b.iv(IntField.WORLD_COLS)[:] = [cols.get(k, -1) for k in WORLD_SERIES]  # -1: not logged
        self.controller_buffers = compiled.pack(parts.controller)
        for k, (name, field) in enumerate(telemetry.items()):
            if self.controller_buffers.fv(field).size != int(np.prod(shapes[name])):
                raise RuntimeError(f"telemetry field {name} does not have {shapes[name]} values")
            b.iv(IntField.TEL)[k] = [int(field), cols[name]]
        self.log = np.full((tm.n_rows, total), np.nan)
        self._cols = cols
        cb, data = self.controller_buffers, scene.data
        self._external = (data.qpos, data.qvel, scene.rotor_ctrl, scene.rotor_act,
                          scene.rotor_force, data.xfrc_applied, data.warning.number)  # fmt: skip
        for k, array in enumerate(self._external):  # kept alive by self._external and the scene
            b.iv(IntField.EXT)[k] = external(array)
        self.args = (b.f, b.ix, cb.f, cb.ix, self.log)
        self.kernel = kernel_for(compiled, profiled)
        self.kernel.prepare(*self.args)  # compile or load before the clock starts
        self.function = self.kernel.function
        self.parts = parts
        self.advance = partial(mj_step, scene.model, scene.data)  # the physics step
        self.iota = cb.fv(compiled.telemetry["iota"])
        self.new_breach = b.iv(IntField.NEW_BREACH)
        self.thrusts = b.fv(Field.THRUSTS)
        pair_min = b.fv(Field.PAIR_MIN)
        self.min_distance, self.min_distance_time = pair_min[0], pair_min[2]
        drone_min = b.fv(Field.DRONE_MIN)
        self.drone_min = (drone_min[0], b.iv(IntField.DRONE_MIN_J), drone_min[1])

    def apply_fault(self, fault: RotorFault) -> None:
        """From now on the rotor of ``fault`` is weak or stuck: ``Plant.apply_fault`` (the
        scene's arrays, the actuator gain, the stuck command), then the kernel's copies."""
        self.parts.plant.apply_fault(fault)
        scene = self.parts.scene
        self.buffers.fv(Field.ROTOR_FACTOR)[...] = scene.rotor_factor
        self.buffers.fv(Field.ROTOR_STUCK)[...] = scene.rotor_stuck

    def step(self, k: int) -> int:
        """The kernel for physics step ``k``; its :class:`~ppfc_mj.sim.events.Code` bits."""
        return self.function(k, *self.args)

    @property
    def rows(self) -> int:
        """Logged rows so far."""
        return int(self.buffers.iv(IntField.PAR)[ROW])

    def refill(self, start: int) -> None:
        """Sample the inputs' block that begins at step ``start`` (and tell the kernel)."""
        self.inputs.fill(start)
        self.buffers.iv(IntField.PAR)[BLOCK_START] = start

    def series(self, rows: int) -> dict[str, np.ndarray]:
        """The logged series, ``(rows, n, k)`` each: views of the log (no copy)."""
        out = {}
        for name, shape in self._shapes.items():
            c = self._cols[name]
            block = self.log[:rows, c : c + int(np.prod(shape))]
            out[name] = block.reshape(rows, *shape)  # the inner axis is contiguous: a view
        return out
