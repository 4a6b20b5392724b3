"""The testbed as an environment (``ppfc_mj.env``): the three ecosystems' own conformance suites
(dm_env's ``EnvironmentTestMixin``, Gymnasium's ``check_env``, PettingZoo's
``parallel_api_test``), the equivalence with ``ppfc-mj run`` when the policy flies the PPF
controller's own commands, the episode ends, the outputs and the one-line errors."""

from __future__ import annotations

import json
import unittest
import warnings
from pathlib import Path

import numpy as np
import pytest
from dm_env import test_utils

import ppfc_mj
from ppfc_mj.control.base import controller_class
from ppfc_mj.env import EnvError, make, make_gym, make_parallel

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.yaml"
REALISTIC = ROOT / "scenarios" / "realistic.yaml"  # rotors within [0, 6] N: bounded actions
SHORT = ["duration=0.05"]  # 50 control steps
HOVER = 9.8 / 4  # N per rotor of realistic.yaml's 1 kg drone


class TestDmEnvConformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's own suite on two agents of a limited platform (rotor thrusts)."""

    def make_object_under_test(self):
        return make(REALISTIC, agents=[1, 2], overrides=SHORT)

    def make_action_sequence(self):  # long enough to reach the end of the episode
        for _ in range(60):
            yield np.full((2, 4), HOVER)


