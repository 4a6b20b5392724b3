"""``W`` worlds of a scenario as a Gymnasium ``VectorEnv`` (thin over :mod:`ppfc_mj.env.batch`).

Spaces: one world's observation is a ``(A, D)`` ``float64`` box (``D`` =
:func:`~ppfc_mj.env.batch.observation_width`, the values of
:data:`~ppfc_mj.env.batch.OBSERVATION` per agent), its action a ``(A, width)`` box with the
platform's bounds (:mod:`ppfc_mj.env.actions`; with ``residual=True`` the bounds of a thrust
offset, ``+-(thrust_max - thrust_min)``); the batched spaces add the world axis. Rewards:
``(W,)`` the mean over a world's agents of :class:`~ppfc_mj.env.reward.FormationReward` (each
agent's in ``infos["agent_reward"]``).

``infos`` (arrays over the worlds, each with its ``_key`` mask, Gymnasium's convention):
``reason`` (``""``, ``contact``, ``breach``, ``divergence``, ``time_limit``), ``time`` (s),
``sample`` (the sample index of the world's episode, :meth:`BatchCore.scenario_of`) and
``agent_reward``.

Auto-reset (``autoreset_mode``, Gymnasium's :class:`~gymnasium.vector.AutoresetMode`):

- ``next_step`` (default): a world whose episode ended at step ``t`` is reset at step
  ``t + 1``: its action there is ignored, and that step returns its first observation, reward
  0, ``terminated`` and ``truncated`` False;
- ``same_step``: the ended world is reset within step ``t``, which returns its first
  observation; the last one is in ``infos["final_obs"]`` (and ``final_info``), where
  ``infos["_final_obs"]`` is True;
- ``disabled``: ended worlds stay ended (not stepped, reward 0) until
  ``reset(options={"reset_mask": mask})``.

Seeds: ``reset(seed=s)`` restarts the samples' stream from ``s`` (world ``w``'s ``j``-th episode
is sample ``j W + w``); ``reset()`` goes on with the next episodes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ppfc_mj.env.batch import BatchCore, observation_width
from ppfc_mj.env.core import EnvError
from ppfc_mj.scenario import Scenario
from ppfc_mj.sim.result import RunResult

try:
    from gymnasium import spaces
    from gymnasium.vector import AutoresetMode, VectorEnv
    from gymnasium.vector.utils import batch_space
except ImportError as exc:  # an optional dependency: say how to get it
    raise ImportError("ppfc_mj.env.make_vec needs gymnasium: pip install 'ppfc-mj[env]'") from exc

__all__ = ["FormationVectorEnv"]


class FormationVectorEnv(VectorEnv):
    """``num_envs`` worlds of ``scenario`` (keywords: :class:`~ppfc_mj.env.batch.BatchCore`'s,
    and ``autoreset_mode``)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        scenario: str | Path | Scenario,
        *,
        num_envs: int,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        **kwargs: Any,
    ) -> None:
        modes = {
            **{m.value: m for m in AutoresetMode},
            **{m.name.lower(): m for m in AutoresetMode},
        }
        mode = autoreset_mode if isinstance(autoreset_mode, AutoresetMode) else modes.get(
            str(autoreset_mode))  # fmt: skip
        if mode is None:
            names = ", ".join(m.name.lower() for m in AutoresetMode)
            raise EnvError(f"autoreset_mode must be one of {names}, got {autoreset_mode!r}")
        self.core = core = BatchCore(scenario, num_envs=num_envs, **kwargs)
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.num_envs, w, a = core.num_envs, core.num_envs, len(core.agents)
        self.single_observation_space = spaces.Box(
            -np.inf, np.inf, (a, observation_width()), np.float64
        )
        low, high = self._bounds()
        self.single_action_space = spaces.Box(low[0], high[0], dtype=np.float64)
        self.observation_space = batch_space(self.single_observation_space, w)
        self.action_space = spaces.Box(low, high, dtype=np.float64)
        self._pending = np.zeros(w, bool)

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        core = self.core
        shape = (core.num_envs, len(core.agents), core.law.width)
        low, high = core.bounds()
        return low.reshape(shape), high.reshape(shape)

    def _infos(self, live: np.ndarray | None = None) -> dict[str, Any]:
        core, w = self.core, self.core.num_envs
        mask = np.ones(w, bool)
        agent_reward = core.reward.copy()
        if live is not None:
            agent_reward[~live] = 0.0
        return {
            "reason": np.array(core.reason, dtype=object), "_reason": mask.copy(),
            "time": core.times(), "_time": mask.copy(),
            "sample": core.samples.copy(), "_sample": mask.copy(),
            "agent_reward": agent_reward, "_agent_reward": mask.copy(),
        }  # fmt: skip

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Begin every world's next episode (``options["reset_mask"]``: only those worlds)."""
        if isinstance(seed, (list, tuple)):
            raise EnvError("seed: one integer (world w's episodes are samples of its stream)")
        super().reset(seed=seed)
        mask = None if not options else options.get("reset_mask")
        mask = np.ones(self.num_envs, bool) if mask is None else np.asarray(mask, bool)
        self.core.reset_worlds(mask, seed=seed)
        self._pending[mask] = False
        return self.core.obs.copy(), self._infos()

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One control period of every world (the module docstring for the ended ones)."""
        core, mode = self.core, self.metadata["autoreset_mode"]
        reset = self._pending.copy()
        if reset.any():
            core.reset_worlds(reset)
        live = ~reset & ~core.ended
        core.step(actions, live)
        ended = core.ended & live
        limit = core.reason == "time_limit"
        terminated, truncated = ended & ~limit, ended & limit
        rewards = np.where(live, core.reward.mean(1), 0.0)
        infos = self._infos(live)
        obs = core.obs.copy()
        if mode == AutoresetMode.NEXT_STEP:
            self._pending = ended.copy()
        elif mode == AutoresetMode.SAME_STEP and ended.any():
            final_obs = np.array([obs[w] if ended[w] else None for w in range(self.num_envs)],
                                 dtype=object)  # fmt: skip
            core.reset_worlds(ended)  # the new episodes' infos; the ended ones' in final_info
            obs, final = core.obs.copy(), infos
            infos = {**self._infos(live), "final_obs": final_obs, "_final_obs": ended.copy(),
                     "final_info": final, "_final_info": ended.copy()}  # fmt: skip
        return obs, rewards, terminated, truncated, infos

    def result(self, w: int, *, finished: bool = False) -> RunResult:
        """World ``w``'s episode as a RunResult (``finished``: the one before the current)."""
        return self.core.result(w, finished=finished)

    def close_extras(self, **kwargs: Any) -> None:
        self.core.close()
