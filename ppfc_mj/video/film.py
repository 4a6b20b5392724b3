"""Film a run folder or a result: the MP4 and, for a run folder, the video in its recording."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from ppfc_mj.errors import PpfcError
from ppfc_mj.record.flight import flight_from_recording, flight_from_result
from ppfc_mj.record.video import VideoInfo, VideoSpec, render_video
from ppfc_mj.record.video_asset import VIDEO_PATH, log_video
from ppfc_mj.sim.result import RunResult

__all__ = ["film_result", "film_run_dir", "add_to_recording", "RECORDING", "SCENARIO", "VIDEO"]

RECORDING, SCENARIO, VIDEO = "recording.rrd", "scenario.yaml", "video.mp4"


def film_result(result: RunResult, path: Path, spec: VideoSpec, *, progress: bool) -> VideoInfo:
    """The MP4 of a result (the run's own model, its logged poses)."""
    from ppfc_mj.sim.parts import make_scene

    return render_video(make_scene(result.spec), flight_from_result(result), path, spec,
                        progress=progress)  # fmt: skip


def film_run_dir(run_dir: Path, path: Path, spec: VideoSpec, *, progress: bool) -> VideoInfo:
    """The MP4 of the run in ``run_dir``: the scene from its ``scenario.yaml`` (built, not
    flown), the poses from its ``recording.rrd``.

    Raises:
        PpfcError: the folder lacks either file, or they cannot be read.
    """
    from ppfc_mj.api import build_checked
    from ppfc_mj.scenario import read_scenario
    from ppfc_mj.sim.parts import make_scene

    for name in (RECORDING, SCENARIO):
        if not (run_dir / name).is_file():
            raise PpfcError(f"{run_dir}: no {name}: not a run folder (ppfc-mj run --out DIR)")
    built = build_checked(read_scenario(run_dir / SCENARIO))
    flight = flight_from_recording(run_dir / RECORDING, built.scenario.safety.distance)
    if flight.n_drones != built.n_drones:
        raise PpfcError(f"{run_dir / RECORDING}: {flight.n_drones} drones, the scenario has "
                        f"{built.n_drones}")  # fmt: skip
    return render_video(make_scene(built), flight, path, spec, progress=progress)


def add_to_recording(recording: Path, video: VideoInfo) -> None:
    """Log ``video`` into an existing ``recording.rrd`` (replacing an earlier ``/video``): the
    video goes to a file of the same recording id, merged with the recording's other entities
    by Rerun's own ``rrd filter`` and ``rrd merge``; the result is renamed over the recording
    only when complete.

    Raises:
        PpfcError: the recording cannot be read or rewritten.
    """
    import rerun as rr
    from rerun.chunk import RrdReader

    from ppfc_mj.record.writer import check_room

    try:
        entry = RrdReader(recording).recordings()[0]
    except Exception as exc:
        raise PpfcError(f"{recording}: cannot read the recording: {exc}") from None
    parts = [recording.with_name(recording.name + s) for s in (".video.tmp", ".kept.tmp", ".tmp")]
    try:
        check_room(recording)  # Rerun blocks in save() on a full disk
        rec = rr.RecordingStream(entry.application_id, recording_id=entry.recording_id)
        rec.save(parts[0])
        log_video(rec, video)
        rec.disconnect()
        _rrd("filter", "--drop-entity", VIDEO_PATH, str(recording), "-o", str(parts[1]))
        _rrd("merge", str(parts[1]), str(parts[0]), "-o", str(parts[2]))
        os.replace(parts[2], recording)
    finally:
        for p in parts:
            p.unlink(missing_ok=True)


def _rrd(*args: str) -> None:
    """``rerun rrd ARGS`` (the CLI of the installed rerun-sdk)."""
    done = subprocess.run([sys.executable, "-m", "rerun_cli", "rrd", *args],
                          capture_output=True, text=True)  # fmt: skip
    if done.returncode != 0:
        tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no output"]
        raise PpfcError(f"rerun rrd {args[0]} failed: {tail[0]}")