class TestDmEnvConformanceOneAgent(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """... and on one agent (no agent axis) commanding collective thrust and body rates."""

    def make_object_under_test(self):
        return make(REALISTIC, agents=3, control="collective_rates", overrides=SHORT)

    def make_action_sequence(self):
        for _ in range(60):
            yield np.array([9.8, 0.0, 0.0, 0.5])


def test_gymnasium_check_env():
    from gymnasium.utils.env_checker import check_env

    for control in ("thrusts", "acceleration"):
        env = make_gym(REALISTIC, agent=1, control=control, overrides=SHORT)
        with warnings.catch_warnings():  # unbounded observations, unnormalized actions: honest
            warnings.simplefilter("ignore")
            check_env(env.unwrapped)


def test_pettingzoo_parallel_api_test():
    from pettingzoo.test import parallel_api_test

    env = make_parallel(REALISTIC, control="acceleration", overrides=SHORT)
    parallel_api_test(env, num_cycles=100)
    assert env.possible_agents == ["drone0", "drone1", "drone2", "drone3"] and env.agents == []


def _fly_ppf(env, ppf, mixer):
    """Run an episode with the policy = the PPF controller's rotor thrusts on the env's own
    measurements (the policy's controller is a separate instance, committed with the wrench
    the rotors produced, as the closed loop commits the scenario's)."""
    core = env.core
    step, previous = env.reset(), None
    while not step.last():
        if previous is not None:
            ppf.commit(core.applied_wrench, previous)
        previous = core.measurement
        step = env.step(mixer.wrench_to_thrusts(ppf.compute(core.time, previous, core.desired)))
    return env.result()


def test_the_ppf_commands_as_a_policy_reproduce_ppfc_mj_run():
    """agents='all', control='thrusts', a policy returning the PPF controller's commands: the
    summary equals ``simulate`` on the numpy backend in every key but the wall time (and the
    env's own key), and every logged series is bitwise equal but ``wrench``, which the env
    logs as ``M F`` of the commanded thrusts (the run: the PPF's wrench before the mixer;
    equal to 1e-12 relative)."""
    overrides = ["duration=1.0"]
    env = make(PAPER, control="thrusts", agents="all", terminate_on="scenario",
               overrides=overrides)  # fmt: skip
    spec = env.core.spec
    ppf = controller_class(spec.controller_kind)(spec.controller_context, spec.controller_params)
    got = _fly_ppf(env, ppf, env.core.parts.mixer.mixer)
    want = ppfc_mj.simulate(
        ppfc_mj.load_scenario(PAPER, [*overrides, "controller.backend=numpy"]), progress=False
    )
    skip = {"wall_time_s", "env"}
    assert {k: v for k, v in got.summary.items() if k not in skip} == {
        k: v for k, v in want.summary.items() if k not in skip
    }
    assert got.summary["status"] == "completed" and got.steps == want.steps == 1000
    assert got.events == want.events  # the paper's leader and follower 1 touch at 0.6 s in both
    assert got.summary["collisions"] == 1
    assert set(got.series) == set(want.series)
    for name, value in want.series.items():
        if name == "wrench":
            np.testing.assert_allclose(got.series[name], value, rtol=1e-12, atol=1e-12 * 7e4)
        else:
            np.testing.assert_array_equal(got.series[name], value, err_msg=name)


def test_episodes_end_on_a_breach_divergence_and_contact():
    # A drone with its rotors off falls out of its funnel: terminated, reason breach.
    env = make(REALISTIC, agents=1, overrides=["duration=2"])
    step = env.reset()
    while not step.last():
        step = env.step(np.zeros(4))
    assert env.reason == "breach" and step.discount == 0.0
    assert "drone1" in env.detail and env.result().status == "stopped_on_breach"
    # A non-finite command: the loop's own divergence.
    step = env.step(np.full(4, HOVER))  # step() after LAST begins a new episode
    assert step.first()
    env.step(np.full(4, HOVER))
    step = env.step(np.full(4, np.nan))
    assert step.last() and env.reason == "divergence" and env.result().status == "diverged"
    # Two drones steered at each other touch: terminated, reason contact (gym's info).
    gym_env = make_gym(PAPER, agent=1, control="acceleration", terminate_on=["contact"],
                       overrides=["duration=2"])  # fmt: skip
    obs, info = gym_env.reset()
    done = False
    while not done:
        obs, reward, terminated, truncated, info = gym_env.step(40.0 * obs["nearest_relative"])
        done = terminated or truncated
    assert terminated and info["reason"] == "contact" and info["status"] == "stopped_on_contact"
    assert gym_env.result().summary["collisions"] == 1 and reward < -1.0


def test_the_time_limit_truncates_and_the_outputs_are_written(tmp_path):
    env = make_gym(REALISTIC, agent=2, control="collective_rates", overrides=["duration=0.1"])
    obs, info = env.reset()
    assert obs["time"][0] == 0.0 and info["reason"] == ""
    assert obs["neighbour_mask"].sum() >= 1 and np.isfinite(obs["nearest_distance"][0])
    truncated = False
    steps = 0
    while not truncated:
        obs, reward, terminated, truncated, info = env.step(np.array([9.8, 0.0, 0.0, 0.0]))
        assert not terminated
        steps += 1
    assert steps == 100 and info["reason"] == "time_limit" and obs["time"][0] == pytest.approx(0.1)
    written = env.write(tmp_path / "episode")
    assert [p.name for p in written] == ["summary.json", "recording.rrd"]
    summary = json.loads(written[0].read_text())
    assert summary["status"] == "completed" and summary["steps"] == 100
    assert summary["env"] == {"control": "collective_rates", "agents": [2],
                              "terminate_on": ["contact", "breach"], "episode": 1,
                              "reason": "time_limit"}  # fmt: skip
    assert written[1].stat().st_size > 0
    with pytest.raises(ppfc_mj.PpfcError, match="already holds an earlier run"):
        env.write(tmp_path / "episode")


def test_one_line_errors():
    with pytest.raises(EnvError, match=r"agents \[7\]: need distinct drone indices in 0..3"):
        make(REALISTIC, agents=[7], overrides=SHORT)
    with pytest.raises(EnvError, match="terminate_on: unknown"):
        make(REALISTIC, terminate_on=["landing"], overrides=SHORT)
    with pytest.raises(ValueError, match="control must be one of thrusts"):
        make(REALISTIC, control="torques", overrides=SHORT)
    env = make(REALISTIC, agents=[0, 1], overrides=SHORT)
    env.reset()
    with pytest.raises(ValueError, match=r"needs 8 values \(F1 \(N\)"):
        env.step(np.zeros(3))
    env.step(np.zeros(8))  # (A * width,) flat is fine too


def test_the_pd_policy_example_writes_its_recording(tmp_path, capsys, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "examples"))
    from pd_policy_gym import main

    out = tmp_path / "pd"
    assert main(["--duration", "0.5", "--out", str(out)]) == 0
    assert (out / "summary.json").exists() and (out / "recording.rrd").exists()
    printed = capsys.readouterr().out
    assert "500 steps, 0.50 s: episode ended by time_limit" in printed
    assert "funnel breaches 0, collisions 0" in printed
