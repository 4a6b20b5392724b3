"""The recording streamed to a Rerun viewer while the run flies (``ppfc-mj run --live``).

The loop only writes arrays; :func:`ppfc_mj.sim.loop.run`'s ``on_rows`` hands this stream the
rows logged so far (views of the buffers) about every 1 % of the run, on either engine. Each
call sends the new rows (at least ``BLOCK_WALL_S`` apart in wall time) as one block of the same
entity paths and components as the file (:mod:`.writer`'s builders run on the block's rows): the
drones' poses, trails, reference, slots and safety spheres, every drone's series and, up to
``FULL_PAIRS_MAX_DRONES`` drones, every pair's distance (larger formations: the
nearest-neighbour distance). The first block brings the styling and a provisional blueprint
(nothing about the run's closest approach is known yet). :meth:`LiveStream.finish` sends the
rows left, then what only the whole run gives (verdict and summary texts, events, the minimum,
the pairs of a large formation, the styling with each pair's minimum) and the recording's own
blueprint, made active. A viewer that watched the run then holds the file's rows.

Sinks (:func:`open_live`): ``native`` starts Rerun's viewer (``rerun --bind 127.0.0.1``) and
streams to it; ``web`` starts ``rerun --serve-web --bind 127.0.0.1`` and prints the web
viewer's URL (on a server: ``ssh -L`` both ports, docs/video.md); ``connect`` streams to a viewer
the user already runs. Ports are free ones picked by the OS.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import rerun as rr

from ppfc_mj.errors import PpfcError
from ppfc_mj.record.blueprint import default_blueprint
from ppfc_mj.record.columns import ColumnSet
from ppfc_mj.record.layout import (
    DETAIL_DRONES,
    FULL_PAIRS_MAX_DRONES,
    PLOTTED_DRONES_LARGE,
    SHOWN_PAIRS,
    TIMELINE,
    RecordingPlan,
)
from ppfc_mj.record.scene3d import log_margins, log_world
from ppfc_mj.record.series import log_distances, log_drone_series
from ppfc_mj.record.style import Sets
from ppfc_mj.record.writer import APPLICATION_ID, _log_all, scenario_recording_id
from ppfc_mj.runspec import RunSpec
from ppfc_mj.sim.result import RunResult

__all__ = ["LiveStream", "LiveError", "open_live", "proxy_url", "BLOCK_WALL_S"]

BLOCK_WALL_S = 0.2  # at least this much wall time between two blocks sent
VIEWER_START_S = 20.0  # wait this long for a started viewer to listen


class LiveError(PpfcError):
    """No viewer to stream to (it cannot start, or ADDR is not a Rerun proxy address)."""


def proxy_url(addr: str) -> str:
    """A viewer's gRPC proxy address: a port (on 127.0.0.1), ``HOST:PORT`` or a full URL."""
    addr = addr.strip()
    if addr.isdigit():
        return f"rerun+http://127.0.0.1:{int(addr)}/proxy"
    if addr.startswith(("rerun://", "rerun+http://", "rerun+https://")):
        return addr
    if ":" in addr and addr.rsplit(":", 1)[1].isdigit():
        return f"rerun+http://{addr}/proxy"
    raise LiveError(f"--connect {addr!r}: expected PORT, HOST:PORT or rerun+http://HOST:PORT/proxy")


@dataclass
class LiveStream:
    """Sends a run's rows to ``rec`` as they are logged (see the module docstring)."""

    spec: RunSpec
    rec: rr.RecordingStream
    url: str = ""  # where a user looks (the web viewer's page, or the proxy)
    process: Any = None  # the viewer this stream started (left running for the user)
    sent: int = 0  # rows sent
    streamed: set[str] = field(default_factory=set)  # entities whose series were streamed
    last_wall: float = -np.inf

    def rows(self, t: np.ndarray, series: dict[str, np.ndarray]) -> None:
        """``on_rows``: send the rows after :attr:`sent` when ``BLOCK_WALL_S`` have passed."""
        now = time.perf_counter()
        if len(t) <= self.sent or now - self.last_wall < BLOCK_WALL_S:
            return
        self.last_wall = now
        self._send_block(t, series, len(t))

    def finish(self, result: RunResult, summary: dict[str, Any]) -> None:
        """The rows left and what only the whole run gives; then the recording's blueprint."""
        if len(result.t) > self.sent:
            self._send_block(result.t, result.series, len(result.t))
        _log_all(self.rec, result, summary, skip=frozenset(self.streamed))
        self.rec.send_blueprint(default_blueprint(result, summary), make_active=True)
        self.rec.flush()

    def close(self) -> None:
        self.rec.disconnect()

    def _send_block(self, t: np.ndarray, series: dict[str, np.ndarray], hi: int) -> None:
        lo, first = self.sent, self.sent == 0
        window = _window(self.spec, np.asarray(t[lo:hi]), {k: v[lo:hi] for k, v in series.items()})
        plan = _live_plan(window)
        ends = ColumnSet(TIMELINE, window.t[[0, -1]])  # the two-point lines: sent by finish
        sets = Sets(ColumnSet(TIMELINE), ColumnSet(TIMELINE, window.t), ends)
        log_world(sets, window, plan)
        log_margins(sets, window, plan)
        log_drone_series(sets, window, range(window.n_drones))
        log_distances(sets, window, {}, plan)
        chunks = sets.series.chunks()
        if first:
            self.rec.send_blueprint(default_blueprint(window, {}, plan), make_active=True)
            chunks = [*sets.static.chunks(), *chunks]
        self.rec.send_chunks(chunks)
        self.streamed |= sets.series.entities
        self.sent = hi


