"""The batched stepping core: ``W`` worlds of one scenario, one control period per call.

Each world is a run of the callback engine (:class:`ppfc_mj.sim.callback.World`: its own
``MjModel``, ``MjData`` and kernel buffers) whose controller is wrapped so that the agents' rows
of its wrench come from their actions (:func:`ppfc_mj.sim.vec.agent_controller`). One
:meth:`BatchCore.step` is one control period of every live world:

1. the actions ``(W, A, width)``, clipped, become the agents' wrench rows for all worlds at
   once (:meth:`~ppfc_mj.env.actions.ActionLaw.stack`: the laws of :mod:`ppfc_mj.env.actions`
   on the measurement of the coming control step, which the kernel then measures the same);
   with ``residual=True`` (``control="thrusts"`` only) the action is added to the scenario
   controller's own rotor commands (as ``M dF`` on its wrench) instead of replacing them;
2. the worlds fly their physics steps in ``threads`` threads, ``mj_step`` called from compiled
   code without the GIL, the kernel (plant, truth effects, sensors, controller, mixer, rotors,
   events) inside each (:func:`ppfc_mj.sim.vec.fly_many`);
3. the observations of the next control step (:func:`ppfc_mj.sim.vec.sense_many`) and the
   rewards, for all worlds at once.

Episode ends per world, as in :mod:`ppfc_mj.env.core`: divergence always, breach and contact
where ``terminate_on`` says (a contact ends the episode at the end of its control period), the
duration (truncation). World ``w``'s ``j``-th episode is sample ``k = j W + w`` of a sweep-style
stream (:func:`ppfc_mj.sweep.spec.sample_values`): its ``seed`` and the values of the ``vary``
keys (``uniform``, ``normal``, ``jitter``, ``choice``, ``grid``), for domain randomisation.
"""

from __future__ import annotations

import copy
import json
import os
from collections.abc import Collection, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import ExitStack
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from pydantic import ValidationError

from ppfc_mj.api import build_checked
from ppfc_mj.control.laws.funnel import funnel_value
from ppfc_mj.env.actions import ActionLaw, InnerLoop, action_law
from ppfc_mj.env.core import TERMINATIONS, EnvError, _agent_ids
from ppfc_mj.env.reward import FormationReward
from ppfc_mj.errors import PpfcError
from ppfc_mj.scenario import Scenario, read_scenario
from ppfc_mj.scenario.load import parse_scenario, set_key
from ppfc_mj.scenario.schema.sweep import Distribution
from ppfc_mj.sim import callback, vec
from ppfc_mj.sim.callback import _MARKER, _RLEN, RUNNING, WORLD, R
from ppfc_mj.sim.parts import make_parts
from ppfc_mj.sim.result import RunResult
from ppfc_mj.sweep.spec import sample_seed, sample_values

__all__ = ["BatchCore", "OBSERVATION", "observation_width"]

OBSERVATION = (("tracking_error", 3), ("tracking_error_rate", 3), ("formation_error", 3),
               ("formation_error_rate", 3), ("euler", 3), ("euler_rate", 3), ("funnel", 3),
               ("desired_accel", 3), ("nearest_relative", 3), ("nearest_distance", 1))  # fmt: skip
"""An agent's observation vector, in order (the keys of :mod:`ppfc_mj.env.observe`, measured)."""
_DIVERGED, _STOP, _HALT = int(callback.Code.DIVERGED), int(callback.Code.STOP), callback._HALT


def observation_width() -> int:
    """Values in one agent's observation vector (:data:`OBSERVATION`)."""
    return sum(w for _, w in OBSERVATION)


def _agent_class(cls: type) -> type:
    """The controller class whose compiled step is :func:`ppfc_mj.sim.vec.agent_controller`'s."""
    wrapped = vec.agent_controller(cls.compiled())[0]
    return type(cls.__name__, (cls,), {"compiled": classmethod(lambda c: wrapped)})


