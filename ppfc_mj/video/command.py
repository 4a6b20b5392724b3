"""``ppfc-mj video``: its arguments, help and the command itself; the video options of ``run``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = [
    "COMMAND",
    "HELP",
    "DESCRIPTION",
    "EPILOG",
    "add_arguments",
    "add_video_options",
    "add_watch_options",
    "video_spec",
    "run_from_args",
    "run_video_spec",
    "live_for_run",
    "film_for_run",
]

EXIT_DONE, EXIT_BAD_INPUT = 0, 2

COMMAND = "video"
HELP = "render a run (a run folder, or a scenario flown first) to MP4 with MuJoCo's renderer"
DESCRIPTION = (
    "Render MuJoCo's own scene of a run (the drones, the reference path, obstacles, the safety "
    "spheres of the closest pair, optional trails) from the run's logged poses to an H.264 MP4. "
    "A run folder (ppfc-mj run --out DIR) is filmed from DIR/recording.rrd and DIR/scenario.yaml "
    "without simulating again, and the video is logged into DIR/recording.rrd under /video on "
    "sim_time (it plays in sync with the plots); a scenario file is flown first (--seed, "
    "--duration, --set apply) and only the MP4 is written."
)
EPILOG = (
    "Cameras: chase (follows the formation's centre), top (the whole flight from above), "
    "fixed:NAME (a camera of the model: fixed:formation). Headless: MUJOCO_GL=egl (the default "
    "without a display) needs Mesa's EGL (apt-get install libegl1 libgl1-mesa-dri). Exit status: "
    "0 written, 2 bad input (no such folder or camera, an existing video without --force). "
    "Docs: docs/video.md."
)


def add_watch_options(run: argparse.ArgumentParser) -> None:
    """``ppfc-mj run``'s ``--live``, ``--connect`` and ``--video`` (with the video's options)."""
    run.add_argument(
        "--live", nargs="?", const="native", default=None, choices=["native", "web"],
        help="stream the run to a Rerun viewer while it flies: native (default) spawns the "
        "viewer, web serves the web viewer on 127.0.0.1 and prints its URL",
    )  # fmt: skip
    run.add_argument(
        "--connect", default=None, metavar="ADDR",
        help="stream the run to a Rerun viewer already running at ADDR "
        "(rerun+http://HOST:PORT/proxy, or a port on 127.0.0.1)",
    )  # fmt: skip
    run.add_argument(
        "--video",
        action="store_true",
        help="render DIR/video.mp4 after the run and log it into the recording (docs/video.md)",
    )
    add_video_options(run)


def add_video_options(p: argparse.ArgumentParser) -> None:
    """``--camera``, ``--fps``, ``--size``, ``--trail``: shared by ``video`` and ``run --video``."""
    p.add_argument("--camera", default="chase", metavar="CAMERA",
                   help="chase (default), top or fixed:NAME (a camera of the model)")  # fmt: skip
    p.add_argument("--fps", type=float, default=30.0,
                   help="frames per second of simulated time (default 30)")  # fmt: skip
    p.add_argument("--size", default="1280x720", metavar="WxH",
                   help="frame size in pixels, even numbers (default 1280x720)")  # fmt: skip
    p.add_argument("--trail", type=float, default=0.0, metavar="SECONDS",
                   help="draw each drone's last SECONDS of flight (default 0: none)")  # fmt: skip


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", type=Path,
                   help="a run folder (recording.rrd, scenario.yaml) or a scenario")  # fmt: skip
    p.add_argument("-o", "--out", type=Path, default=None, metavar="PATH",
                   help="the MP4 to write, or a folder for video.mp4 (default: DIR/video.mp4 for "
                   "a run folder, runs/NAME-video.mp4 for a scenario)")  # fmt: skip
    add_video_options(p)
    p.add_argument("--seed", type=int, default=None, help="a scenario's seed (scenario only)")
    p.add_argument("--duration", type=float, default=None,
                   help="a scenario's duration, s (scenario only)")  # fmt: skip
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key (scenario only; repeatable)")  # fmt: skip
    p.add_argument(
        "--poster",
        type=Path,
        default=None,
        metavar="PNG",
        help="also write one frame as a PNG (a poster frame for a README or a talk)",
    )
    p.add_argument(
        "--poster-time",
        type=float,
        default=None,
        metavar="S",
        help="the poster frame's simulated time (default: the middle of the run)",
    )
    p.add_argument("--no-record", action="store_true",
                   help="do not log the video into the run folder's recording.rrd")  # fmt: skip
    p.add_argument("--force", action="store_true", help="overwrite an existing video")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def video_spec(args: argparse.Namespace):
    """The :class:`~ppfc_mj.record.video.VideoSpec` of the parsed options (checked)."""
    from ppfc_mj.record.video import VideoSpec, parse_size

    width, height = parse_size(args.size)
    spec = VideoSpec(args.camera, float(args.fps), width, height, float(args.trail))
    spec.check()
    return spec


def _output(args: argparse.Namespace, default: Path) -> Path:
    from ppfc_mj.errors import PpfcError
    from ppfc_mj.video.film import VIDEO

    out = args.out if args.out is not None else default
    if out.is_dir() or (args.out is not None and out.suffix.lower() != ".mp4"):
        out = out / VIDEO
    if out.exists() and not args.force:
        raise PpfcError(f"{out}: already exists; choose another -o or pass --force to overwrite")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PpfcError(f"{out.parent}: cannot create the folder: {exc.strerror}") from None
    return out


def run_from_args(args: argparse.Namespace) -> int:
    """``ppfc-mj video``: film, write, say what was written."""
    from ppfc_mj.errors import PpfcError
    from ppfc_mj.video.film import RECORDING, VIDEO, add_to_recording, film_result, film_run_dir

    spec = video_spec(args)
    source, progress = args.source, sys.stderr.isatty() and not args.quiet
    if args.poster is not None and args.poster.exists() and not args.force:
        raise PpfcError(f"{args.poster}: already exists; pass --force to overwrite")
    if not source.exists():
        raise PpfcError(f"{source}: no such run folder or scenario file")
    if source.is_dir():
        if args.seed is not None or args.duration is not None or args.overrides:
            raise PpfcError(f"{source}: --seed, --duration and --set apply to a scenario file, "
                            "not to a run folder (its run is filmed as it flew)")  # fmt: skip
        out = _output(args, source / VIDEO)
        info = film_run_dir(source, out, spec, progress=progress)
        if not args.no_record:
            add_to_recording(source / RECORDING, info)
    else:
        from ppfc_mj.api import build_checked, simulate
        from ppfc_mj.scenario import read_scenario

        scenario = read_scenario(source, args.overrides).with_overrides(
            seed=args.seed, duration=args.duration
        )
        out = _output(args, Path("runs") / f"{scenario.name}-video.mp4")
        result = simulate(build_checked(scenario), progress=progress)
        info = film_result(result, out, spec, progress=progress)
    where = "" if source.is_file() or args.no_record else f"; in {source / RECORDING} at /video"
    print(f"wrote {info.path} ({info.frames} frames, {info.width}x{info.height}, "
          f"{info.fps:g} fps){where}")  # fmt: skip
    if args.poster is not None:
        from ppfc_mj.record.encode import write_poster

        at = write_poster(info.path, args.poster, args.poster_time)
        print(f"wrote {args.poster} (the frame at t = {at:.2f} s)")
    return EXIT_DONE


# --- ppfc-mj run --video / --live -------------------------------------------------------------


def run_video_spec(args: argparse.Namespace):
    """``run --video``'s :class:`~ppfc_mj.record.video.VideoSpec` (None without ``--video``)."""
    return video_spec(args) if args.video else None


def live_for_run(spec, args: argparse.Namespace):
    """``run --live`` / ``--connect``: the stream to a viewer (None without either)."""
    if args.live is None and args.connect is None:
        return None
    from ppfc_mj.record.live import open_live

    live = open_live(spec, args.live, args.connect)
    print(f"ppfc-mj: streaming the run live to {live.url}", file=sys.stderr, flush=True)
    return live


def film_for_run(result, path: Path, filming, progress: bool):
    """``run --video``: DIR/video.mp4 (None without ``--video``, or, said in one line, where it
    cannot be made: the run's other outputs are written all the same)."""
    if filming is None:
        return None
    from ppfc_mj.errors import PpfcError
    from ppfc_mj.video.film import film_result

    try:
        return film_result(result, path, filming, progress=progress)
    except PpfcError as exc:
        print(f"ppfc-mj: error: no video: {exc}", file=sys.stderr)
        return None
