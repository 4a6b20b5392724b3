"""The environment in dm_control's API: a ``dm_env.Environment`` over the stepping core.

With one agent (``agents=i``, an index) observations are ``{key: (shape)}``, the action is
``(width,)`` and the reward a float; with several (``agents="all"`` or a list) every
observation key, the action and the reward carry a leading agent axis ``(A, ...)`` in the
order of ``agents``. Specs: ``observation_spec()`` unbounded ``float64`` arrays (the keys of
:mod:`ppfc_mj.env.observe`), ``action_spec()`` a ``BoundedArray`` with the platform's bounds
(:mod:`ppfc_mj.env.actions`; actions outside them are clipped), ``reward_spec()`` ``()`` or
``(A,)``. A ``LAST`` step has discount 0 when the episode terminated (contact, breach,
divergence) and 1 when the scenario's duration ran out; why it ended is :attr:`reason`
(``contact``, ``breach``, ``divergence``, ``time_limit``), with the run's own sentence in
:attr:`detail` (a ``TimeStep`` has no field for it). ``step()`` after ``LAST``, and on a fresh
environment, begins a new episode (``FIRST``), as dm_env requires.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

import dm_env
import numpy as np
from dm_env import specs

from ppfc_mj.env.actions import InnerLoop
from ppfc_mj.env.core import TERMINATIONS, EnvCore
from ppfc_mj.env.reward import RewardFn
from ppfc_mj.scenario import Scenario
from ppfc_mj.sim.result import RunResult

__all__ = ["FormationEnv"]


class FormationEnv(dm_env.Environment):
    """A scenario as a ``dm_env.Environment`` (module docstring; ``docs/env.md``).

    Args:
        scenario: a scenario file (with ``overrides``, ``key.path=value``) or a ``Scenario``.
        control: ``thrusts`` | ``collective_rates`` | ``acceleration``.
        agents: ``"all"``, a drone index (one agent: no agent axis) or a list of indices.
        terminate_on: any of ``contact``, ``breach`` (divergence always ends an episode), or
            ``"scenario"``: as ``ppfc-mj run`` (a breach where ``controller.on_breach: stop``).
        reward: ``reward(observation) -> float`` per agent (default
            :class:`~ppfc_mj.env.reward.FormationReward`).
        seed: ``None``: every episode uses the scenario's seed (the same sensor noise each
            time, as ``ppfc-mj run``); an int: episode seeds drawn from a generator seeded so.
        inner_loop: gains of the ``collective_rates`` and ``acceleration`` inner loops.
    """

    def __init__(
        self,
        scenario: str | Path | Scenario,
        *,
        control: str = "thrusts",
        agents: int | str | Sequence[int] = "all",
        terminate_on: Collection[str] | str = TERMINATIONS,
        reward: RewardFn | None = None,
        seed: int | None = None,
        overrides: Sequence[str] = (),
        inner_loop: InnerLoop | None = None,
    ) -> None:
        self.core = EnvCore(scenario, control=control, agents=agents, terminate_on=terminate_on,
                            reward=reward, overrides=overrides, inner_loop=inner_loop)  # fmt: skip
        self.single = isinstance(agents, (int, np.integer))
        self._seeds = None if seed is None else np.random.default_rng(seed)
        self._needs_reset = True
        a, law = len(self.core.agents), self.core.law
        lead = () if self.single else (a,)
        self._obs_spec = {
            key: specs.Array(lead + shape, np.float64, name=key)
            for key, shape in self.core.observer.shapes().items()
        }
        low, high = (law.low[0], law.high[0]) if self.single else (law.low, law.high)
        self._action_spec = specs.BoundedArray(low.shape, np.float64, low, high, name=control)
        self._reward_spec = specs.Array(lead, np.float64, name="reward")

    def reset(self) -> dm_env.TimeStep:
        seed = None if self._seeds is None else int(self._seeds.integers(2**31 - 1))
        obs = self.core.reset(seed)
        self._needs_reset = False
        return dm_env.restart(self._shape(obs))

    def step(self, action: Any) -> dm_env.TimeStep:
        if self._needs_reset:
            return self.reset()
        out = self.core.step(action)
        obs = self._shape(out.observation)
        reward = out.reward[0] if self.single else out.reward
        if out.terminated or out.truncated:
            self._needs_reset = True
            end = dm_env.termination if out.terminated else dm_env.truncation
            return end(reward, obs)
        return dm_env.transition(reward, obs)

    def _shape(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {key: value[0] for key, value in obs.items()} if self.single else obs

    def observation_spec(self) -> dict[str, specs.Array]:
        return dict(self._obs_spec)

    def action_spec(self) -> specs.BoundedArray:
        return self._action_spec

    def reward_spec(self) -> specs.Array:
        return self._reward_spec

    @property
    def reason(self) -> str:
        """Why the last episode ended (``""`` while it runs)."""
        return self.core.reason

    @property
    def detail(self) -> str:
        return self.core.detail

    def result(self) -> RunResult:
        """The episode's :class:`RunResult`, ``.summary`` included."""
        return self.core.result()

    def write(self, out: str | Path, *, record: bool = True, force: bool = False) -> list[Path]:
        """``summary.json`` and ``recording.rrd`` of the episode (:meth:`EnvCore.write`)."""
        return self.core.write(out, record=record, force=force)
