"""Bad ground: two processes given one output folder, a killed owner's stale lock, a disk too
small for a run's outputs, and a disk that fills while a run, its recording or a sweep writes.

Real MuJoCo runs (paper_safe.yaml, shortened), real .rrd and Parquet files, and real small file
systems: a 3 MiB tmpfs mounted for the test (root, or a user+mount namespace's root); where the
machine allows none, the disk tests are skipped, saying why.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from ppfc_mj.cli import main
from ppfc_mj.outputs import LOCK_FILE, lock_out_dir
from ppfc_mj.record.writer import rrd_complete
from ppfc_mj.sweep import run_sweep

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.yaml"
PAPER_SAFE = ROOT / "scenarios" / "paper_safe.yaml"
SWEEP_TAIL = "controllers: [ppfc]\nvary:\n  funnel.rho0: {uniform: [2.7, 3.0]}\n"


def test_a_second_process_is_refused_and_a_killed_ones_lock_is_taken_over(tmp_path, capsys):
    """``ppfc-mj run`` holds its folder while it flies: a second ``ppfc-mj`` given the same
    folder is refused (exit 2, one line naming the owner's PID) and writes nothing there; once
    the owner is SIGKILLed, its lock file is stale and the next run takes it over."""
    out = tmp_path / "out"
    owner = subprocess.Popen(
        [sys.executable, "-m", "ppfc_mj.cli", "run", str(PAPER_SAFE), "--duration", "600",
         "--no-record", "--quiet", "--out", str(out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 300
        while not (out / "scenario.yaml").exists() and time.monotonic() < deadline:  # flying
            assert owner.poll() is None, owner.stderr.read()
            time.sleep(0.05)
        assert f"pid {owner.pid} " in (out / LOCK_FILE).read_text()
        before = sorted(p.name for p in out.iterdir())
        for argv in (["run", str(PAPER_SAFE), "--force"], ["compare", str(PAPER_SAFE),
                                                            "--controllers", "ppfc"]):  # fmt: skip
            assert main([*argv, "--duration", "0.2", "--out", str(out)]) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and "in use by another ppfc-mj process" in err[0]
            assert f"pid {owner.pid} " in err[0]
        assert sorted(p.name for p in out.iterdir()) == before
        sweep = tmp_path / "s.yaml"
        sweep.write_text(f"base: {PAPER_SAFE}\nsamples: 1\nduration: 0.2\n{SWEEP_TAIL}")
        with pytest.raises(Exception, match="in use by another ppfc-mj process"):
            run_sweep(sweep, out, executor="serial")
    finally:
        owner.send_signal(signal.SIGKILL)
        owner.wait()
    assert (out / LOCK_FILE).exists()  # a SIGKILL leaves it behind: stale
    code = main(["run", str(PAPER_SAFE), "--duration", "0.2", "--no-record", "--quiet",
                 "--force", "--out", str(out)])  # fmt: skip
    assert code in (0, 1)
    err = capsys.readouterr().err
    assert "took over the stale lock" in err and f"pid {owner.pid} " in err
    assert json.loads((out / "summary.json").read_text())["status"] == "completed"
    assert not (out / LOCK_FILE).exists()  # released at the end


def test_a_lock_is_one_per_folder_and_reentrant_in_its_process(tmp_path):
    with lock_out_dir(tmp_path / "a") as lock:
        assert lock.stale is None and (tmp_path / "a" / LOCK_FILE).exists()
        with lock_out_dir(tmp_path / "a"):  # the same process may take it again
            pass
        assert (tmp_path / "a" / LOCK_FILE).exists()  # the outer hold is not released
        with lock_out_dir(tmp_path / "b"):
            assert (tmp_path / "b" / LOCK_FILE).exists()
    assert not list((tmp_path / "a").iterdir()) and not list((tmp_path / "b").iterdir())


@pytest.fixture
def small_disk(tmp_path):
    """A 3 MiB tmpfs at ``tmp_path/disk`` (skipped where none can be mounted)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if not shutil.which("mount"):
        pytest.skip("no mount command here to make a small file system")
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(disk)],
                          capture_output=True, text=True)  # fmt: skip
    if made.returncode:
        pytest.skip(f"cannot mount a 3 MiB tmpfs here (needs root): {made.stderr.strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)


def _fill(disk: Path, leave: int) -> Path:
    """A file that leaves about ``leave`` bytes free on ``disk``."""
    filler = disk / "filler"
    free = shutil.disk_usage(disk).free
    with open(filler, "wb") as f:
        f.write(b"\0" * max(0, free - leave))
    return filler


def test_a_run_too_big_for_the_disk_is_refused_before_it_flies(small_disk, capsys):
    out = small_disk / "run"
    assert main(["run", str(PAPER), "--out", str(out)]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert "free on its file system" in err and "--no-record" in err and str(out) in err
    assert not out.exists()  # nothing made


@pytest.mark.parametrize(
    ("leave_kib", "duration", "says"),
    [
        (160, 2, "needs 1 MiB to open the file"),  # full before Rerun opens the file
        (1300, 8, "the file was cut"),  # Rerun's writer thread hits ENOSPC part-way
    ],
)
def test_a_disk_that_fills_during_the_recording(small_disk, monkeypatch, capsys, leave_kib,
                                                duration, says):  # fmt: skip
    """The free-space check passed (as if another process filled the disk after it): either
    too little is left for Rerun to open the file (Rerun 0.41 would block for good in
    ``save()``: refused before), or Rerun's writer hits ENOSPC part-way (it only logs it: the
    cut file is caught). One line, exit 2; the summary written before it intact; no cut
    recording under any name."""
    monkeypatch.setattr("ppfc_mj.sim.budget.free_disk", lambda path: None)  # unknown: passes
    _fill(small_disk, leave_kib << 10)  # the summary fits, the recording does not
    out = small_disk / "run"
    code = main(["run", str(PAPER_SAFE), "--duration", str(duration), "--quiet", "--out",
                 str(out)])  # fmt: skip
    assert code == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("ppfc-mj")]
    assert len(err) == 1 and "recording.rrd: cannot write the recording" in err[0]
    assert "no space left" in err[0] and says in err[0] and "written: " in err[0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert sorted(p.name for p in out.iterdir()) == ["scenario.yaml", "summary.json"]


def test_rrd_complete_knows_a_cut_file(tmp_path):
    assert main(["run", str(PAPER_SAFE), "--duration", "0.2", "--quiet", "--out",
                 str(tmp_path / "run")]) in (0, 1)  # fmt: skip
    whole = (tmp_path / "run" / "recording.rrd").read_bytes()
    assert rrd_complete(tmp_path / "run" / "recording.rrd")
    for cut in (len(whole) - 1, len(whole) // 2, 10):
        (tmp_path / "cut.rrd").write_bytes(whole[:cut])
        assert not rrd_complete(tmp_path / "cut.rrd")


def test_a_sweep_on_a_full_disk_keeps_its_rows_and_resumes(small_disk, tmp_path, capsys):
    """The disk fills after the sweep's manifest: one line, exit 2, no partial shard; once there
    is room, ``--resume`` flies every run."""
    sweep = tmp_path / "s.yaml"
    sweep.write_text(f"base: {PAPER_SAFE}\nsamples: 2\nseed: 3\nduration: 0.3\n{SWEEP_TAIL}")
    out = small_disk / "sweep"
    filler = _fill(small_disk, 8 << 10)
    argv = ["sweep", str(sweep), "--out", str(out), "--executor", "serial", "--no-plots"]
    assert main(argv) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(err) == 1 and "cannot write" in err[0] and "--resume continues" in err[0]
    assert not [p for p in (out / "shards").iterdir() if not p.name.startswith("part-")]
    filler.unlink()
    assert main([*argv, "--resume"]) == 0
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert [r["sample"] for r in rows] == [0, 1]
    assert all(r["status"] == "completed" for r in rows)
    assert not (out / LOCK_FILE).exists()
    assert os.listdir(out / "shards") == []
