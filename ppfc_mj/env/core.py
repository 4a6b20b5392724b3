"""The stepping core that the dm_env, Gymnasium and PettingZoo environments share.

One environment step is one control period of the scenario. The core drives the closed loop of
``ppfc-mj run`` itself (:class:`~ppfc_mj.sim.loop.ClosedLoop` over the numpy backend,
:class:`~ppfc_mj.sim.numpy_step.NumpyStep`): same plant, truth effects, sensors, channel,
faults, events, logged series and metrics. Only the controller is wrapped: the scenario's
controller still runs for every drone each control step (it flies the drones that are not
agents, and its formation error, funnel and breach flags are what the metrics and the breach
events read), and the agents' rows of its wrench are replaced by what their actions ask for
(:mod:`ppfc_mj.env.actions`); with ``control="thrusts"`` the agents' rotor commands are their
actions themselves. The scenario's controller advances its state with the wrench every rotor
really produced, as in ``run``.

The loop pauses just before each control step ``k``: the core measures the state there with
the very call the backend's step makes (:meth:`NumpyStep.sense`: same state, same noise row),
builds the agents' observations, takes their actions, and runs the steps ``k .. k + every_ctrl
- 1`` (the last episode step also runs step ``n_steps``, which only logs). See ``docs/env.md``.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ppfc_mj.analysis.metrics import summarize
from ppfc_mj.api import build_checked
from ppfc_mj.control.base import Controller, Desired, Measurement
from ppfc_mj.env.actions import ActionLaw, InnerLoop, action_law
from ppfc_mj.env.observe import Observer
from ppfc_mj.env.reward import FormationReward, RewardFn
from ppfc_mj.errors import PpfcError
from ppfc_mj.outputs import lock_out_dir, prepare_out_dir, write_json_atomic
from ppfc_mj.runspec import RunSpec
from ppfc_mj.scenario import Scenario, read_scenario
from ppfc_mj.sim.loop import ClosedLoop
from ppfc_mj.sim.numpy_step import NumpyStep
from ppfc_mj.sim.parts import LoopParts, make_parts
from ppfc_mj.sim.result import RunResult

__all__ = ["EnvCore", "EnvStep", "TERMINATIONS", "EnvError"]

TERMINATIONS = ("contact", "breach")
"""What may end an episode besides divergence (which always does) and the time limit."""

_REASONS = {
    "stopped_on_contact": "contact", "stopped_on_breach": "breach", "diverged": "divergence",
    "completed": "time_limit",
}  # fmt: skip


class EnvError(PpfcError):
    """The environment was used out of order or given something it cannot use."""


@dataclass
class EnvStep:
    """One environment step: the agents' ``(A, ...)`` observations, ``(A,)`` rewards, whether
    the episode ended (``terminated``: contact, breach or divergence; ``truncated``: the
    scenario's duration ran out) and why (``reason``: ``""`` while it runs, ``contact``,
    ``breach``, ``divergence`` or ``time_limit``; ``detail`` the run's own sentence)."""

    observation: dict[str, np.ndarray]
    reward: np.ndarray
    terminated: bool
    truncated: bool
    reason: str
    detail: str


class _Mixer:
    """The run's mixer, except that the agents' rotor commands are set (``thrusts``)."""

    def __init__(self, mixer: Any, agents: np.ndarray) -> None:
        self.mixer, self.agents = mixer, agents
        self.n, self.override = mixer.n, None

    def wrench_to_thrusts(self, wrench: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        thrusts = self.mixer.wrench_to_thrusts(wrench, out)
        if self.override is not None:
            thrusts[self.agents] = self.override
        return thrusts

    def thrusts_to_wrench(self, thrusts: np.ndarray) -> np.ndarray:
        return self.mixer.thrusts_to_wrench(thrusts)


class _AgentsController(Controller):
    """The scenario's controller with the agents' rows of its wrench from their actions."""

    kind = "env"

    def __init__(self, inner: Controller, law: ActionLaw, mixer: _Mixer) -> None:  # noqa: D107
        self.inner, self.law, self.mixer = inner, law, mixer
        self.action = np.zeros_like(law.low)
        self.applied = np.zeros((inner.breach.shape[0], 4))

    @classmethod
    def params_from(cls, config: Any) -> Any:
        raise EnvError("the environment's controller is made by ppfc_mj.env, not by a scenario")

    @property
    def breach(self) -> np.ndarray:  # type: ignore[override]
        return self.inner.breach

    @property
    def coupled_accel(self) -> np.ndarray | None:
        return getattr(self.inner, "coupled_accel", None)

    def reset(self) -> None:
        self.inner.reset()

    def compute(self, t: float, meas: Measurement, desired: Desired) -> np.ndarray:
        wrench = np.array(self.inner.compute(t, meas, desired), dtype=float)
        wrench[self.law.agents] = self.law.wrench(self.action, meas, desired)
        self.mixer.override = self.law.thrusts(self.action)
        return wrench

    def commit(self, applied_wrench: np.ndarray, meas: Measurement) -> None:
        self.applied = np.array(applied_wrench, dtype=float)
        self.inner.commit(applied_wrench, meas)

    def telemetry(self) -> Any:
        return self.inner.telemetry()


def _agent_ids(agents: int | str | Sequence[int], n: int) -> np.ndarray:
    if isinstance(agents, str):
        if agents != "all":
            raise EnvError(f"agents must be 'all', a drone index or a list of them, got {agents!r}")
        return np.arange(n)
    ids = np.atleast_1d(np.asarray(agents))
    if ids.dtype.kind not in "iu" or ids.ndim != 1 or not len(ids):
        raise EnvError(f"agents must be 'all', a drone index or a list of them, got {agents!r}")
    bad = [int(i) for i in ids if not 0 <= i < n]
    if bad or len(set(ids.tolist())) != len(ids):
        raise EnvError(f"agents {ids.tolist()}: need distinct drone indices in 0..{n - 1}")
    return ids.astype(np.int64)


def _numpy_scenario(scenario: str | Path | Scenario, overrides: Sequence[str]) -> Scenario:
    """The scenario with ``controller.backend: numpy`` (the environment's backend)."""
    if isinstance(scenario, (str, Path)):
        return read_scenario(scenario, [*overrides, "controller.backend=numpy"])
    if overrides:
        raise EnvError("overrides apply to a scenario file; pass the file's path")
    ctrl = scenario.controller.model_copy(update={"backend": "numpy"})
    return scenario.model_copy(update={"controller": ctrl})


class EnvCore:
    """One scenario as an environment for the agent drones (``ppfc_mj.env.make``'s core).

    Attributes:
        spec: the current episode's built run; agents: ``(A,)`` drone indices.
        law: the action kind (:class:`~ppfc_mj.env.actions.ActionLaw`: bounds, names).
        observer: builds the observations (:mod:`ppfc_mj.env.observe`).
        measurement, desired: every drone's at the coming control step (copies: for expert
            policies, such as a controller of the project run on the same measurements).
        applied_wrench: ``(n, 4)`` the wrench the rotors produced at the last control step.
        time: the coming control step's time, s; episode: episodes begun so far.
    """

    def __init__(
        self,
        scenario: str | Path | Scenario,
        *,
        control: str = "thrusts",
        agents: int | str | Sequence[int] = "all",
        terminate_on: Collection[str] | str = TERMINATIONS,
        reward: RewardFn | None = None,
        overrides: Sequence[str] = (),
        inner_loop: InnerLoop | None = None,
    ) -> None:
        self.scenario = _numpy_scenario(scenario, overrides)
        spec = build_checked(self.scenario)
        self.agents = _agent_ids(agents, spec.n_drones)
        if terminate_on == "scenario":  # what `ppfc-mj run` does
            stops = {"breach"} if spec.scenario.controller.on_breach == "stop" else set()
        else:
            stops = {terminate_on} if isinstance(terminate_on, str) else set(terminate_on)
        unknown = sorted(stops - set(TERMINATIONS))
        if unknown:
            raise EnvError(
                f"terminate_on: unknown {unknown} (choose from {', '.join(TERMINATIONS)}, or "
                "'scenario'; divergence always ends an episode)"
            )
        self.terminate_on = tuple(t for t in TERMINATIONS if t in stops)
        self.control, self.inner_loop = control, inner_loop or InnerLoop()
        self.reward_fn: RewardFn = reward or FormationReward(spec.scenario.safety.distance)
        self.episode = 0
        self._begin(spec)

    # -- episodes ----------------------------------------------------------------------------

    def _begin(self, spec: RunSpec) -> None:
        """Build the episode's parts, backend and loop, and run to its first control step."""
        self.spec = spec
        parts = make_parts(spec)
        parts.scene.reset()
        mixer = _Mixer(parts.mixer, self.agents)
        law = action_law(self.control, self.agents, spec.controller_context, parts.mixer,
                         spec.scenario.controller, self.inner_loop)  # fmt: skip
        self.law = law
        self.controller = type(
            "AgentsController", (_AgentsController,),
            {"telemetry_widths": dict(type(parts.controller).telemetry_widths)},
        )(parts.controller, law, mixer)  # fmt: skip
        self.parts: LoopParts = replace(parts, controller=self.controller, mixer=mixer)
        self.backend = NumpyStep(self.parts, np.random.default_rng(spec.scenario.seed))
        self.loop = ClosedLoop(self.parts, self.backend)
        self.loop.stop_on_breach = "breach" in self.terminate_on
        self.loop.stop_on_contact = "contact" in self.terminate_on
        self.observer = Observer(spec.topology, spec.controller_context.funnel,
                                 self.backend.pairs, self.agents)  # fmt: skip
        self.applied_wrench = np.zeros((spec.n_drones, 4))
        self.last_obs: dict[str, np.ndarray] | None = None
        self.reason, self.detail = "", ""
        self._fresh = True
        self._sense(0)

    def reset(self, seed: int | None = None) -> dict[str, np.ndarray]:
        """Begin an episode (``seed``: the scenario's ``seed`` for it; ``None``: the
        scenario's own); the agents' first observations."""
        scenario = self.scenario if seed is None else self.scenario.with_overrides(seed=seed)
        same = scenario.seed == self.spec.scenario.seed
        if not (same and self._fresh):  # else the episode built last is still untouched
            self._begin(self.spec if same else build_checked(scenario))
        self._fresh = False
        self.episode += 1
        return self._copy(self.last_obs)

    @property
    def done(self) -> bool:
        return self.loop.done

    def step(self, action: np.ndarray) -> EnvStep:
        """Apply the agents' ``(A, width)`` action (clipped to the bounds) for one control
        period; the step's observations, rewards and end."""
        if self.loop.done:
            raise EnvError("the episode has ended: call reset()")
        self.controller.action = self.law.clip(action)
        self._fresh = False
        tm = self.spec.timing
        k = self.loop.next
        stop = min(k + tm.every_ctrl, tm.n_steps)
        self.loop.run_to(stop if stop < tm.n_steps else tm.n_steps + 1)
        status = self.loop.status
        if status in ("interrupted", "error"):
            if status == "interrupted":
                raise KeyboardInterrupt
            raise EnvError(f"the simulation failed: {self.loop.reason}\n{self.loop.error}")
        self.applied_wrench = self.controller.applied.copy()
        if not self.loop.done:
            self._sense(self.loop.next)  # may find the state diverged and end the run
        elif status != "diverged":  # the state where the run stopped (a contact: after mj_step)
            self._sense(self.loop.step + (status == "stopped_on_contact"))
        status, obs = self.loop.status, self.last_obs
        if self.loop.done:
            self.reason, self.detail = _REASONS[status], self.loop.reason
        rewards = np.array(
            [self.reward_fn(self.agent_obs(obs, a)) for a in range(len(obs["time"]))]
        )
        done = self.loop.done
        ended = done and status != "completed", done and status == "completed"
        return EnvStep(self._copy(obs), rewards, *ended, self.reason, self.detail)

    def _sense(self, k: int) -> None:
        """Measure the state before step ``k``'s control: :attr:`measurement`, :attr:`desired`,
        the observations. A non-finite state ends the run there (the last observation stays)."""
        plant, backend = self.parts.plant, self.backend
        inputs = backend.inputs
        if not 0 <= k - inputs.start < inputs.block:
            backend.refill(k)  # what the loop would do at step k (the same block, the same draws)
        state = plant.read()
        if k > 0 and not (np.isfinite(state.position).all() and np.isfinite(state.velocity).all()):
            self.loop.run_to(k + 1)  # the backend's step reports it; the loop ends the run
            return  # (the step's other divergence checks end the run at the next env step)
        meas, desired = backend.sense(k, state)
        self.time = k * self.spec.timing.dt
        self.measurement = Measurement(*(np.array(getattr(meas, f)) for f in
                                         ("position", "velocity", "euler", "euler_rate",
                                          "rotation")))  # fmt: skip
        self.desired = Desired(*(np.array(v, dtype=float) for v in vars(desired).values()))
        self.last_obs = self.observer.observe(self.time, self.measurement, self.desired)

    @staticmethod
    def agent_obs(obs: dict[str, np.ndarray], a: int) -> dict[str, np.ndarray]:
        """Agent ``a``'s observation (row ``a`` of each key, copied)."""
        return {key: value[a].copy() for key, value in obs.items()}

    @staticmethod
    def _copy(obs: dict[str, np.ndarray] | None) -> dict[str, np.ndarray]:
        assert obs is not None
        return {key: value.copy() for key, value in obs.items()}

    # -- results -----------------------------------------------------------------------------

    def result(self) -> RunResult:
        """The episode so far as a :class:`RunResult` (``.summary`` included; status
        ``interrupted`` while the episode runs). The summary's ``env`` says who flew."""
        result = self.loop.result()
        if not self.loop.done:
            result.status = "interrupted"
            result.reason = f"episode in progress at t = {self.time:.3f} s"
        result.summary = summarize(result)
        result.summary["env"] = {
            "control": self.control,
            "agents": [int(i) for i in self.agents],
            "terminate_on": list(self.terminate_on),
            "episode": self.episode,
            "reason": self.reason,
        }
        return result

    def write(self, out: str | Path, *, record: bool = True, force: bool = False) -> list[Path]:
        """Write the episode's ``summary.json`` and (``record``) ``recording.rrd`` into
        ``out`` as ``ppfc-mj run`` does; refuses a folder holding a run unless ``force``."""
        out = Path(out)
        with lock_out_dir(out):  # held while it writes, released after (ppfc_mj.outputs)
            prepare_out_dir(out, force)
            result = self.result()
            written = [out / "summary.json"]
            write_json_atomic(written[0], result.summary)
            if record:
                from ppfc_mj.record import write_recording

                written.append(write_recording(result, out / "recording.rrd", result.summary))
        return written
