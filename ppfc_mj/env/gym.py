"""The environment for one agent as a ``gymnasium.Env`` (thin over the stepping core).

Observation: a ``spaces.Dict`` of unbounded ``float64`` boxes (the keys of
:mod:`ppfc_mj.env.observe`; ``gymnasium.wrappers.FlattenObservation`` makes it one vector).
Action: a ``float64`` box with the platform's bounds (:mod:`ppfc_mj.env.actions`; ``+-inf``
for ideal rotors, so wrap it in ``RescaleAction`` only for a limited platform). ``info``:
``reason`` (``""``, ``contact``, ``breach``, ``divergence``, ``time_limit``), ``detail`` (the
run's sentence), ``time`` (s) and ``status`` (the run's). ``terminated``: contact, breach or
divergence; ``truncated``: the scenario's duration ran out.

Seeds: ``reset(seed=s)`` flies the episode with the scenario's ``seed: s`` (its sensor noise,
lost messages, turbulence); ``reset()`` draws the next episode's seed from ``np_random``; the
first ``reset()`` without a seed uses the scenario's own seed.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ppfc_mj.env.actions import InnerLoop
from ppfc_mj.env.core import TERMINATIONS, EnvCore, EnvError
from ppfc_mj.env.reward import RewardFn
from ppfc_mj.scenario import Scenario
from ppfc_mj.sim.result import RunResult

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as exc:  # an optional dependency: say how to get it
    raise ImportError("ppfc_mj.env.make_gym needs gymnasium: pip install 'ppfc-mj[env]'") from exc

__all__ = ["FormationGymEnv", "observation_space"]


def observation_space(core: EnvCore) -> spaces.Dict:
    """One agent's observation space: an unbounded ``float64`` box per key."""
    boxes = {}
    for key, shape in core.observer.shapes().items():
        low = 0.0 if key in ("neighbour_mask", "nearest_distance") else -np.inf
        high = 1.0 if key == "neighbour_mask" else np.inf
        boxes[key] = spaces.Box(low, high, shape, np.float64)
    return spaces.Dict(boxes)


def info_of(core: EnvCore) -> dict[str, Any]:
    """A fresh ``info`` dict of the core's state."""
    return {"reason": core.reason, "detail": core.detail, "time": float(core.time),
            "status": core.loop.status}  # fmt: skip


class FormationGymEnv(gymnasium.Env):
    """Drone ``agent`` of a scenario as a Gymnasium environment; the other drones are flown by
    the scenario's controller. Arguments as :class:`ppfc_mj.env.dm.FormationEnv` (``agent``: one
    drone index)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: str | Path | Scenario,
        *,
        agent: int = 0,
        control: str = "thrusts",
        terminate_on: Collection[str] | str = TERMINATIONS,
        reward: RewardFn | None = None,
        overrides: Sequence[str] = (),
        inner_loop: InnerLoop | None = None,
    ) -> None:
        if not isinstance(agent, (int, np.integer)):
            raise EnvError(f"make_gym flies one agent: a drone index, got {agent!r}")
        self.core = EnvCore(scenario, control=control, agents=[int(agent)],
                            terminate_on=terminate_on, reward=reward, overrides=overrides,
                            inner_loop=inner_loop)  # fmt: skip
        law = self.core.law
        self.observation_space = observation_space(self.core)
        self.action_space = spaces.Box(law.low[0], law.high[0], (law.width,), np.float64)
        self._seeded = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        if seed is None and not self._seeded:
            seed = self.core.scenario.seed
        super().reset(seed=seed)
        episode = seed if seed is not None else int(self.np_random.integers(2**31 - 1))
        self._seeded = True
        obs = self.core.reset(episode)
        return EnvCore.agent_obs(obs, 0), info_of(self.core)

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        out = self.core.step(np.reshape(action, (1, -1)))
        obs = EnvCore.agent_obs(out.observation, 0)
        return obs, float(out.reward[0]), out.terminated, out.truncated, info_of(self.core)

    def result(self) -> RunResult:
        """The episode's :class:`RunResult`, ``.summary`` included."""
        return self.core.result()

    def write(self, out: str | Path, *, record: bool = True, force: bool = False) -> list[Path]:
        """``summary.json`` and ``recording.rrd`` of the episode (:meth:`EnvCore.write`)."""
        return self.core.write(out, record=record, force=force)
