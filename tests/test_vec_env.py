"""The batched environment (``ppfc_mj.env.make_vec``): every world equals ``ppfc-mj run`` of its
own sampled scenario flown alone (the PPF's commands: as a zero residual, and replayed as rotor
thrusts), Gymnasium's vector API (spaces, seeds, the three auto-reset modes, per-world
reasons), and the one-line errors."""

from __future__ import annotations

import unittest
import warnings
from pathlib import Path

import numpy as np
import pytest
from dm_env import test_utils
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.utils.passive_env_checker import check_obs
from gymnasium.vector import AutoresetMode

from ppfc_mj.api import build_checked
from ppfc_mj.env import EnvError, make_vec, make_vec_dm, make_vec_parallel
from ppfc_mj.env.batch import BatchCore, observation_width
from ppfc_mj.sim.loop import run

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.yaml"
REALISTIC = ROOT / "scenarios" / "realistic.yaml"
RATE = ["physics.control_rate=100", "logging.rate=100"]  # a 100 Hz policy on 1 kHz physics
JITTER = {"drones[2].position": {"jitter": 0.05}, "platform.mass": {"uniform": [0.9, 1.1]}}


def _positions_gap(result, scenario) -> float:
    alone = run(build_checked(scenario))
    assert alone.status == result.status
    a, b = result.series["position"], alone.series["position"]
    assert a.shape == b.shape
    return float(np.abs(a - b).max())


def test_zero_residual_worlds_equal_each_world_flown_alone():
    """Three worlds, each its own sample (seed, jittered start, mass), in two threads: a zero
    residual flies the PPF's own commands, and each world's episode equals ``ppfc-mj run`` of
    its scenario flown alone (the loop on the compiled kernel)."""
    core = BatchCore(REALISTIC, num_envs=3, residual=True, terminate_on=(), vary=JITTER,
                     overrides=["duration=0.4", *RATE], threads=2)  # fmt: skip
    masses = {core.scenario_of(int(s)).platform.mass for s in core.samples}
    assert len(masses) == 3  # the worlds really differ
    zero = np.zeros((3, 4, 4))
    while not core.ended.all():
        core.step(zero)
    assert list(core.reason) == ["time_limit"] * 3
    for w in range(3):
        gap = _positions_gap(core.result(w), core.scenario_of(int(core.samples[w])))
        assert gap <= 1e-9, (w, gap)
    core.close()


def test_replayed_rotor_commands_equal_the_run():
    """The PPF's rotor commands of ``ppfc-mj run``, replayed as actions (``thrusts``: they
    replace the controller's), give the same episode to 1e-9 m."""
    core = BatchCore(PAPER, num_envs=1, control="thrusts", terminate_on=(),
                     overrides=["duration=0.5", *RATE])  # fmt: skip
    scenario = core.scenario_of(0)
    commands = run(build_checked(scenario)).series["rotor_command"]  # one row per control step
    j = 0
    while not core.ended[0]:
        core.step(commands[j][None])
        j += 1
    assert j == 50
    assert _positions_gap(core.result(0), scenario) <= 1e-9
    core.close()


def test_gymnasium_vector_api_and_next_step_autoreset():
    env = make_vec(PAPER, num_envs=2, control="acceleration", terminate_on=(),
                   overrides=["duration=0.05", *RATE])  # fmt: skip
    assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert env.single_observation_space.shape == (4, observation_width())
    assert env.observation_space.shape == (2, 4, observation_width())
    assert env.action_space.shape == (2, 4, 3)
    obs, info = env.reset(seed=3)
    with warnings.catch_warnings():  # Gymnasium's checker warns: here a warning fails
        warnings.simplefilter("error")
        for w in range(2):
            check_obs(obs[w], env.single_observation_space, "reset")
    first = obs.copy()
    hover = np.zeros((2, 4, 3))
    seen = []
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(hover)
        assert obs in env.observation_space and reward.shape == (2,)
        assert terminated.dtype == bool and truncated.dtype == bool
        seen.append((obs.copy(), reward.copy()))
    assert truncated.all() and not terminated.any()
    assert list(info["reason"]) == ["time_limit", "time_limit"] and info["_reason"].all()
    obs, reward, terminated, truncated, info = env.step(hover)  # the auto-reset step
    assert (reward == 0).all() and not (terminated | truncated).any()
    assert list(info["sample"]) == [2, 3]  # episode 1 of both worlds
    assert (info["time"] == 0).all()  # a new episode's first observation (no noise here:
    assert data_equivalence(obs, first, exact=True)  # the same start as the first episode's)
    env2 = make_vec(PAPER, num_envs=2, control="acceleration", terminate_on=(),
                    overrides=["duration=0.05", *RATE])  # fmt: skip
    obs2, _ = env2.reset(seed=3)
    assert data_equivalence(obs2, first, exact=True)  # a seed fixes the episodes
    for o, r in seen:
        obs2, reward2, *_ = env2.step(hover)
        assert data_equivalence((obs2, reward2), (o, r), exact=True)
    env.close()
    env2.close()


