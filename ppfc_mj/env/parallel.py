"""Several agents as a PettingZoo ``ParallelEnv`` (thin over the stepping core).

Agents are named ``drone<i>`` after their index in the scenario; each has the observation and
action spaces of :mod:`ppfc_mj.env.gym` (the same objects every call). Every live agent acts
each step (a missing action is an error, not a silent hover). The formation shares one episode:
all agents terminate together (contact, breach, divergence: every agent's ``terminations``) or
are truncated together (the scenario's duration), and ``agents`` is then empty. ``infos`` per
agent as in :mod:`ppfc_mj.env.gym`. Seeds as there.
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
    from gymnasium import spaces
    from pettingzoo import ParallelEnv
except ImportError as exc:  # optional dependencies: say how to get them
    raise ImportError(
        "ppfc_mj.env.make_parallel needs pettingzoo and gymnasium: pip install 'ppfc-mj[env]'"
    ) from exc

from ppfc_mj.env.gym import info_of, observation_space

__all__ = ["FormationParallelEnv"]


class FormationParallelEnv(ParallelEnv):
    """The agent drones of a scenario as a PettingZoo parallel environment; the other drones
    are flown by the scenario's controller. Arguments as :class:`ppfc_mj.env.dm.FormationEnv`
    (``agents``: ``"all"`` or a list of drone indices)."""

    metadata = {"name": "ppfc_mj_formation_v0", "render_modes": []}

    def __init__(
        self,
        scenario: str | Path | Scenario,
        *,
        agents: str | Sequence[int] = "all",
        control: str = "thrusts",
        terminate_on: Collection[str] | str = TERMINATIONS,
        reward: RewardFn | None = None,
        overrides: Sequence[str] = (),
        inner_loop: InnerLoop | None = None,
    ) -> None:
        self.core = EnvCore(scenario, control=control, agents=agents, terminate_on=terminate_on,
                            reward=reward, overrides=overrides, inner_loop=inner_loop)  # fmt: skip
        self.possible_agents = [f"drone{i}" for i in self.core.agents]
        self.agents: list[str] = []
        self._observations = {name: observation_space(self.core) for name in self.possible_agents}
        law = self.core.law
        self._actions = {
            name: spaces.Box(law.low[a], law.high[a], (law.width,), np.float64)
            for a, name in enumerate(self.possible_agents)
        }
        self._rng: np.random.Generator | None = None

    def observation_space(self, agent: str) -> spaces.Dict:
        return self._observations[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._actions[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
        if seed is not None or self._rng is None:
            first = self.core.scenario.seed if seed is None else seed
            self._rng = np.random.default_rng(first)
            episode = first
        else:
            episode = int(self._rng.integers(2**31 - 1))
        obs = self.core.reset(episode)
        self.agents = list(self.possible_agents)
        return self._split(obs), {name: info_of(self.core) for name in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict[str, Any], ...]:
        missing = [name for name in self.agents if name not in actions]
        if missing:
            raise EnvError(f"no action for the live agents {missing}")
        action = np.stack([np.asarray(actions[name], dtype=float) for name in self.agents])
        out = self.core.step(action)
        names = self.agents
        obs = self._split(out.observation)
        rewards = {name: float(out.reward[a]) for a, name in enumerate(names)}
        terms = dict.fromkeys(names, bool(out.terminated))
        truncs = dict.fromkeys(names, bool(out.truncated))
        infos = {name: info_of(self.core) for name in names}
        if out.terminated or out.truncated:
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def _split(self, obs: dict[str, np.ndarray]) -> dict[str, dict[str, np.ndarray]]:
        return {name: EnvCore.agent_obs(obs, a) for a, name in enumerate(self.possible_agents)}

    def result(self) -> RunResult:
        """The episode's :class:`RunResult`, ``.summary`` included."""
        return self.core.result()

    def write(self, out: str | Path, *, record: bool = True, force: bool = False) -> list[Path]:
        """``summary.json`` and ``recording.rrd`` of the episode (:meth:`EnvCore.write`)."""
        return self.core.write(out, record=record, force=force)