class BatchCore:
    """``num_envs`` worlds of ``scenario`` stepped together (the module docstring).

    Attributes:
        num_envs, agents (``(A,)`` drone indices), law (the stacked action law's bounds: its
        ``low``/``high`` are ``(W A, width)``), n_drones, every (physics steps per period).
        obs: ``(W, A, D)`` the current observations; reward: ``(W, A)`` the last rewards.
        ended: ``(W,)`` True once a world's episode has ended; reason: ``(W,)`` why (``""``,
        ``contact``, ``breach``, ``divergence``, ``time_limit``).
    """

    def __init__(
        self,
        scenario: str | Path | Scenario,
        *,
        num_envs: int,
        control: str = "thrusts",
        agents: int | str | Sequence[int] = "all",
        residual: bool = False,
        terminate_on: Collection[str] | str = TERMINATIONS,
        reward: FormationReward | None = None,
        overrides: Sequence[str] = (),
        inner_loop: InnerLoop | None = None,
        vary: Mapping[str, Any] | None = None,
        seed: int | None = None,
        threads: int | None = None,
    ) -> None:
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise EnvError(f"num_envs must be a positive integer, got {num_envs!r}")
        if residual and control != "thrusts":
            raise EnvError("residual=True adds rotor thrusts: it needs control='thrusts'")
        base = self._base(scenario, overrides)
        self.file = base.source_file
        spec = build_checked(base)
        why = callback.unsupported(spec)
        if why is not None:
            raise EnvError(f"the batched environment flies the callback engine; not here: {why}")
        self.base_data = base.model_dump(mode="json", exclude={"formation"}, exclude_none=True)
        self.vary = self._vary(vary or {})
        self.seed = int(base.seed if seed is None else seed)
        self.num_envs, self.control, self.residual = int(num_envs), control, bool(residual)
        self.n_drones, self.agents = spec.n_drones, _agent_ids(agents, spec.n_drones)
        if terminate_on == "scenario":
            stops = {"breach"} if base.controller.on_breach == "stop" else set()
        else:
            stops = {terminate_on} if isinstance(terminate_on, str) else set(terminate_on)
        if sorted(stops - set(TERMINATIONS)):
            raise EnvError(f"terminate_on: unknown {sorted(stops - set(TERMINATIONS))} (choose "
                           f"from {', '.join(TERMINATIONS)}, or 'scenario')")  # fmt: skip
        self.terminate_on = tuple(t for t in TERMINATIONS if t in stops)
        self.inner_loop = inner_loop or InnerLoop()
        self.reward_fn = reward or FormationReward(spec.scenario.safety.distance)
        self.every, self.dt = spec.timing.every_ctrl, spec.timing.dt
        w, n, a = self.num_envs, self.n_drones, len(self.agents)
        self.records = np.zeros((w, _RLEN), np.int64)  # the worlds' records, one row each
        self.table = np.zeros((w, 3), np.int64)  # model, data, record addresses
        self.worlds: list[callback.World] = [None] * w  # type: ignore[list-item]
        self.finished: list[callback.World | None] = [None] * w
        self.sensed = np.zeros((w, n, 3 * len(vec.SENSED)))
        self.obs = np.zeros((w, a, observation_width()))
        self.reward = np.zeros((w, a))
        self._err, self._nearest = np.zeros((w, a, 3)), np.full((w, a), np.inf)
        self._agent_index = np.asarray(self.agents, dtype=np.int64)
        self._acceleration = None  # the compiled action law, once the first law is stacked
        self.ended, self.reason = np.zeros(w, bool), np.full(w, "", dtype=object)
        self.episodes, self.samples = np.zeros(w, np.int64), np.full(w, -1, np.int64)
        self.refill_at, self.seen_events = np.zeros(w, np.int64), np.zeros(w, np.int64)
        self.next_fault = np.zeros(w, np.int64)  # each world's next rotor fault step
        self.funnel = np.zeros((3, w, n, 3))  # rho0, rho_inf, decay per drone and axis
        self.coupling = np.asarray(spec.topology.coupling, dtype=float)
        self.laws: list[ActionLaw] = [None] * w  # type: ignore[list-item]
        self.threads = max(1, min(int(threads or os.cpu_count() or 1), w))
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        self._stack = ExitStack()
        self._stack.enter_context(callback.installed())
        self._mode_field = self._wrench_field = -1
        self.reset_worlds(np.ones(w, bool))

    # -- set-up ------------------------------------------------------------------------------

    @staticmethod
    def _base(scenario: str | Path | Scenario, overrides: Sequence[str]) -> Scenario:
        if isinstance(scenario, (str, Path)):
            return read_scenario(scenario, [*overrides, "controller.backend=numba"])
        if overrides:
            raise EnvError("overrides apply to a scenario file; pass the file's path")
        ctrl = scenario.controller.model_copy(update={"backend": "numba"})
        return scenario.model_copy(update={"controller": ctrl})

    def _vary(self, vary: Mapping[str, Any]) -> dict[str, Distribution]:
        out = {}
        for key, dist in vary.items():
            try:
                out[key] = Distribution.model_validate(dist)
            except ValidationError as exc:
                raise EnvError(f"vary.{key}: {exc.errors()[0]['msg']}") from None
        return out

    def scenario_of(self, sample: int) -> Scenario:
        """The scenario of sample ``sample``: its seed and ``vary`` values on the base."""
        data = copy.deepcopy(self.base_data)
        stream = SimpleNamespace(seed=self.seed, vary=self.vary)
        sets = [("seed", sample_seed(self.seed, sample)),
                *sample_values(stream, sample, self.base_data).items()]  # fmt: skip
        on_breach = "stop" if "breach" in self.terminate_on else "continue"
        sets += [("controller.on_breach", on_breach)]
        for key, value in sets:
            set_key(data, key, value, self.file)
        overrides = tuple(f"{key}={json.dumps(value)}" for key, value in sets)
        return parse_scenario(data, file=self.file, overrides=overrides)

    def _world(self, w: int, sample: int) -> None:
        """World ``w`` begins sample ``sample``'s episode (a new model, buffers and record)."""
        spec = build_checked(self.scenario_of(sample))
        if spec.n_drones != self.n_drones:
            raise EnvError(f"sample {sample} has {spec.n_drones} drones, not {self.n_drones}")
        parts = make_parts(spec)
        parts.controller.__class__ = _agent_class(type(parts.controller))
        world = callback.World(spec, parts)
        _, wrench_field, mode_field = vec.agent_controller(type(parts.controller).compiled())
        self._wrench_field = int(wrench_field)
        mode = world.backend.controller_buffers.iv(mode_field)
        mode[self.agents] = vec.ADD if self.residual else vec.SET
        old = self.worlds[w]
        if old is not None:  # kept for result(finished=True): its record, off the shared row
            old.parts.scene.model.numeric_data[:WORLD] = 0.0
            old.record = old.record.copy()
            self.finished[w] = old
        self.records[w] = world.record
        world.record = self.records[w]  # a view: the callback and the host read one row
        row = self.records[w].ctypes.data
        scene = parts.scene
        if scene.model.nnumeric < 1 or scene.model.numeric_size[0] != WORLD:
            raise EnvError("the scene has no numeric 'ppfc_world' for the callback engine")
        scene.model.numeric_data[:WORLD].view(np.int64)[:] = [_MARKER, row]
        self.table[w] = scene.model._address, scene.data._address, row
        inputs = world.backend.inputs
        if not 0 <= -inputs.start < inputs.block:
            world.backend.refill(0)
        self.refill_at[w] = world.backend.inputs.start + inputs.block
        law = action_law(self.control, self.agents, spec.controller_context, parts.mixer,
                         spec.scenario.controller, self.inner_loop)  # fmt: skip
        self.laws[w], self.worlds[w], self.samples[w] = law, world, sample
        f = spec.controller_context.funnel
        for q, v in enumerate((f.rho0, f.rho_inf, f.decay)):
            self.funnel[q, w] = np.broadcast_to(np.asarray(v, float), (self.n_drones, 3))
        self.seen_events[w], self.ended[w], self.reason[w] = 0, False, ""
        self.next_fault[w] = min((f.step for f in spec.faults), default=np.iinfo(np.int64).max)

    def reset_worlds(self, mask: np.ndarray, seed: int | None = None) -> None:
        """Begin the next episode of every world where ``mask`` (``seed``: restart the samples'
        stream from it, episode 0 of every world)."""
        if seed is not None:
            self.seed, self.episodes[:] = int(seed), 0
        try:
            for w in np.flatnonzero(mask):
                self._world(int(w), int(self.episodes[w] * self.num_envs + w))
                self.episodes[w] += 1
        except PpfcError as exc:
            raise EnvError(f"a sampled episode cannot be built: {exc}") from None
        self.law = ActionLaw.stack(self.laws)
        if self.control == "acceleration" and self._acceleration is None:
            step = vec.acceleration_step()  # its inner loops compiled (the same laws)
            rows = len(self.law.mass)
            step.prepare(np.zeros((rows, 3)), np.zeros((rows, 3 * len(vec.SENSED))),
                         *self._acceleration_args(), np.empty((rows, 4)))  # fmt: skip
            self._acceleration = step.function
        self._sense(np.asarray(mask, bool))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(W A, width)`` the actions' bounds: the law's, or with ``residual`` a thrust
        offset's ``+-(thrust_max - thrust_min)`` (``inf`` for ideal rotors)."""
        if not self.residual:
            return self.law.low, self.law.high
        span = self.law.high - self.law.low
        return -span, span

    def times(self) -> np.ndarray:
        """``(W,)`` each world's time at its coming control step (its end once ended), s."""
        n_steps = self.worlds[0].spec.timing.n_steps
        return np.minimum(self.records[:, R.K], n_steps) * self.dt

    # -- stepping ----------------------------------------------------------------------------

    def _sense(self, which: np.ndarray) -> None:
        """Observe the worlds of ``which`` at their coming step (a finished one at its end)."""
        n_steps = self.worlds[0].spec.timing.n_steps
        ks = np.where(which, np.minimum(self.records[:, R.K], n_steps), -1)
        for w in np.flatnonzero(which & (ks >= self.refill_at)):
            self.worlds[w].backend.refill(int(ks[w]))  # a finished world's last block
            self.refill_at[w] = ks[w] + self.worlds[w].backend.inputs.block
        vec.sense_many(self.table[:, 2], ks, self.sensed)
        t = (ks * self.dt)[:, None, None]
        rho = funnel_value(*self.funnel[:, :, self.agents], t)[0]  # (W, A, 3), the law
        vec.observe_many(self.sensed, self.coupling, self._agent_index, which,
                         np.ascontiguousarray(rho), self.obs, self._err, self._nearest)  # fmt: skip
        self.reward[which] = self.reward_fn.batch(self._err, self._nearest)[which]

    def step(self, actions: np.ndarray, live: np.ndarray | None = None) -> None:
        """One control period of the worlds of ``live`` (default: every world not ended) with
        ``actions`` ``(W, A, width)`` (clipped to the bounds); updates :attr:`obs`,
        :attr:`reward`, :attr:`ended` and :attr:`reason`."""
        live = ~self.ended if live is None else np.asarray(live, bool) & ~self.ended
        w_, a_ = self.num_envs, len(self.agents)
        act = self.law.clip(np.asarray(actions, dtype=float).reshape(w_ * a_, -1))
        if self.residual:  # the law's bounds were checked for the shape only
            low, high = self.bounds()
            act = np.minimum(np.maximum(np.asarray(actions, float).reshape(act.shape), low), high)
        s = self.sensed[:, self.agents].reshape(w_ * a_, -1)
        wrench = np.zeros((w_, self.n_drones, 4))
        wrench[:, self.agents] = self._wrench(act, s).reshape(w_, a_, 4)
        vec.put_many(self.table[:, 2], self._wrench_field, wrench)
        n_steps = self.worlds[0].spec.timing.n_steps
        k = self.records[:, R.K].copy()
        end = np.minimum(k + self.every, n_steps)
        for w in np.flatnonzero(live & (k >= self.refill_at)):
            self.worlds[w].backend.refill(int(k[w]))
            self.refill_at[w] = k[w] + self.worlds[w].backend.inputs.block
        for w in np.flatnonzero(live & (self.next_fault < end)):  # rotor faults: up to each
            faults = self.worlds[w].spec.faults
            for fault in [f for f in faults if k[w] <= f.step < end[w]]:
                self._fly(np.arange(w, w + 1), np.array([fault.step - self.records[w, R.K]]))
                if self.records[w, R.STATUS] == RUNNING:
                    self.worlds[w]._fault(fault, fault.step)
            later = [f.step for f in faults if f.step >= end[w]]
            self.next_fault[w] = min(later, default=np.iinfo(np.int64).max)
        counts = np.where(live, end - self.records[:, R.K], 0)
        self._fly(np.arange(w_), counts)
        self._settle(live, n_steps)

    def _wrench(self, act: np.ndarray, s: np.ndarray) -> np.ndarray:
        """``(W A, 4)`` the agents' wrench of ``act`` from their sensed rows ``s``: the action
        law's :meth:`~ppfc_mj.env.actions.ActionLaw.wrench`, compiled for ``acceleration``
        (:func:`ppfc_mj.sim.vec.acceleration_step`, the same laws; a test holds them equal)."""
        if self.control != "acceleration":
            law = self.law
            meas = SimpleNamespace(euler=s[:, 6:9], euler_rate=s[:, 9:12])
            return law.wrench(act, meas, SimpleNamespace(yaw=s[:, 21], yaw_rate=s[:, 22]))
        out = np.empty((len(act), 4))
        self._acceleration(0, act, s, *self._acceleration_args(), out)
        return out

    def _acceleration_args(self) -> tuple:
        """The stacked law's parameters as :func:`ppfc_mj.sim.vec.acceleration_step` takes them."""
        law = self.law
        return (law.mass.reshape(-1), law.min_uz, law.max_tan, law.inertia, float(law.lift[2]),
                float(law.inner.angle_gain), float(law.inner.rate_gain))  # fmt: skip

    def _fly(self, idx: np.ndarray, counts: np.ndarray) -> None:
        counts = np.maximum(counts, 0).astype(np.int64)
        if self._pool is None or len(idx) < 2:
            vec.fly_many(self.table[idx], counts)
            return
        shares = np.array_split(np.arange(len(idx)), self.threads)
        jobs = [self._pool.submit(vec.fly_many, self.table[idx[q]], counts[q])
                for q in shares if len(q)]  # fmt: skip
        for job in jobs:
            job.result()

    def _settle(self, live: np.ndarray, n_steps: int) -> None:
        """Read each live world's state after its period: its end and why, its observation."""
        r = self.records
        for w in np.flatnonzero(live & (r[:, R.STATUS] == RUNNING) & (r[:, R.K] == n_steps)):
            self.worlds[w].last_step()  # the run's last step: logs, may find a breach
        if "contact" in self.terminate_on:
            for w in np.flatnonzero(live & (r[:, R.NEV] > self.seen_events)):
                kinds = self.worlds[w].events[self.seen_events[w] : r[w, R.NEV], 0]
                if (kinds == callback.CONTACT).any() and r[w, R.STATUS] == RUNNING:
                    self.ended[w], self.reason[w] = True, "contact"
                self.seen_events[w] = r[w, R.NEV]
        sense = live & ~self.ended
        self._sense(sense & (r[:, R.STATUS] == RUNNING) | (live & self.ended))
        bad = sense & (r[:, R.STATUS] == RUNNING) & ~np.isfinite(self.sensed).all((1, 2))
        if bad.any():  # a non-finite state: the kernel's next step finds it (and stops)
            self._fly(np.flatnonzero(bad), np.ones(int(bad.sum()), np.int64))
        over = (r[:, R.STATUS] != RUNNING) | (r[:, R.K] > n_steps)
        for w in np.flatnonzero(live & ~self.ended & over):
            status, code = r[w, R.STATUS], int(r[w, R.CODE])
            if status == callback.STOPPED:
                self.ended[w] = True
                self.reason[w] = "divergence" if code & _HALT else "breach"
                if not code & _HALT:
                    self._sense(np.arange(self.num_envs) == w)
            elif status != RUNNING:
                why = "its event buffer overflowed" if status == callback.OVERFLOW else "a block"
                raise EnvError(f"world {w}: the simulation failed ({why})")
            elif r[w, R.K] > n_steps:
                self.ended[w], self.reason[w] = True, "time_limit"

    # -- results -----------------------------------------------------------------------------

    def result(self, w: int, *, finished: bool = False) -> RunResult:
        """World ``w``'s current episode (``finished``: its previous one) as a RunResult."""
        world = self.finished[w] if finished else self.worlds[w]
        if world is None:
            raise EnvError(f"world {w} has no finished episode yet")
        return world.result(0.0)

    def write(self, w: int, out: str | Path, *, record: bool = True, force: bool = False,
              finished: bool = False) -> list[Path]:  # fmt: skip
        """World ``w``'s episode (``finished``: the one before) as ``ppfc-mj run`` writes a run:
        ``summary.json`` and (``record``) ``recording.rrd`` in ``out`` (refused where a run is
        unless ``force``)."""
        from ppfc_mj.analysis.metrics import summarize
        from ppfc_mj.outputs import prepare_out_dir, write_json_atomic

        out = Path(out)
        prepare_out_dir(out, force)
        result = self.result(w, finished=finished)
        result.summary = summarize(result)
        result.summary["env"] = {
            "control": self.control, "agents": self.agents.tolist(), "residual": self.residual,
            "world": int(w), "sample": int(self.samples[w]), "reason": str(self.reason[w]),
        }  # fmt: skip
        written = [out / "summary.json"]
        write_json_atomic(written[0], result.summary)
        if record:
            from ppfc_mj.record import write_recording

            written.append(write_recording(result, out / "recording.rrd", result.summary))
        return written

    def close(self) -> None:
        """Release the worlds' marks, the control callback and the threads."""
        for world in self.worlds:
            if world is not None:
                world.parts.scene.model.numeric_data[:WORLD] = 0.0
        self._stack.close()
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
