"""``ppfc-mj claims``: the table of the paper's claims, run on shortened durations so it cannot rot.

One shortened run of the whole command (``--quick --duration 1``: every scenario 1 s, the scale
timing at 4 and 16 drones, one repeat) is shared by the tests; values are checked against direct
measurements of the same runs, and no verdict may be claimed from a shortened run.
"""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ppfc_mj.claims.measure import observer_estimate
from ppfc_mj.claims.rows import (
    CLAIM_IDS,
    NOT_MEASURABLE,
    NOT_REPRODUCED,
    REPRODUCED,
    SHORTENED,
)
from ppfc_mj.cli import main

ROOT = Path(__file__).resolve().parents[1]
DURATION = 1.0
VERDICTS = {REPRODUCED, NOT_REPRODUCED, NOT_MEASURABLE, SHORTENED}


@pytest.fixture(scope="module")
def claims_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("claims") / "out"
    code = main(["claims", "--quick", "--duration", str(DURATION), "--out", str(out)])
    assert code == 0
    return out


@pytest.fixture(scope="module")
def report(claims_dir: Path) -> dict:
    return json.loads((claims_dir / "claims.json").read_text())


def test_writes_both_files_with_every_claim(claims_dir: Path, report: dict) -> None:
    assert [r["id"] for r in report["rows"]] == list(CLAIM_IDS) == report["claims"]
    md = (claims_dir / "claims.md").read_text()
    assert md.count("\n| ") == len(CLAIM_IDS) + 1  # the header and one line per claim
    for row in report["rows"]:
        assert row["verdict"] in VERDICTS, row
        for key in ("claim", "section", "paper", "measured", "method", "why"):
            assert isinstance(row[key], str) and row[key], (row["id"], key)
        assert f"**{row['verdict']}**" in md


def test_a_shortened_run_claims_no_verdict(report: dict) -> None:
    assert report["shortened"] and report["duration_s"] == DURATION
    for row in report["rows"]:
        if row["shortened"]:  # measured on a run: values only
            assert row["verdict"] == SHORTENED, row["id"]
        else:  # read from the scenario alone (no run): its verdict stands
            assert row["id"] in ("setting_as_given", "safety_condition")
    assert sum(r["shortened"] for r in report["rows"]) == len(CLAIM_IDS) - 2


def test_refuses_to_overwrite_an_earlier_result(claims_dir: Path, capsys) -> None:
    before = (claims_dir / "claims.json").read_text()
    assert main(["claims", "--quick", "--duration", "0.1", "--out", str(claims_dir)]) == 2
    assert "--force" in capsys.readouterr().err
    assert (claims_dir / "claims.json").read_text() == before


def test_values_match_direct_measurements(report: dict, scenario_run) -> None:
    rows = {r["id"]: r for r in report["rows"]}
    direct = scenario_run(ROOT / "scenarios" / "paper.yaml", duration=DURATION)
    s = direct.summary
    t3 = rows["table3_min_distance"]["values"]
    assert t3["min_distance_m"] == pytest.approx(s["min_distance_m"], abs=1e-12)
    assert t3["pair"] == s["min_distance_pair"]
    assert rows["table3_thrust"]["values"]["mean_thrust_n"] == pytest.approx(s["mean_thrust_n"])
    k = int(np.flatnonzero((direct.pairs[:, 0] == 1) & (direct.pairs[:, 1] == 2))[0])
    assert rows["follower12_above_04"]["values"]["distance_m"] == pytest.approx(
        float(direct.min_distance[k]), abs=1e-12
    )
    assert rows["safety_condition"]["verdict"] == NOT_REPRODUCED  # 0.25 < 0.4 - 1.2 never holds
    assert "rho0" in rows["setting_as_given"]["values"]["rejected"]


def test_observer_measurement_prefers_the_composite_truth() -> None:
    t = np.linspace(0.0, 5.0, 501)
    truth = 0.1 * np.sin(t)[:, None, None] * np.ones((1, 2, 3))
    est = truth + 0.5 * np.exp(-5 * t)[:, None, None]  # a decaying estimation error
    series = {"d_hat_position": est, "d_true_position": truth + 1.0}
    run = SimpleNamespace(t=t, series=series)
    external = observer_estimate(run, "position")  # type: ignore[arg-type]
    assert external["truth"] == "d_true_position" and external["settle_s"] is None
    series["d_composite_position"] = truth
    composite = observer_estimate(run, "position")  # type: ignore[arg-type]
    assert composite["truth"] == "d_composite_position"
    # |err| = 0.5 exp(-5 t) <= 0.05 * 0.1 from t = ln(100) / 5 = 0.92 s on
    assert composite["settle_s"] == pytest.approx(np.log(100) / 5, abs=0.011)
    # ... against the disturbance's amplitude from 3 s on (the band's scale)
    scale = 0.1 * np.abs(np.sin(t[t >= 3.0])).max()
    assert composite["scale"] == pytest.approx(scale, rel=1e-12)
    assert composite["error_after_fraction"] == pytest.approx(0.5 * np.exp(-15) / scale, rel=1e-6)
