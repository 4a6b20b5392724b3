"""The batched core (:mod:`ppfc_mj.env.batch`) in dm_env's and PettingZoo's forms.

- :class:`BatchedDmEnv`: ``reset()`` and ``step(actions)`` return one ``dm_env.TimeStep`` whose
  fields are arrays over the worlds: ``step_type`` ``(W,)`` (``dm_env.StepType`` values),
  ``reward`` ``(W, A)``, ``discount`` ``(W,)`` (0 after a termination, 1 otherwise),
  ``observation`` ``(W, A, D)``. A world whose step was ``LAST`` begins its next episode at the
  next ``step()`` (``FIRST``, reward 0; its action is ignored), as a single dm_env does.
  ``world(w)`` is world ``w`` alone as a ``dm_env.Environment`` (it steps that world only).
- :class:`BatchedParallelEnv`: a PettingZoo ``ParallelEnv`` whose agents are the agent drones
  of every world, named ``w<w>_drone<i>``; a world's agents leave together when its episode
  ends (``infos`` say why), and the episode of the whole batch ends when every world's has
  (no auto-reset: ``reset()`` begins the next episodes).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import dm_env
import numpy as np
from dm_env import specs

from ppfc_mj.env.batch import BatchCore, observation_width
from ppfc_mj.scenario import Scenario

__all__ = ["BatchedDmEnv", "WorldEnv", "BatchedParallelEnv"]


def _specs(core: BatchCore) -> tuple[specs.Array, specs.BoundedArray, specs.Array]:
    a = len(core.agents)
    low, high = (b.reshape(core.num_envs, a, -1)[0] for b in core.bounds())
    return (specs.Array((a, observation_width()), np.float64, name="observation"),
            specs.BoundedArray(low.shape, np.float64, low, high, name=core.control),
            specs.Array((a,), np.float64, name="reward"))  # fmt: skip


class BatchedDmEnv:
    """``num_envs`` worlds in dm_env's style (module docstring; keywords: ``BatchCore``'s)."""

    def __init__(self, scenario: str | Path | Scenario, *, num_envs: int, **kwargs: Any) -> None:
        self.core = BatchCore(scenario, num_envs=num_envs, **kwargs)
        self._pending = np.zeros(num_envs, bool)
        self._obs_spec, self._action_spec, self._reward_spec = _specs(self.core)

    def reset(self) -> dm_env.TimeStep:
        w = self.core.num_envs
        self.core.reset_worlds(np.ones(w, bool))
        self._pending[:] = False
        first = np.full(w, int(dm_env.StepType.FIRST))
        return dm_env.TimeStep(first, np.zeros_like(self.core.reward), np.ones(w),
                               self.core.obs.copy())  # fmt: skip

    def step(self, actions: np.ndarray) -> dm_env.TimeStep:
        core, reset = self.core, self._pending.copy()
        if reset.any():
            core.reset_worlds(reset)
        live = ~reset & ~core.ended
        core.step(actions, live)
        ended = core.ended & live
        limit = core.reason == "time_limit"
        step_type = np.where(ended, int(dm_env.StepType.LAST), int(dm_env.StepType.MID))
        step_type[reset] = int(dm_env.StepType.FIRST)
        discount = np.where(ended & ~limit, 0.0, 1.0)
        reward = np.where(live[:, None], core.reward, 0.0)
        self._pending = ended
        return dm_env.TimeStep(step_type, reward, discount, core.obs.copy())

    def world(self, w: int) -> WorldEnv:
        """World ``w`` alone as a ``dm_env.Environment``."""
        return WorldEnv(self.core, w)

    def observation_spec(self) -> specs.Array:
        """One world's: ``(A, D)``."""
        return self._obs_spec

    def action_spec(self) -> specs.BoundedArray:
        return self._action_spec

    def reward_spec(self) -> specs.Array:
        return self._reward_spec

    def close(self) -> None:
        self.core.close()