def _window(spec: RunSpec, t: np.ndarray, series: dict[str, np.ndarray]) -> RunResult:
    """A result of the rows ``t``: what the recording's builders read of a block."""
    n = spec.n_drones
    pairs = np.array([(i, j) for i in range(n) for j in range(i + 1, n)], dtype=np.int64)
    if n > FULL_PAIRS_MAX_DRONES:
        pairs = np.zeros((0, 2), dtype=np.int64)
    return RunResult(
        spec=spec, t=t, series=series, pairs=pairs.reshape(-1, 2),
        min_distance=np.full(len(pairs), np.inf), min_distance_time=np.zeros(len(pairs)),
        drone_min_distance=np.full(n, np.inf), drone_min_partner=np.full(n, -1),
        drone_min_time=np.zeros(n), neighbour_cutoff_m=np.inf, steps=0, status="running",
        thrust_limits=(np.full(n, -np.inf), np.full(n, np.inf)),  # their lines: at the finish
    )  # fmt: skip


def _live_plan(window: RunResult) -> RecordingPlan:
    """Every pair up to ``FULL_PAIRS_MAX_DRONES`` drones, else none (the nearest distance)."""
    n = window.n_drones
    nearest = np.where(np.isfinite(window.nearest), window.nearest, np.nan)
    plotted = tuple(range(n)) if n <= FULL_PAIRS_MAX_DRONES else tuple(range(PLOTTED_DRONES_LARGE))
    shown = tuple(range(min(SHOWN_PAIRS, len(window.pairs))))
    return RecordingPlan(n, n * (n - 1) // 2, window.pairs, window.pair_distance, nearest,
                         plotted, tuple(range(min(n, DETAIL_DRONES))), None, shown)  # fmt: skip


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _wait_listening(port: int, process: subprocess.Popen, what: str) -> None:
    deadline = time.monotonic() + VIEWER_START_S
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise LiveError(f"{what} exited at start (status {process.returncode})")
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
            if sock.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    process.terminate()
    raise LiveError(f"{what} did not listen on 127.0.0.1:{port} within {VIEWER_START_S:g} s")


def open_live(spec: RunSpec, mode: str | None, connect: str | None) -> LiveStream:
    """A stream of ``spec``'s run (its recording id: the file's) to a viewer: ``connect`` (an
    address), else ``mode`` ``native`` or ``web`` (a viewer started here, on 127.0.0.1)."""
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=scenario_recording_id(spec.scenario))
    process, url = None, ""
    if connect is not None:
        url = proxy_url(connect)
    else:
        grpc = _free_port()
        cli = [sys.executable, "-m", "rerun_cli", "--bind", "127.0.0.1", "--port", str(grpc)]
        what = "the Rerun viewer"
        if mode == "web":
            web = _free_port()
            cli += ["--serve-web", "--web-viewer-port", str(web)]
            what = "the Rerun web viewer"
        try:
            process = subprocess.Popen(cli, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        except OSError as exc:
            raise LiveError(f"cannot start {what}: {exc.strerror}") from None
        _wait_listening(grpc, process, what)
        url = f"rerun+http://127.0.0.1:{grpc}/proxy"
        if mode == "web":
            url = f"http://127.0.0.1:{web}/?url={url}"
    rec.connect_grpc(url if connect is not None or mode != "web" else url.split("?url=")[1])
    rec.send_recording_name(f"{spec.scenario.name} (seed {spec.scenario.seed}) live")
    return LiveStream(spec, rec, url, process)
