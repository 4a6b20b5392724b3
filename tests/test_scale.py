"""Scale: the all-pairs minimum from the neighbour search against brute force at every physics
step, the run's memory and time estimate, and what an internal error leaves behind."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ppfc_mj
from ppfc_mj.analysis.metrics import summarize
from ppfc_mj.api import build_checked
from ppfc_mj.sim.loop import run
from ppfc_mj.sim.neighbours import uses_grid

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


class BruteForce:
    """Every pair's distance at every physics step (the probe of ``sim.loop.run``): each
    drone's minimum, its partner and the time, by the simulator's time rule."""

    def __init__(self, n: int, dt: float) -> None:
        self.ii, self.jj = np.triu_indices(n, 1)
        self.best, self.who, self.when = np.full(n, np.inf), np.full(n, -1), np.zeros(n)
        self.dt = dt

    def __call__(self, k: int, data) -> None:
        pos = data.qpos.reshape(-1, 7)[:, :3]
        e = pos[self.ii] - pos[self.jj]
        d = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1] + e[:, 2] * e[:, 2])
        n = len(self.best)
        full = np.full((n, n), np.inf)
        full[self.ii, self.jj] = full[self.jj, self.ii] = d
        partner = np.argmin(full, axis=1)  # ties: the lower index
        near = full[np.arange(n), partner]
        t = 0.0 if k == 0 else (k - 1) * self.dt + self.dt
        closer = near < self.best
        self.best[closer], self.who[closer], self.when[closer] = near[closer], partner[closer], t


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_the_minimum_distance_is_the_brute_force_minimum_over_every_step(backend):
    """64 drones started off their slots (jitter), so neighbours come and go: the cell-list
    search (numba) and the blocks (numpy) find exactly what every pair at every step gives."""
    scenario = ppfc_mj.load_scenario(
        SCENARIOS / "grid_64.yaml",
        ["formation.jitter=0.3", "duration=0.4", f"controller.backend={backend}"],
    )
    spec = build_checked(scenario)
    assert uses_grid(spec.n_drones)
    brute = BruteForce(spec.n_drones, spec.timing.dt)
    result = run(spec, on_step=brute)
    assert result.status == "completed"
    np.testing.assert_array_equal(result.drone_min_distance, brute.best)
    np.testing.assert_array_equal(result.drone_min_partner, brute.who)
    np.testing.assert_array_equal(result.drone_min_time, brute.when)
    s = summarize(result)
    i = int(np.argmin(brute.best))
    j = int(brute.who[i])
    assert s["min_distance_m"] == brute.best.min()
    assert s["min_distance_pair"] == [min(i, j), max(i, j)]
    assert s["min_distance_time_s"] == brute.when[i]
    assert result.neighbour_cutoff_m < np.inf and s["neighbour_cutoff_m"] == pytest.approx(
        result.neighbour_cutoff_m
    )
    # Each drone's nearest neighbour at the log rate, from every pair of the logged positions.
    pos = result.position
    every = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1)
    every += np.diag(np.full(spec.n_drones, np.inf))
    np.testing.assert_allclose(result.nearest, every.min(axis=2), rtol=0, atol=1e-12)
    assert np.array_equal(result.nearest_partner, every.argmin(axis=2))


# --- the estimate, and runs that would not fit ------------------------------------------------


def test_the_estimate_grows_like_the_drones_and_the_rows():
    """Result size = rows x drones x values per drone; no term in drones squared."""
    from ppfc_mj.sim.budget import estimate

    def spec(count: int, duration: float, rate: float = 100.0):
        return build_checked(
            ppfc_mj.load_scenario(
                SCENARIOS / "grid_64.yaml",
                [f"formation.count={count}", f"duration={duration}", f"logging.rate={rate}"],
            )
        )

    a, b = estimate(spec(64, 10)), estimate(spec(128, 10))
    assert b.log_bytes == 2 * a.log_bytes
    assert a.log_bytes == a.rows * a.row_bytes == 1001 * 64 * 8 * len_row_values()
    c = estimate(spec(64, 20))
    assert c.rows == 2001 and c.log_bytes == 2001 * a.row_bytes
    assert estimate(spec(64, 10, 50)).rows == 501
    for e in (a, b, c):  # memory: a base, a part per drone, the results with their copies
        assert e.peak_bytes > e.log_bytes
    assert (b.peak_bytes - a.peak_bytes) < 1.5 * (a.peak_bytes - estimate(spec(1, 10)).peak_bytes)
    assert estimate(spec(64, 10), recording=False).peak_bytes < a.peak_bytes
    assert estimate(spec(64, 10), recording=False).recording_bytes == 0


def len_row_values() -> int:
    """Values per drone and row, by hand: the plant series and the PPF telemetry."""
    from ppfc_mj.control.ppfc import PPFController
    from ppfc_mj.sim.result import PLANT_SERIES

    return sum(PLANT_SERIES.values()) + sum(PPFController.telemetry_widths.values())


@pytest.mark.parametrize(
    ("text", "size"),
    [("3G", 3 << 30), ("512M", 512 << 20), ("1.5GiB", 3 << 29), ("2000", 2000), ("64kb", 64 << 10)],
)
def test_memory_sizes(text, size):
    from ppfc_mj.sim.budget import parse_size

    assert parse_size(text) == size


@pytest.mark.parametrize("text", ["", "3X", "-1G", "0", "G"])
def test_bad_memory_sizes_are_refused(text):
    from ppfc_mj.sim.budget import parse_size

    with pytest.raises(ValueError, match="not a memory size"):
        parse_size(text)


HOUR = ["--set", "formation.count=1024", "--set", "duration=3600"]


@pytest.mark.parametrize("command", ["validate", "run"])
def test_an_hour_of_1024_drones_is_refused_before_it_starts(command, tmp_path, capsys):
    from ppfc_mj.cli import main

    out = tmp_path / "out"
    args = [command, str(SCENARIOS / "grid_64.yaml"), *HOUR]
    args += ["--out", str(out)] if command == "run" else []
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "grid_64.yaml: the run would need ~" in err
    assert "360,001 logged rows" in err
    for fix in ("--set duration=", "--set logging.rate=", "--set formation.count="):
        assert fix in err
    assert not out.exists()  # nothing made, nothing allocated


def test_the_suggested_fixes_fit(tmp_path, capsys):
    """Each fix the refusal names validates and fits the same limit."""
    import re

    from ppfc_mj.cli import main

    args = ["validate", str(SCENARIOS / "grid_64.yaml"), "--max-memory", "2G", *HOUR]
    assert main(args) == 2
    err = capsys.readouterr().err
    fixes = re.findall(r"--set (\S+=[\d.]+)", err)
    assert [f.split("=")[0] for f in fixes] == ["duration", "logging.rate", "formation.count"]
    for fix in fixes:
        assert main([*args, "--set", fix]) == 0, (fix, capsys.readouterr().err)
        out = capsys.readouterr().out
        assert "estimated run: peak memory ~" in out


def test_validate_prints_the_estimate(capsys):
    from ppfc_mj.cli import main

    assert main(["validate", str(SCENARIOS / "paper.yaml")]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if "estimated run" in x)
    assert "peak memory ~" in line and "result " in line and "4,001 rows" in line
    assert "time ~" in line


# --- an internal error ---------------------------------------------------------------------


def _fail_on_second_block(monkeypatch):
    """Make the second block of time-only inputs (step 256 of 0.5 s) raise, as a bug would."""
    from ppfc_mj.sim.parts import Inputs

    fill, calls = Inputs.fill, []

    def failing(self, start):
        calls.append(start)
        if len(calls) == 2:
            raise ZeroDivisionError("a forced bug")
        fill(self, start)

    monkeypatch.setattr(Inputs, "fill", failing)


def test_an_internal_error_is_exit_4_with_error_txt_and_a_partial_summary(
    tmp_path, monkeypatch, capsys
):
    import json

    from ppfc_mj.cli import EXIT_INTERNAL, main

    _fail_on_second_block(monkeypatch)
    out = tmp_path / "out"
    code = main(["run", str(SCENARIOS / "paper.yaml"), "--duration", "0.5", "--out", str(out)])
    assert code == EXIT_INTERNAL == 4
    err = [x for x in capsys.readouterr().err.splitlines() if "simulating" not in x]
    assert len(err) == 1 and err[0].startswith("ppfc-mj: internal error at t = 0.256 s:"), err
    assert "ZeroDivisionError: a forced bug" in err[0] and str(out / "error.txt") in err[0]
    trace = (out / "error.txt").read_text()
    assert trace.startswith("Traceback") and "ZeroDivisionError: a forced bug" in trace
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["status"], summary["partial"], summary["safe"]) == ("error", True, None)
    assert summary["simulated_s"] == pytest.approx(0.25) and summary["min_distance_m"] > 0
    assert (out / "recording.rrd").stat().st_size > 0  # the rows before the error


def test_an_internal_error_outside_the_loop_still_leaves_a_summary(tmp_path, monkeypatch, capsys):
    import json

    import ppfc_mj.api
    from ppfc_mj.cli import main

    def broken(result):
        raise KeyError("a forced bug")

    monkeypatch.setattr(ppfc_mj.api, "summarize", broken)
    out = tmp_path / "out"
    assert main(["run", str(SCENARIOS / "paper.yaml"), "--duration", "0.1", "--out", str(out),
                 "--quiet"]) == 4  # fmt: skip
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "internal error: KeyError: 'a forced bug'" in err[0], err
    assert "KeyError" in (out / "error.txt").read_text()
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["status"], summary["safe"]) == ("error", None)
    assert "KeyError" in summary["reason"]


def test_the_estimate_knows_the_recordings_groups():
    """The memory model's group count is the recording's (its groups decide what is held)."""
    from ppfc_mj.record.writer import SENDS_PER_RUN
    from ppfc_mj.sim.budget import REC_GROUPS

    assert REC_GROUPS == SENDS_PER_RUN
