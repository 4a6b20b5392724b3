"""Named airframes (``platform.preset``) and what the controller believes (``controller.model``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ppfc_mj import ScenarioError, load_scenario, simulate
from ppfc_mj.runspec import build
from ppfc_mj.scenario.load import effective_yaml
from ppfc_mj.world.platform import CRAZYFLIE2_PLATFORM, PRESETS, REALISTIC_PLATFORM

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
PAPER_SAFE = SCENARIOS / "paper_safe.yaml"


def _platforms(*overrides: str):
    return build(load_scenario(PAPER_SAFE, list(overrides))).platforms


def test_a_preset_fills_every_key_the_file_leaves_out():
    (p, *_) = _platforms("platform={preset: crazyflie2}")
    assert p == CRAZYFLIE2_PLATFORM
    (q, *_) = _platforms("platform={preset: quad_1kg}")
    assert q == REALISTIC_PLATFORM


def test_explicit_keys_override_the_preset_and_drones_override_both():
    platforms = _platforms(
        "platform={preset: crazyflie2, mass: 0.03}", "drones[2].platform.thrust_max=0.2"
    )
    assert [p.mass for p in platforms] == [0.03] * 4
    assert platforms[0].inertia == CRAZYFLIE2_PLATFORM.inertia
    assert [p.thrust_max for p in platforms] == [CRAZYFLIE2_PLATFORM.thrust_max] * 2 + [0.2] + [
        CRAZYFLIE2_PLATFORM.thrust_max
    ]


def test_crazyflie_values_follow_their_sources():
    """cf2x.urdf: kf = 3.16e-10, km = 7.94e-12, thrust-to-weight 2.25 (docs/platforms.md)."""
    p = PRESETS["crazyflie2"]
    assert p.yaw_coefficient == pytest.approx(7.94e-12 / 3.16e-10)
    assert 4 * p.thrust_max == pytest.approx(2.25 * p.mass * 9.81)
    assert p.collision_radius == pytest.approx(0.0397 + 0.0231)


def test_an_unknown_preset_names_the_valid_ones():
    with pytest.raises(ScenarioError) as err:
        load_scenario(PAPER_SAFE, ["platform.preset=crazyflie"])
    msg = str(err.value)
    assert "platform.preset" in msg and "crazyflie2" in msg and "quad_1kg" in msg


def test_the_default_is_the_paper_airframe_and_changes_nothing():
    plain = build(load_scenario(PAPER_SAFE)).platforms
    named = _platforms("platform.preset=paper")
    assert plain == named == (PRESETS["paper"],) * 4


def test_controller_model_is_what_the_controller_believes_not_the_plant():
    spec = build(load_scenario(PAPER_SAFE, ["controller.model={mass: 0.8, inertia: [1, 1, 2]}"]))
    assert np.array_equal(spec.controller_context.mass, np.full(4, 0.8))
    assert np.array_equal(spec.controller_context.inertia, np.tile([1.0, 1.0, 2.0], (4, 1)))
    assert np.array_equal(spec.mass, np.ones(4))  # the truth is untouched
    default = build(load_scenario(PAPER_SAFE))
    assert np.array_equal(default.controller_context.mass, default.mass)
    assert np.array_equal(default.controller_context.inertia, default.inertia)


@pytest.mark.parametrize("bad", ["controller.model.mass=0", "controller.model.inertia=[1, -1, 2]"])
def test_a_meaningless_believed_model_is_refused(bad):
    with pytest.raises(ScenarioError, match=r"controller\.model\."):
        load_scenario(PAPER_SAFE, [bad])


def test_a_believed_mass_changes_the_run_and_the_summary_says_so():
    short = ["duration=3"]
    plain = simulate(load_scenario(PAPER_SAFE, short), progress=False)
    wrong = simulate(load_scenario(PAPER_SAFE, [*short, "controller.model.mass=0.8"]),
                     progress=False)  # fmt: skip
    assert wrong.status == "completed"
    assert not np.array_equal(plain.position, wrong.position)
    assert plain.summary["controller_model"] is None
    assert wrong.summary["controller_model"] == "mass 0.8 kg believed, 1.0 kg true"
    caveats = wrong.summary["a_priori_certificate"]["premise"]
    assert any("mass 0.8 kg believed" in c for c in caveats)
    # The position observers take the missing thrust for a disturbance: about
    # g (1 - m / m_hat) = -2.45 m/s^2 on z, besides the paper's 0.1 sin t.
    gap = wrong.series["d_hat_position"][-1, :, 2] - plain.series["d_hat_position"][-1, :, 2]
    assert np.allclose(gap, 9.8 * (1 - 1 / 0.8), atol=0.1)


def test_a_preset_round_trips_through_the_effective_scenario(tmp_path):
    s = load_scenario(PAPER_SAFE, ["platform.preset=crazyflie2", "platform.mass=0.03"])
    path = tmp_path / "scenario.yaml"
    path.write_text(effective_yaml(s))
    again = load_scenario(path)
    assert again.platform.preset == "crazyflie2"
    assert build(again).platforms == build(s).platforms
