"""The a-priori certificate against hand-computed crossing times."""

from __future__ import annotations

import math

import pytest

from ppfc_mj import parse_scenario
from ppfc_mj.analysis.certificate import certify
from ppfc_mj.build import build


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