class WorldEnv(dm_env.Environment):
    """World ``w`` of a batched core as a ``dm_env.Environment`` (the other worlds wait)."""

    def __init__(self, core: BatchCore, w: int) -> None:
        self.core, self.w = core, int(w)
        self._mask = np.arange(core.num_envs) == self.w
        self._obs_spec, self._action_spec, self._reward_spec = _specs(core)
        self._needs_reset = True

    def reset(self) -> dm_env.TimeStep:
        self.core.reset_worlds(self._mask)
        self._needs_reset = False
        return dm_env.restart(self.core.obs[self.w].copy())

    def step(self, action: Any) -> dm_env.TimeStep:
        if self._needs_reset:
            return self.reset()
        core, a = self.core, len(self.core.agents)
        actions = np.zeros((core.num_envs, a, self._action_spec.shape[-1]))
        actions[:] = np.clip(0.0, self._action_spec.minimum, self._action_spec.maximum)
        actions[self.w] = np.reshape(action, (a, -1))
        core.step(actions, self._mask)
        obs, reward = core.obs[self.w].copy(), core.reward[self.w].copy()
        if core.ended[self.w]:
            self._needs_reset = True
            end = dm_env.truncation if core.reason[self.w] == "time_limit" else dm_env.termination
            return end(reward, obs)
        return dm_env.transition(reward, obs)

    def observation_spec(self) -> specs.Array:
        return self._obs_spec

    def action_spec(self) -> specs.BoundedArray:
        return self._action_spec

    def reward_spec(self) -> specs.Array:
        return self._reward_spec


try:
    from gymnasium import spaces
    from pettingzoo import ParallelEnv
except ImportError:  # optional: BatchedParallelEnv needs them (pip install 'ppfc-mj[env]')
    ParallelEnv = object  # type: ignore[assignment,misc]


class BatchedParallelEnv(ParallelEnv):  # type: ignore[misc,valid-type]
    """The agent drones of ``num_envs`` worlds as one PettingZoo ``ParallelEnv`` (module
    docstring; keywords: ``BatchCore``'s)."""

    metadata = {"name": "ppfc_mj_batched", "render_modes": []}

    def __init__(self, scenario: str | Path | Scenario, *, num_envs: int, **kwargs: Any) -> None:
        self.core = core = BatchCore(scenario, num_envs=num_envs, **kwargs)
        self.possible_agents = [f"w{w}_drone{int(i)}" for w in range(num_envs)
                                for i in core.agents]  # fmt: skip
        self._where = {name: divmod(k, len(core.agents))
                       for k, name in enumerate(self.possible_agents)}  # fmt: skip
        low, high = (b.reshape(num_envs, len(core.agents), -1) for b in core.bounds())
        self._obs = spaces.Box(-np.inf, np.inf, (observation_width(),), np.float64)
        self._act = {name: spaces.Box(low[w, a], high[w, a], dtype=np.float64)
                     for name, (w, a) in self._where.items()}  # fmt: skip
        self.agents: list[str] = []

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs

    def action_space(self, agent: str) -> spaces.Box:
        return self._act[agent]

    def _out(self, names: list[str]) -> dict[str, np.ndarray]:
        return {n: self.core.obs[self._where[n]].copy() for n in names}

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        self.core.reset_worlds(np.ones(self.core.num_envs, bool), seed=seed)
        self.agents = list(self.possible_agents)
        return self._out(self.agents), {n: {"reason": ""} for n in self.agents}

    def step(self, actions: dict[str, np.ndarray]) -> tuple[dict, dict, dict, dict, dict]:
        core = self.core
        missing = [n for n in self.agents if n not in actions]
        if missing:
            raise ValueError(
                f"actions missing for {missing[:3]}{'...' if len(missing) > 3 else ''}"
            )
        full = np.zeros((core.num_envs, len(core.agents), self._act[self.agents[0]].shape[0]))
        full[:] = np.clip(0.0, *(b.reshape(full.shape) for b in core.bounds()))
        for name in self.agents:
            full[self._where[name]] = actions[name]
        core.step(full)
        names = self.agents
        rewards = {n: float(core.reward[self._where[n]]) for n in names}
        ended = {n: bool(core.ended[self._where[n][0]]) for n in names}
        limit = {n: core.reason[self._where[n][0]] == "time_limit" for n in names}
        terminations = {n: ended[n] and not limit[n] for n in names}
        truncations = {n: ended[n] and limit[n] for n in names}
        infos = {n: {"reason": core.reason[self._where[n][0]]} for n in names}
        obs = self._out(names)
        self.agents = [n for n in names if not ended[n]]
        return obs, rewards, terminations, truncations, infos

    def close(self) -> None:
        self.core.close()
