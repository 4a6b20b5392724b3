"""The live stream: a run streamed to a local Rerun gRPC server (``rerun --save``, 127.0.0.1, a
free port) holds the same rows as the recording written after the run, on both engines."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from ppfc_mj.cli import main
from ppfc_mj.record.layout import TIMELINE
from ppfc_mj.record.live import LiveError, proxy_url

PAPER = Path(__file__).resolve().parents[1] / "scenarios" / "paper.yaml"


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _rows(path: Path) -> tuple[dict, dict, dict]:
    """Per (entity, component): the sorted (sim_time ns, value) rows, the latest static value,
    and the number of chunks on ``sim_time``."""
    rows: dict = {}
    static: dict = {}
    chunks: dict = {}
    with warnings.catch_warnings():  # the server's file has no footer: read as a stream
        warnings.simplefilter("ignore")
        stream = RrdReader(path).stream().to_chunks()
    for chunk in stream:
        batch, entity = chunk.to_record_batch(), str(chunk.entity_path)
        if entity.startswith("/__"):  # the recording's properties: its name, start time
            continue
        names = [n for n in batch.schema.names if ":" in n and not n.startswith("rerun.")]
        if TIMELINE in batch.schema.names:
            t = batch.column(TIMELINE).cast(pa.int64()).to_pylist()
            for name in names:
                rows.setdefault((entity, name), []).extend(
                    zip(t, map(repr, batch.column(name).to_pylist()), strict=True)
                )
                chunks[(entity, name)] = chunks.get((entity, name), 0) + 1
        elif chunk.is_static:
            for name in names:
                static[(entity, name)] = repr(batch.column(name).to_pylist()[-1])
    return {k: sorted(v) for k, v in rows.items()}, static, chunks


@pytest.mark.parametrize("engine", ["callback", "loop"])
def test_the_stream_holds_the_rows_of_the_written_recording(engine, tmp_path):
    port, saved = _free_port(), tmp_path / "live.rrd"
    server = subprocess.Popen(
        [sys.executable, "-m", "rerun_cli", "--bind", "127.0.0.1", "--port", str(port),
         "--save", str(saved)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 30
        while socket.socket().connect_ex(("127.0.0.1", port)) != 0:
            assert time.monotonic() < deadline and server.poll() is None, "no server"
            time.sleep(0.1)
        out = tmp_path / "run"
        code = main(["run", str(PAPER), "--duration", "1", "--out", str(out), "--quiet",
                     "--set", f"controller.engine={engine}", "--connect", str(port)])  # fmt: skip
        assert code == 1  # the paper's literal setting touches at t = 0.6 s
        time.sleep(1.0)  # the server writes what it received
    finally:
        server.send_signal(signal.SIGINT)  # the file holds what it received as it came
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
    file_rows, file_static, file_chunks = _rows(out / "recording.rrd")
    live_rows, live_static, live_chunks = _rows(saved)
    assert len(file_rows) > 80  # poses, trails, spheres, funnels, ..., every pair's distance
    assert set(live_rows) == set(file_rows)
    different = [k for k in file_rows if live_rows[k] != file_rows[k]]
    assert not different, different[:5]
    assert live_static == file_static  # the styling ends as the file's (pair minima included)
    pose = ("/world/drone0", "Transform3D:translation")
    assert len(file_rows[pose]) == 101
    assert live_chunks[pose] >= 2, (live_chunks[pose], file_chunks[pose])  # blocks as it flew


def test_connect_addresses():
    assert proxy_url("9876") == "rerun+http://127.0.0.1:9876/proxy"
    assert proxy_url("host:1") == "rerun+http://host:1/proxy"
    assert proxy_url("rerun+http://h:2/proxy") == "rerun+http://h:2/proxy"
    with pytest.raises(LiveError):
        proxy_url("nowhere")