def test_same_step_and_disabled_autoreset():
    kw = dict(num_envs=2, terminate_on=(), residual=True, overrides=["duration=0.03", *RATE])
    env = make_vec(PAPER, autoreset_mode="same_step", **kw)
    env.reset(seed=0)
    for _ in range(2):
        env.step(np.zeros((2, 4, 4)))
    obs, reward, terminated, truncated, info = env.step(np.zeros((2, 4, 4)))
    assert truncated.all() and info["_final_obs"].all()
    assert list(info["final_info"]["reason"]) == ["time_limit"] * 2
    assert list(info["sample"]) == [2, 3] and not data_equivalence(obs, info["final_obs"][0])
    env.close()
    env = make_vec(PAPER, autoreset_mode="disabled", **kw)
    env.reset(seed=0)
    for _ in range(3):
        *_, truncated, info = env.step(np.zeros((2, 4, 4)))
    _, reward, _, truncated, _ = env.step(np.zeros((2, 4, 4)))
    assert (reward == 0).all() and not truncated.any()  # ended worlds are not stepped
    env.reset(options={"reset_mask": np.array([True, False])})
    assert list(env.core.reason) == ["", "time_limit"]
    env.close()


def test_errors_are_one_line():
    with pytest.raises(EnvError, match="num_envs"):
        BatchCore(PAPER, num_envs=0)
    with pytest.raises(EnvError, match="residual"):
        BatchCore(PAPER, num_envs=1, control="acceleration", residual=True)
    with pytest.raises(EnvError, match="vary.platform.mass"):
        BatchCore(PAPER, num_envs=1, vary={"platform.mass": {"uniform": [1, 2], "normal": [1, 0]}})
    with pytest.raises(EnvError, match="autoreset_mode"):
        make_vec(PAPER, num_envs=1, autoreset_mode="sometimes")


class TestBatchedDmEnvPerWorld(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's own suite on world 1 of a batch of two (thrust residuals on the PPF)."""

    def make_object_under_test(self):
        self.batch = make_vec_dm(REALISTIC, num_envs=2, residual=True,
                                 overrides=["duration=0.2", *RATE])  # fmt: skip
        return self.batch.world(1)

    def make_action_sequence(self):
        for _ in range(30):
            yield np.zeros((4, 4))


def test_batched_dm_form_restarts_ended_worlds():
    env = make_vec_dm(PAPER, num_envs=2, residual=True, terminate_on=(),
                      overrides=["duration=0.02", *RATE])  # fmt: skip
    first = env.reset()
    assert (first.step_type == 0).all() and first.observation.shape == (2, 4, observation_width())
    kinds = [env.step(np.zeros((2, 4, 4))).step_type.tolist() for _ in range(3)]
    assert kinds == [[1, 1], [2, 2], [0, 0]]  # MID, LAST (truncated), FIRST again
    env.close()


def test_pettingzoo_parallel_api_test():
    from pettingzoo.test import parallel_api_test

    env = make_vec_parallel(PAPER, num_envs=2, control="acceleration",
                            overrides=["duration=0.05", *RATE])  # fmt: skip
    assert len(env.possible_agents) == 8 and env.possible_agents[5] == "w1_drone1"
    parallel_api_test(env, num_cycles=10)
    env.close()


def test_the_compiled_acceleration_law_is_the_numpy_law():
    """``acceleration`` actions: the batched worlds' compiled inner loops give the numpy action
    law's wrench (the same laws called on scalars) on random states and clipped actions of
    three worlds with sampled masses, to rounding (numpy's vectorized and the scalar
    transcendentals may differ in the last bit)."""
    from types import SimpleNamespace

    env = make_vec(REALISTIC, num_envs=3, control="acceleration", terminate_on=(),
                   overrides=["duration=0.1"], vary=JITTER, threads=1)  # fmt: skip
    env.reset(seed=3)
    core = env.core
    rng = np.random.default_rng(11)
    rows = len(core.law.mass)
    s = rng.normal(size=(rows, core.sensed.shape[2]))
    s[:, 6:9] *= 0.6  # angles well inside the tilt floor
    act = core.law.clip(5.0 * rng.normal(size=(rows, 3)))
    meas = SimpleNamespace(euler=s[:, 6:9], euler_rate=s[:, 9:12])
    ref = core.law.wrench(act, meas, SimpleNamespace(yaw=s[:, 21], yaw_rate=s[:, 22]))
    got = core._wrench(act, s)
    assert np.abs(ref).max() > 1.0
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)
    env.close()
