"""What watching a run costs: ``run --live`` against an unrecorded run, and ``--video``. Not a test.

In one process, for the paper scenario (full duration, 40 s): ``simulate()`` without a hook (the
baseline), then ``simulate()`` streaming live to a local Rerun gRPC server (``rerun --save`` on
127.0.0.1, a free port; what a viewer receives) with the stream's ``finish``, best of
``--repeat`` each after a warm-up; the ratio of the two is the live view's cost factor. Then
the run's video at ``--size`` and ``--fps`` (chase camera), once, its wall time and frame rate.
Writes ``benchmarks/results/video.json`` with the load average before and after::

    PYTHONPATH=. python benchmarks/bench_video.py [--scenario scenarios/paper.yaml]
                                                  [--repeat 3] [--size 640x360] [--fps 30]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout without installing


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def main() -> None:
    from ppfc_mj.provenance import machine

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "paper.yaml")
    p.add_argument("--repeat", type=int, default=3, help="runs of each kind (best counts)")
    p.add_argument("--size", default="640x360", help="video frame size, WxH")
    p.add_argument("--fps", type=float, default=30.0, help="video frames per second")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = p.parse_args()

    import ppfc_mj
    from ppfc_mj.api import build_checked
    from ppfc_mj.record.live import open_live
    from ppfc_mj.record.video import VideoSpec, parse_size
    from ppfc_mj.video.film import film_result

    spec = build_checked(ppfc_mj.load_scenario(args.scenario))
    load0 = os.getloadavg()
    ppfc_mj.simulate(spec, progress=False)  # warm-up: the compiled kernel loaded
    plain, live = [], []
    with tempfile.TemporaryDirectory() as tmp:
        port = _free_port()
        server = subprocess.Popen(
            [sys.executable, "-m", "rerun_cli", "--bind", "127.0.0.1", "--port", str(port),
             "--save", str(Path(tmp) / "live.rrd")],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        try:
            time.sleep(3.0)  # the server listening
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                ppfc_mj.simulate(spec, progress=False)
                plain.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                stream = open_live(spec, None, str(port))
                result = ppfc_mj.simulate(spec, progress=False, on_rows=stream.rows)
                stream.finish(result, result.summary)
                stream.close()
                live.append(time.perf_counter() - t0)
        finally:
            server.send_signal(signal.SIGINT)
            try:
                server.wait(timeout=60)
            except subprocess.TimeoutExpired:  # a server that will not stop: it measured nothing
                server.kill()
                server.wait()
        width, height = parse_size(args.size)
        video = VideoSpec("chase", args.fps, width, height)
        t0 = time.perf_counter()
        info = film_result(result, Path(tmp) / "video.mp4", video, progress=False)
        render = time.perf_counter() - t0
    out = {
        "scenario": str(args.scenario.relative_to(ROOT)),
        "duration_s": spec.scenario.duration,
        "machine": machine(),
        "load_average_before": load0,
        "load_average_after": os.getloadavg(),
        "run_s_best": min(plain),
        "run_live_s_best": min(live),
        "live_factor": min(live) / min(plain),
        "runs_s": plain,
        "runs_live_s": live,
        "video": {
            "size": args.size,
            "fps": args.fps,
            "frames": info.frames,
            "render_s": render,
            "frames_per_s": info.frames / render,
        },
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "video.json").write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
