"""The a-priori certificate against hand-computed crossing times."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ppfc_mj import parse_scenario
from ppfc_mj.analysis.certificate import certify
from ppfc_mj.runspec import build

ROOT = Path(__file__).resolve().parents[1]


def _two_drones(decay: float | list[float] = 1.0) -> dict:
    """Two drones, both pinned (H = I), 3 m apart; rho0 = 2, rho_inf = 0.1, d = 0.25."""
    return {
        "name": "two",
        "duration": 5.0,
        "reference": {"path": {"kind": "hover", "position": [0, 0, 1]}},
        "drones": [
            {"position": [0.0, 0.0, 1.0], "offset": [0.0, 0.0, 0.0]},
            {"position": [3.0, 0.0, 1.0], "offset": [3.0, 0.0, 0.0]},
        ],
        "topology": {"pinning": [1, 1]},
        "funnel": {"rho0": 2.0, "rho_inf": 0.1, "decay": decay},
        "safety": {"distance": 0.25},
    }


def _crossing(rho_needed: float) -> float:
    """t with (2 - 0.1) exp(-t) + 0.1 = rho_needed."""
    return -math.log((rho_needed - 0.1) / 1.9)


@pytest.mark.parametrize("decay", [1.0, [1.0, 1.0, 1.0 + 1e-12]], ids=["uniform", "per-axis"])
def test_crossing_times_match_the_closed_form(decay):
    cert = certify(build(parse_scenario(_two_drones(decay))))
    # paper: 3 - 6 rho - 0.25 > 0; graph (H = I): 3 - 2 sqrt(3) rho - 0.25 > 0.
    assert not cert.paper.holds_initially and cert.paper.holds_steady
    assert cert.paper.holds_from_s == pytest.approx(_crossing(2.75 / 6), abs=2e-3)
    assert cert.graph.holds_from_s == pytest.approx(_crossing(2.75 / (2 * math.sqrt(3))), abs=2e-3)
    assert cert.graph.margin_initial_m == pytest.approx(2.75 - 2 * math.sqrt(3) * 2.0)
    assert cert.graph.margin_steady_m == pytest.approx(2.75 - 2 * math.sqrt(3) * 0.1)
    assert not cert.holds
    assert "holds only from t = 1.01 s" in cert.reason


def test_certificate_holds_when_the_funnel_is_small_enough():
    data = _two_drones()
    data["funnel"] = {"rho0": 0.5, "rho_inf": 0.1, "decay": 1.0}
    data["drones"][1]["position"] = [3.1, 0.0, 1.0]
    cert = certify(build(parse_scenario(data)))
    assert cert.holds and cert.graph.holds_from_s == 0.0
    assert cert.graph.margin_initial_m == pytest.approx(2.75 - 2 * math.sqrt(3) * 0.5)


@pytest.mark.parametrize(
    ("overrides", "caveat"),
    [
        ([], None),
        (["sensors.velocity_noise=0.01"], "sensors are noisy"),
        (["estimator.kind=ekf"], "sees an estimate (estimator.kind ekf)"),
        (["controller.on_breach=continue"], "on_breach: continue"),
        (["physics.control_rate=500"], "every 2 physics steps"),
    ],
)
def test_the_certificate_states_its_premise(overrides, caveat):
    """The bounds rest on the *true* errors staying in their funnels; the controller keeps the
    *measured* ones there at its control instants. Where a scenario weakens that, it says so."""
    from ppfc_mj import load_scenario

    spec = build(load_scenario(ROOT / "scenarios" / "paper_safe.yaml", overrides))
    premise = certify(spec).to_dict()["premise"]
    assert "true formation error" in premise[0]
    if caveat is None:
        assert len(premise) == 1
    else:
        assert len(premise) == 2 and caveat in premise[1]


def test_validate_prints_the_premise(capsys):
    from ppfc_mj.cli import main

    path = ROOT / "scenarios" / "paper_safe.yaml"
    assert main(["validate", str(path), "--set", "sensors.position_noise=0.01"]) == 0
    out = capsys.readouterr().out
    assert "premise: both bounds assume every true formation error" in out
    assert "premise: the sensors are noisy" in out


@pytest.mark.parametrize("decay", [1.0, [0.5, 1.0, 2.0]], ids=["one-rate", "three-rates"])
def test_blocked_graph_bound_matches_the_direct_formula(decay):
    """The bound made by blocks against ``|Hinv_i - Hinv_j| @ rho(t)`` formed in full, on a
    20-drone grid (a coupled topology, H != I)."""
    import numpy as np

    data = {
        "name": "grid",
        "duration": 5.0,
        "formation": {"kind": "grid", "count": 20, "spacing": 1.5, "topology": "nearest"},
        "funnel": {"rho0": 2.5, "rho_inf": 0.02, "decay": decay},
        "safety": {"distance": 0.25},
    }
    spec = build(parse_scenario(data))
    cert = certify(spec)
    n, h, fun = spec.n_drones, spec.offsets, spec.funnel
    ii, jj = np.triu_indices(n, 1)
    mix = np.abs(spec.topology.coupling_inv[ii] - spec.topology.coupling_inv[jj])

    def margin(t: float) -> np.ndarray:
        rho = fun.rho_inf if math.isinf(t) else fun.at(t).rho
        bound = np.linalg.norm(mix @ rho, axis=1)
        return np.linalg.norm(h[ii] - h[jj], axis=1) - bound - 0.25

    m0, m_inf = margin(0.0), margin(math.inf)
    g = cert.graph
    assert g.margin_initial_m == pytest.approx(m0.min(), rel=1e-12)
    assert g.margin_steady_m == pytest.approx(m_inf.min(), rel=1e-12)
    k = int(np.argmin(m0))
    assert g.worst_pair == (int(ii[k]), int(jj[k]))
    assert not g.holds_initially and g.holds_steady  # the crossing is bisected
    assert margin(g.holds_from_s).min() > 0 >= margin(g.holds_from_s - 2e-3).min()
