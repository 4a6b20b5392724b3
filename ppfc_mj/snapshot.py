"""A PNG of a run's recording as the real Rerun web viewer shows it, taken headless on loopback.

A tool for people (the README picture), not a CI step. It starts ``rerun --serve-web --bind
127.0.0.1`` on free loopback ports, opens the viewer in headless Chromium (software rendering),
drives it over the DevTools protocol, waits until the viewer shows data, captures the default
layout and stops both servers by process group. The wasm viewer needs 30-60 s of real time on a
CPU-only machine before it shows data.

Needs Debian's ``chromium`` (``apt-get install -y chromium``) and the ``websockets`` package.
"""

from __future__ import annotations

import asyncio
import base64
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from ppfc_mj.errors import PpfcError

__all__ = ["snapshot", "SnapshotError", "find_chromium"]

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--no-default-browser-check",
    "--hide-scrollbars",
    "--remote-debugging-address=127.0.0.1",
    "--remote-debugging-port=0",
)
POLL_S = 4.0  # between screenshots while waiting for the viewer
MIN_DATA_PNG_BYTES = 60_000  # the loading screen compresses to far less than a page of plots
STABLE_RATIO = 0.03  # two captures within 3 % in size: the viewer has settled


class SnapshotError(PpfcError):
    """The snapshot could not be taken (no Chromium, a server did not start, no data shown)."""


def find_chromium() -> str:
    """Path of a Chromium binary, or a :class:`SnapshotError` saying how to install one."""
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    raise SnapshotError(
        "snapshot needs Chromium and none is installed "
        f"(looked for {', '.join(CHROMIUM_NAMES)}); on Debian: "
        "apt-get update && apt-get install -y chromium"
    )


def snapshot(
    run_dir: Path,
    png: Path,
    *,
    width: int = 1600,
    height: int = 1000,
    wait_s: float = 90.0,
) -> Path:
    """Save a PNG of ``run_dir/recording.rrd`` in the Rerun web viewer's default layout.

    Args:
        run_dir: a run's output folder (or the ``.rrd`` file itself).
        png: the image to write (written to a temporary name, then renamed).
        width, height: the browser window in CSS pixels.
        wait_s: give up when the viewer shows no data after this many seconds.

    Returns:
        ``png``.
    """
    run_dir = Path(run_dir)
    rrd = run_dir if run_dir.suffix == ".rrd" else run_dir / "recording.rrd"
    if not rrd.is_file():
        raise SnapshotError(f"{rrd}: no recording (run `ppfc-mj run` without --no-record first)")
    chromium = find_chromium()
    try:
        import websockets  # noqa: F401
    except ImportError:
        raise SnapshotError(
            "snapshot needs the websockets package (a dependency of ppfc-mj): "
            "pip install 'websockets>=13'"
        ) from None
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    with ExitStack() as stack:
        work = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="ppfc-snapshot-")))
        web_port, grpc_port = _free_port(), _free_port()
        viewer = _start(
            [
                sys.executable, "-m", "rerun_cli", "--serve-web", "--bind", "127.0.0.1",
                "--web-viewer-port", str(web_port), "--port", str(grpc_port), str(rrd),
            ],
            work / "rerun.log",
        )  # fmt: skip
        stack.callback(_stop, viewer)
        _wait_http(f"http://127.0.0.1:{web_port}/", viewer, work / "rerun.log", timeout_s=30.0)
        profile = work / "chromium-profile"
        browser = _start(
            [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
             f"--window-size={width},{height}", "about:blank"],
            work / "chromium.log",
        )  # fmt: skip
        stack.callback(_stop, browser)
        devtools_port = _devtools_port(profile, browser, work / "chromium.log", timeout_s=30.0)
        proxy = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
        url = f"http://127.0.0.1:{web_port}/?url={urllib.parse.quote(proxy, safe='')}"
        image = asyncio.run(_capture(devtools_port, url, width, height, wait_s))
    tmp = png.with_name(png.name + ".tmp")
    tmp.write_bytes(image)
    os.replace(tmp, png)
    return png


