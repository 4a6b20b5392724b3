"""The video of a run: MuJoCo renders the logged poses to MP4 (read back with PyAV), and the
recording holds it on the run's time line (read back with ``rerun.chunk.RrdReader``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from ppfc_mj.cli import main
from ppfc_mj.record.encode import read_frames
from ppfc_mj.record.flight import flight_from_recording
from ppfc_mj.record.layout import TIMELINE
from ppfc_mj.record.overlay import closest_pair
from ppfc_mj.record.video import VideoSpec, frame_times
from ppfc_mj.record.video_asset import VIDEO_PATH

PAPER = Path(__file__).resolve().parents[1] / "scenarios" / "paper.yaml"
FPS, WIDTH, HEIGHT = 30, 192, 108  # small: the test is about frames, not pixels
SIZE = f"{WIDTH}x{HEIGHT}"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """``ppfc-mj run paper.yaml --duration 1 --video``: 1 s filmed at the end of the run."""
    out = tmp_path_factory.mktemp("paper") / "run"
    code = main(["run", str(PAPER), "--duration", "1", "--out", str(out), "--quiet",
                 "--video", "--size", SIZE, "--fps", str(FPS), "--trail", "0.5"])  # fmt: skip
    assert code == 1  # the paper's literal setting: drones 0 and 1 touch at t = 0.6 s
    return out


def _video_rows(path: Path) -> tuple[np.ndarray, np.ndarray, list]:
    """(sim_time ns, frame timestamps ns) of ``/video``'s frame references, and its blobs."""
    times, stamps, blobs = [], [], []
    for chunk in RrdReader(path).stream().filter(content=VIDEO_PATH).to_chunks():
        batch = chunk.to_record_batch()
        if "AssetVideo:blob" in batch.schema.names:
            blobs += batch.column("AssetVideo:blob").to_pylist()
        if TIMELINE in batch.schema.names:
            times.append(batch.column(TIMELINE).cast(pa.int64()).to_numpy())
            ts = batch.column("VideoFrameReference:timestamp").to_pylist()
            stamps.append(np.array([row[0] for row in ts], dtype=np.int64))
    order = np.argsort(np.concatenate(times))
    return np.concatenate(times)[order], np.concatenate(stamps)[order], blobs


def test_the_mp4_decodes_to_one_frame_per_step_of_the_frame_rate(run_dir):
    frames, pts = read_frames(run_dir / "video.mp4")
    assert len(frames) == 1 * FPS + 1  # t = 0, 1/30, ..., 1 s
    assert all(f.shape == (HEIGHT, WIDTH, 3) for f in frames)
    np.testing.assert_allclose(pts, np.arange(len(frames)) / FPS, atol=1e-6)


def test_frames_change_as_the_drones_move(run_dir):
    frames = [f.astype(np.int16) for f in read_frames(run_dir / "video.mp4")[0]]
    pairs = zip(frames[:-1], frames[1:], strict=True)
    changed = [np.abs(b - a).max(axis=-1) > 40 for a, b in pairs]
    assert all(c.any() for c in changed)  # every frame moves on
    assert np.abs(frames[-1] - frames[0]).max(axis=-1).mean() > 1.0  # the chase camera too


def test_the_recording_holds_the_video_on_the_run_time_line(run_dir):
    t, stamps, blobs = _video_rows(run_dir / "recording.rrd")
    assert len(blobs) == 1 and bytes(blobs[0][0]) == (run_dir / "video.mp4").read_bytes()
    expected = np.rint(np.arange(FPS + 1) / FPS * 1e9).astype(np.int64)
    np.testing.assert_array_equal(t, expected)  # frame k at sim_time k / fps
    np.testing.assert_allclose(stamps, expected, atol=1e3)  # ... shows frame k of the file


def test_poses_read_back_from_the_recording(run_dir):
    import ppfc_mj

    scenario = ppfc_mj.load_scenario(run_dir / "scenario.yaml")
    flight = flight_from_recording(run_dir / "recording.rrd", scenario.safety.distance)
    assert flight.n_drones == 4 and flight.t[-1] == pytest.approx(1.0)
    q = flight.quat_wxyz
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-6)
    pos, quat = flight.at(frame_times(flight, FPS))
    np.testing.assert_allclose(pos[::3], flight.position[::10], atol=1e-9)  # 30 fps vs 100 Hz
    i, j, d = closest_pair(flight.position[61])  # t = 0.61 s: the run's closest approach
    assert (i, j) == (0, 1) and d < scenario.safety.distance


def test_video_of_a_run_folder_replaces_the_recordings_video(run_dir, capsys):
    args = ["video", str(run_dir), "--size", SIZE, "--fps", "10", "--camera", "top"]
    assert main(args) == 2  # the video exists: refused without --force
    assert "already exists" in capsys.readouterr().err
    assert main([*args, "--force", "--quiet"]) == 0
    frames, _ = read_frames(run_dir / "video.mp4")
    assert len(frames) == 11
    t, stamps, blobs = _video_rows(run_dir / "recording.rrd")
    assert len(blobs) == 1 and len(t) == 11  # the earlier video is gone, not doubled
    store = RrdReader(run_dir / "recording.rrd").store()  # merged with a footer
    assert "/world/drone0" in set(store.schema().entity_paths())


def test_bad_video_options_are_one_line_and_exit_2(run_dir, capsys):
    for extra in (["--camera", "fixed:nosuch"], ["--size", "191x108"], ["--camera", "side"]):
        out = run_dir.parent / "bad.mp4"
        assert main(["video", str(run_dir), "-o", str(out), "--size", SIZE, *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("ppfc-mj: error:"), err
        assert not out.exists()
    assert VideoSpec("fixed:formation").camera == "fixed:formation"


def test_a_poster_frame_is_the_frame_of_its_time(run_dir, tmp_path):
    """``--poster PNG --poster-time S``: the PNG is the decoded frame nearest S, as an image."""
    from matplotlib import image

    poster = tmp_path / "poster.png"
    out = tmp_path / "v.mp4"
    args = ["video", str(run_dir), "--size", SIZE, "--fps", "10", "--no-record", "--quiet",
            "-o", str(out), "--poster", str(poster), "--poster-time", "0.6"]  # fmt: skip
    assert main(args) == 0
    frames, times = read_frames(out)
    k = int(np.argmin(np.abs(np.array(times) - 0.6)))
    png = image.imread(poster)
    assert png.shape[:2] == frames[k].shape[:2]
    assert np.abs(png[..., :3] * 255 - frames[k]).max() <= 1.0  # PNG is lossless
    again = [str(tmp_path / "w.mp4") if a == str(out) else a for a in args]
    assert main(again) == 2  # the poster exists: refused without --force, before filming
    assert not (tmp_path / "w.mp4").exists()
