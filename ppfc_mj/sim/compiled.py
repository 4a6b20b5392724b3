"""The compiled backend (``controller.backend: numba``): the kernel's buffers for one run.

:class:`CompiledBackend` packs the run's parts (scene, plant, mixer, controller) into the
buffers of :mod:`ppfc_mj.sim.kernel` and the controller's own, and steps the kernel once per
physics step; it reads every number from the same objects the numpy backend uses.
"""

from __future__ import annotations

from functools import partial

import numpy as np
from mujoco import mj_step

from ppfc_mj.jitkit import Layout, external
from ppfc_mj.sim.kernel import BLOCK_START, KF, KI, N_PAR, ROW, kernel_for
from ppfc_mj.sim.parts import Inputs, LoopParts
from ppfc_mj.sim.result import PLANT_SERIES, series_shapes
from ppfc_mj.world.plant import DIVERGED_POSITION_M, DIVERGENCE_WARNINGS

__all__ = ["CompiledBackend"]


class CompiledBackend:
    """The kernel's buffers for one run, and :meth:`step` / :meth:`advance`.

    Args:
        parts: the run's parts (their scene reset); rng: the run's generator (sensor noise).
    """

    def __init__(self, parts: LoopParts, rng: np.random.Generator) -> None:
        spec, scene, plant, mixer = parts.spec, parts.scene, parts.plant, parts.mixer
        if not (scene.contiguous and plant.ctrl_contiguous):
            raise ValueError("the fast path needs drones as the model's only joints and rotors")
        compiled = type(parts.controller).compiled()
        if compiled is None:
            raise ValueError(
                f"controller '{spec.controller_kind}' has no compiled step: "
                "use controller.backend: numpy"
            )
        n, tm = spec.n_drones, spec.timing
        ii, jj = np.triu_indices(n, k=1)
        self.pairs = np.stack([ii, jj], axis=1)
        p = len(ii)
        widths = type(parts.controller).telemetry_widths
        shapes = series_shapes(n, widths)
        self._shapes = shapes
        ins = Inputs.shapes(spec, plant.truth)
        n3, n4 = (n, 3), (n, 4)
        floats = {field: n3 for field in KF}
        floats.update({
            KF.PAR: (2,), KF.REF: ins["reference"], KF.EXO: ins["exogenous"],
            KF.NOISE: ins["noise"], KF.QUAT: n4, KF.ROTATION: (n, 3, 3),
            KF.M_ROTATION: (n, 3, 3), KF.WRENCH: n4, KF.THRUSTS: n4, KF.APPLIED: n4,
            KF.INV: (n, 4, 4), KF.ALLOC: (n, 4, 4), KF.THRUST_MIN: (n,), KF.THRUST_MAX: (n,),
            KF.MASS: (n,), KF.ROTOR_WRENCH: (n, 4, 6), KF.CTRL_LO: n4, KF.CTRL_HI: n4,
            KF.LAG_TAU: n4, KF.LAG_GAIN: n4, KF.ROTOR_NEXT: n4, KF.MIN_D: (p,), KF.MIN_D2: (p,),
            KF.MIN_T: (p,), KF.SCRATCH: (8,),
        })  # fmt: skip
        ints = {
            KI.PAR: (N_PAR,), KI.ACT_ADR: n4, KI.CTRL_LIMITED: n4, KI.LIMITED: (n,),
            KI.BODY_IDS: (n,), KI.PAIR_I: (p,), KI.PAIR_J: (p,), KI.IN_BREACH: n3,
            KI.NEW_BREACH: n3, KI.LOG_COLS: (len(PLANT_SERIES) + 1,),
            KI.TEL: (len(compiled.telemetry), 2), KI.WARN_IDS: (len(DIVERGENCE_WARNINGS),),
            KI.EXT: (7, 3),
        }  # fmt: skip
        b = self.buffers = Layout(floats, ints)
        self.inputs = Inputs(spec, plant.truth, rng, b.fv(KF.REF), b.fv(KF.EXO), b.fv(KF.NOISE))
        b.fv(KF.PAR)[:] = [tm.dt, DIVERGED_POSITION_M]
        b.iv(KI.PAR)[:] = [
            n, tm.n_steps, tm.every_ctrl, tm.every_log, self.inputs.start, plant.truth.width,
            spec.sensors.noisy, plant.wrench_route, 0, spec.scenario.controller.on_breach == "stop",
            self.inputs.block,
        ]  # fmt: skip
        for field, value in (
            (KF.OFFSETS, spec.offsets), (KF.DAMP_F, plant.truth.damping_force),
            (KF.DAMP_T, plant.truth.damping_torque), (KF.INV, mixer.inverse),
            (KF.ALLOC, mixer.allocation), (KF.THRUST_MIN, mixer.thrust_min),
            (KF.THRUST_MAX, mixer.thrust_max), (KF.MASS, scene.mass), (KF.INERTIA, scene.inertia),
            (KF.ROTOR_WRENCH, scene.rotor_wrench), (KF.CTRL_LO, scene.ctrl_lo),
            (KF.CTRL_HI, scene.ctrl_hi), (KF.LAG_TAU, scene.lag_tau),
            (KF.LAG_GAIN, scene.lag_gain), (KF.MIN_D, np.inf), (KF.MIN_D2, np.inf),
        ):  # fmt: skip
            b.fv(field)[...] = value
        for field, value in (
            (KI.ACT_ADR, scene.rotor_act_adr), (KI.CTRL_LIMITED, scene.ctrl_limited),
            (KI.LIMITED, mixer.limited), (KI.BODY_IDS, scene.body_ids), (KI.PAIR_I, ii),
            (KI.PAIR_J, jj), (KI.WARN_IDS, [int(w) for w in DIVERGENCE_WARNINGS]),
        ):  # fmt: skip
            b.iv(field)[...] = value
        sizes = [int(np.prod(s)) for s in shapes.values()]
        cols = dict(zip(shapes, np.cumsum([0, *sizes])[:-1].tolist(), strict=True))
        total = sum(sizes)
        b.iv(KI.LOG_COLS)[:] = [*(cols[k] for k in PLANT_SERIES), total]
        self.controller_buffers = compiled.pack(parts.controller)
        for k, (name, field) in enumerate(compiled.telemetry.items()):
            if self.controller_buffers.fv(field).size != int(np.prod(shapes[name])):
                raise RuntimeError(f"telemetry field {name} does not have {shapes[name]} values")
            b.iv(KI.TEL)[k] = [int(field), cols[name]]
        self.log = np.full((tm.n_rows, total + p), np.nan)
        self.pair_log = self.log[:, total:]
        self._cols = cols
        cb, data = self.controller_buffers, scene.data
        self._external = (data.qpos, data.qvel, scene.rotor_ctrl, scene.rotor_act,
                          scene.rotor_force, data.xfrc_applied, data.warning.number)  # fmt: skip
        for k, array in enumerate(self._external):  # kept alive by self._external and the scene
            b.iv(KI.EXT)[k] = external(array)
        self.args = (b.f, b.ix, cb.f, cb.ix, self.log)
        self.kernel = kernel_for(compiled)
        self.kernel.prepare(*self.args)  # compile or load before the clock starts
        self.function = self.kernel.function
        self.parts = parts
        self.advance = partial(mj_step, scene.model, scene.data)  # the physics step
        self.iota = cb.fv(compiled.telemetry["iota"])
        self.new_breach = b.iv(KI.NEW_BREACH)
        self.thrusts = b.fv(KF.THRUSTS)
        self.min_distance = b.fv(KF.MIN_D)
        self.min_distance_time = b.fv(KF.MIN_T)

    def step(self, k: int) -> int:
        """The kernel for physics step ``k``; its :class:`~ppfc_mj.sim.events.Code` bits."""
        return self.function(k, *self.args)

    @property
    def rows(self) -> int:
        """Logged rows so far."""
        return int(self.buffers.iv(KI.PAR)[ROW])

    def refill(self, start: int) -> None:
        """Sample the inputs' block that begins at step ``start`` (and tell the kernel)."""
        self.inputs.fill(start)
        self.buffers.iv(KI.PAR)[BLOCK_START] = start

    def series(self, rows: int) -> dict[str, np.ndarray]:
        """The logged series, ``(rows, n, k)`` each, as the numpy backend returns them."""
        out = {}
        for name, shape in self._shapes.items():
            c = self._cols[name]
            block = self.log[:rows, c : c + int(np.prod(shape))]
            out[name] = np.ascontiguousarray(block).reshape(rows, *shape)
        return out