# --- processes ---------------------------------------------------------------------------------


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _start(cmd: list[str], log: Path) -> subprocess.Popen:
    """Start ``cmd`` in its own process group (so its children stop with it)."""
    with open(log, "wb") as out:
        return subprocess.Popen(
            cmd, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            start_new_session=True,
        )  # fmt: skip


def _stop(proc: subprocess.Popen, grace_s: float = 5.0) -> None:
    """Stop the process group started with ``proc``: SIGTERM, then SIGKILL what is left."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    try:
        proc.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # children of the group that outlived the leader
    except ProcessLookupError:
        pass
    proc.wait()
    deadline = time.monotonic() + grace_s
    while time.monotonic() < deadline:  # until the group is gone
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)


def _tail(log: Path, n: int = 800) -> str:
    try:
        return log.read_text(errors="replace")[-n:]
    except OSError:
        return ""


def _wait_http(url: str, proc: subprocess.Popen, log: Path, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SnapshotError(f"rerun exited with code {proc.returncode}:\n{_tail(log)}")
        try:
            with urllib.request.urlopen(url, timeout=2.0):
                return
        except OSError:
            time.sleep(0.3)
    raise SnapshotError(f"the Rerun web viewer did not answer at {url} in {timeout_s:g} s")


def _devtools_port(profile: Path, proc: subprocess.Popen, log: Path, timeout_s: float) -> int:
    """Chromium writes the DevTools port it picked to ``DevToolsActivePort`` in its profile."""
    marker = profile / "DevToolsActivePort"
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SnapshotError(f"chromium exited with code {proc.returncode}:\n{_tail(log)}")
        try:
            first = marker.read_text().splitlines()[0]
            return int(first)
        except (OSError, IndexError, ValueError):
            time.sleep(0.2)
    raise SnapshotError(f"chromium opened no DevTools port in {timeout_s:g} s:\n{_tail(log)}")


# --- DevTools protocol -------------------------------------------------------------------------


class _Cdp:
    """The few DevTools calls we need, over one page's websocket."""

    def __init__(self, ws: Any) -> None:
        self._ws = ws
        self._next = 0

    async def call(self, method: str, **params: Any) -> dict[str, Any]:
        self._next += 1
        msg_id = self._next
        await self._ws.send(json.dumps({"id": msg_id, "method": method, "params": params}))
        while True:
            msg = json.loads(await self._ws.recv())
            if msg.get("id") == msg_id:
                if "error" in msg:
                    raise SnapshotError(f"DevTools {method}: {msg['error'].get('message')}")
                return msg.get("result", {})


def _page_ws_url(devtools_port: int) -> str:
    with urllib.request.urlopen(f"http://127.0.0.1:{devtools_port}/json/list", timeout=5) as r:
        targets = json.load(r)
    pages = [t for t in targets if t.get("type") == "page"]
    if not pages:
        raise SnapshotError("chromium has no page to drive")
    return str(pages[0]["webSocketDebuggerUrl"])


async def _capture(devtools_port: int, url: str, width: int, height: int, wait_s: float) -> bytes:
    from websockets.asyncio.client import connect

    async with connect(_page_ws_url(devtools_port), max_size=None) as ws:
        cdp = _Cdp(ws)
        await cdp.call(
            "Emulation.setDeviceMetricsOverride",
            width=width, height=height, deviceScaleFactor=1, mobile=False,
        )  # fmt: skip
        await cdp.call("Page.enable")
        await cdp.call("Page.navigate", url=url)
        deadline = time.monotonic() + wait_s
        previous = b""
        while time.monotonic() < deadline:
            await asyncio.sleep(POLL_S)
            shot = await cdp.call("Page.captureScreenshot", format="png")
            image = base64.b64decode(shot["data"])
            if _shows_data(previous, image):
                return image
            previous = image
    raise SnapshotError(
        f"the viewer showed no data within {wait_s:g} s (the wasm viewer takes 30-60 s on a CPU; "
        "try a larger wait_s)"
    )


def _shows_data(previous: bytes, image: bytes) -> bool:
    """Data drawn (a large PNG, the loading screen is small) and settled (same size as before)."""
    if len(image) < MIN_DATA_PNG_BYTES or not previous:
        return False
    return abs(len(image) - len(previous)) <= STABLE_RATIO * len(image)
