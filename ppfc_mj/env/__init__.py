"""Every scenario as an environment: dm_env (dm_control's API), Gymnasium and PettingZoo.

::

    from ppfc_mj.env import make, make_gym, make_parallel
    env = make("scenarios/realistic.yaml", control="thrusts", agents=[1])   # dm_env.Environment
    gym_env = make_gym("scenarios/paper.yaml", agent=1, control="acceleration")
    par_env = make_parallel("scenarios/realistic.yaml", control="collective_rates")
    vec_env = make_vec("scenarios/paper.yaml", num_envs=256, control="acceleration")  # W worlds

The drones that are not agents are flown by the scenario's own controller, under the physics,
truth, sensors, events and metrics of ``ppfc-mj run`` (:mod:`ppfc_mj.env.core`); an episode's
:class:`~ppfc_mj.sim.result.RunResult` and its outputs come from ``env.result()`` and
``env.write(out)``. Gymnasium and PettingZoo are optional (``pip install ppfc-mj[env]``).
Everything is described in ``docs/env.md``.
"""

from __future__ import annotations

from typing import Any

from ppfc_mj.env.actions import CONTROLS, InnerLoop
from ppfc_mj.env.core import TERMINATIONS, EnvCore, EnvError, EnvStep
from ppfc_mj.env.observe import OBSERVATION_KEYS
from ppfc_mj.env.reward import FormationReward

__all__ = [
    "make",
    "make_gym",
    "make_parallel",
    "make_vec",
    "make_vec_dm",
    "make_vec_parallel",
    "EnvCore",
    "EnvStep",
    "EnvError",
    "FormationReward",
    "InnerLoop",
    "CONTROLS",
    "TERMINATIONS",
    "OBSERVATION_KEYS",
]


def make(scenario: Any, **kwargs: Any) -> Any:
    """A ``dm_env.Environment`` over ``scenario`` (:class:`ppfc_mj.env.dm.FormationEnv`)."""
    from ppfc_mj.env.dm import FormationEnv

    return FormationEnv(scenario, **kwargs)


def make_gym(scenario: Any, **kwargs: Any) -> Any:
    """A ``gymnasium.Env`` for one agent (:class:`ppfc_mj.env.gym.FormationGymEnv`)."""
    from ppfc_mj.env.gym import FormationGymEnv

    return FormationGymEnv(scenario, **kwargs)


def make_parallel(scenario: Any, **kwargs: Any) -> Any:
    """A PettingZoo ``ParallelEnv`` (:class:`ppfc_mj.env.parallel.FormationParallelEnv`)."""
    from ppfc_mj.env.parallel import FormationParallelEnv

    return FormationParallelEnv(scenario, **kwargs)


def make_vec(scenario: Any, *, num_envs: int, **kwargs: Any) -> Any:
    """A Gymnasium ``VectorEnv`` of ``num_envs`` worlds of ``scenario``, stepped compiled in
    threads (:class:`ppfc_mj.env.vec_gym.FormationVectorEnv`)."""
    from ppfc_mj.env.vec_gym import FormationVectorEnv

    return FormationVectorEnv(scenario, num_envs=num_envs, **kwargs)


def make_vec_dm(scenario: Any, *, num_envs: int, **kwargs: Any) -> Any:
    """``num_envs`` worlds in dm_env's style, one ``TimeStep`` of arrays per step
    (:class:`ppfc_mj.env.vec_forms.BatchedDmEnv`; ``.world(w)``: one world's
    ``dm_env.Environment``)."""
    from ppfc_mj.env.vec_forms import BatchedDmEnv

    return BatchedDmEnv(scenario, num_envs=num_envs, **kwargs)


def make_vec_parallel(scenario: Any, *, num_envs: int, **kwargs: Any) -> Any:
    """The agent drones of ``num_envs`` worlds as one PettingZoo ``ParallelEnv``
    (:class:`ppfc_mj.env.vec_forms.BatchedParallelEnv`)."""
    from ppfc_mj.env.vec_forms import BatchedParallelEnv

    return BatchedParallelEnv(scenario, num_envs=num_envs, **kwargs)
