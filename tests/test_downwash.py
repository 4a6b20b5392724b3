"""Downwash (``truth.downwash``): the force on a drone below others against the model's formula
(momentum theory and a Gaussian round jet, ``ppfc_mj.world.effects.downwash``), zero where no
wake reaches, off by default, in the truth force the observers estimate, and the same on both
rotor routes. Both backends (numba vs numpy) agree in ``tests/test_fast_paths.py``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from ppfc_mj import ScenarioError, load_scenario, parse_scenario, simulate
from ppfc_mj.scenario.load import effective_yaml
from ppfc_mj.world.effects import Truth, build_effects
from ppfc_mj.world.effects.downwash import Downwash, downwash_force
from ppfc_mj.world.plant import Plant
from ppfc_mj.world.platform import PAPER_PLATFORM, Platform
from ppfc_mj.world.scene import build_scene
from ppfc_mj.world.state import InitialState

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
SPREAD = 0.113
NO_TRUTH = {"linear_drag": 0.0, "angular_drag": 0.0, "force": (), "torque": ()}
STACKED = ("truth.downwash=true", "drones[1].offset=[-0.1, 0, -0.5]")  # under the leader


def wake(thrust: float, dz: float, d: float, reach: float, rotor_radius: float) -> float:
    """The documented formula, written out: ``T min(1, 2 A / (pi b^2)) exp(-2 d^2 / b^2)``."""
    if dz <= 0 or thrust <= 0:
        return 0.0
    b = reach + SPREAD * dz
    area = 4 * math.pi * rotor_radius**2
    return thrust * min(1.0, 2 * area / (math.pi * b * b)) * math.exp(-2 * d * d / (b * b))


def test_a_paper_drone_a_metre_below_another_carries_a_ninth_of_its_weight():
    """By hand: b = 0.125 + 0.113 = 0.238 m, A = 4 pi 0.025^2 = 7.854e-3 m^2, share
    2 A / (pi b^2) = 0.08827, so 9.8 N above push 0.865 N down."""
    push = downwash_force(9.8, 1.0, 0.0, 0.125, 4 * math.pi * 0.025**2, SPREAD)
    assert push == pytest.approx(0.8650, abs=1e-4)
    # Capped at the whole wake: a large rotor area right under a small drone takes all of it.
    assert downwash_force(2.0, 0.01, 0.0, 0.05, 0.06, SPREAD) == 2.0
    assert downwash_force(2.0, -0.5, 0.0, 0.05, 0.06, SPREAD) == 0.0  # above: nothing


@pytest.mark.parametrize("route", ["actuators", "wrench"])
def test_the_plant_applies_the_formula_to_drones_stacked_at_known_offsets(route):
    """Four drones of three sizes: one on top, one 0.5 m below and 0.1 m aside, one 1 m below
    the first (in both wakes), one 20 m away. The plant's force (``Plant.world`` and the truth
    force on z) is the formula's sum over the drones above, with the rotor forces of the last
    step; nothing for the top drone and the far one; a negative total thrust drives no wake."""
    big = Platform(arm_length=0.15, rotor_radius=0.04)
    small = Platform(arm_length=0.08, rotor_radius=0.02)
    platforms = [big, PAPER_PLATFORM, small, PAPER_PLATFORM]
    where = [(0.0, 0.0, 3.0), (0.1, 0.0, 2.5), (0.3, 0.2, 2.0), (20.0, 0.0, 1.0)]
    scene = build_scene(platforms, [InitialState(position=p) for p in where], rotor_route=route)
    truth = Truth(build_effects(NO_TRUTH, scene.mass, scene.inertia), 4)
    plant = Plant(scene, truth, Downwash.of(SPREAD, platforms))
    rotors = np.array([[2.0, 2.5, 3.0, 2.5], [1.0, 1.5, 1.0, 1.5], [1.0] * 4, [2.0] * 4])
    for top in (1.0, -1.0):  # the top drone's rotors pushing down, then (ideal rotors) up
        plant.set_thrusts(rotors * np.array([[top], [1], [1], [1]]))
        plant.apply_truth(plant.time)
        plant.step()  # the rotor forces of this step are those the wakes carry
        plant.apply_truth(plant.time)
        pos, thrust = plant.state.position, plant.rotor_thrusts().sum(axis=1)
        expected = [
            sum(wake(thrust[j], pos[j, 2] - pos[i, 2], math.dist(pos[i, :2], pos[j, :2]),
                     platforms[j].arm_length + platforms[j].rotor_radius,
                     platforms[i].rotor_radius) for j in range(4) if j != i)
            for i in range(4)
        ]  # fmt: skip
        push = plant.world["downwash"][:, 0]
        np.testing.assert_allclose(push, expected, rtol=1e-12, atol=0)
        np.testing.assert_array_equal(plant.force_world[:, 2], -push)
        np.testing.assert_array_equal(plant.force_world[:, :2], 0.0)
        assert push[0] == 0.0 and push[3] == 0.0  # on top; 20 m away
        assert push[2] > 0.0
        if top > 0:
            # at the nominal offsets (the drones have moved by a step since: ~1e-5 m)
            assert push[1] == pytest.approx(wake(10.0, 0.5, 0.1, 0.19, 0.025), rel=1e-4)
            assert push[1] > 0.3  # 10 N, half a metre above: a large share
        else:
            assert push[1] == 0.0  # the drone above pushes up: no downward wake


def test_downwash_is_off_by_default_and_adds_nothing_where_no_wake_reaches():
    """Off: no model, no series. On, with two drones 10 m apart at the same height, every wake
    misses (``exp(-2 d^2 / b^2)`` underflows to 0): the run is the same to the last bit."""
    assert load_scenario(SCENARIOS / "paper_safe.yaml").truth.downwash is None
    data = {
        "name": "apart", "duration": 0.5,
        "reference": {"path": {"kind": "hover", "position": [0, 0, 1]}},
        "drones": [{"position": [0, 0, 1]}, {"position": [-10, 0, 1], "offset": [-10, 0, 0]}],
        "topology": {"pinning": [1, 1]},
    }  # fmt: skip
    for backend in ("numpy", "numba"):
        data["controller"] = {"backend": backend}
        off = simulate(parse_scenario(data), progress=False)
        on = simulate(parse_scenario({**data, "truth": {"downwash": True}}), progress=False)
        assert off.spec.downwash is None and off.spec.world_series == ()
        assert "downwash" not in off.series and on.spec.world_series == ("downwash",)
        assert on.downwash.shape == (len(on.t), 2, 1) and np.all(on.downwash == 0.0)
        for name, a in off.series.items():
            np.testing.assert_array_equal(on.series[name], a, err_msg=name)


def test_the_switch_and_the_block():
    def truth(value):
        one = {"name": "x", "drones": [{"position": [0, 0, 0]}], "topology": {"pinning": [1]}}
        return parse_scenario({**one, "truth": {"downwash": value}}).truth

    assert truth(False).downwash is None
    assert truth(True).downwash.spread == SPREAD
    assert truth({}).downwash.spread == SPREAD
    assert truth({"spread": 0.2}).downwash.spread == 0.2
    on = load_scenario(SCENARIOS / "paper_safe.yaml", ["truth.downwash=true"])
    written = yaml.safe_load(effective_yaml(on))["truth"]["downwash"]
    assert written == {"spread": SPREAD}  # the parameters spelt out in DIR/scenario.yaml
    for bad, words in ((3, "must be true, false or a mapping"),
                       ({"spred": 0.2}, "did you mean 'spread'"),
                       ({"spread": 0}, "greater than 0")):  # fmt: skip
        with pytest.raises(ScenarioError, match="truth.downwash") as info:
            truth(bad)
        assert words in str(info.value) and "\n" not in str(info.value)


def test_in_flight_the_wake_is_part_of_the_truth_force_on_both_rotor_routes():
    """Follower 1 flies 0.5 m below the leader: its logged ``downwash`` is large, and
    ``d_true_position`` (what the observer estimates) is exactly drag, disturbance and the
    downwash over the mass. The wrench route's rotor forces give the same wake (1e-6)."""
    runs = {
        route: simulate(load_scenario(SCENARIOS / "paper_safe.yaml",
                                      ["duration=3", f"physics.rotor_route={route}", *STACKED]),
                        progress=False)
        for route in ("actuators", "wrench")
    }  # fmt: skip
    r = runs["actuators"]
    assert r.status == "completed"
    late = r.t >= 2.0
    push = r.downwash[..., 0]
    assert push[late, 1].min() > 0.5  # N: follower 1, under the leader's 9.8 N
    assert push[late][:, [0, 2, 3]].max() < 1e-3  # the others are not under anyone
    m, vz = r.spec.mass, r.velocity[..., 2]
    truth_z = -0.01 * m * vz + 0.1 * np.sin(r.t)[:, None] - push
    np.testing.assert_allclose(r.d_true_position[..., 2], truth_z / m, rtol=0, atol=1e-12)
    w = runs["wrench"]
    np.testing.assert_allclose(w.downwash, r.downwash, rtol=0, atol=1e-6 * push.max())
