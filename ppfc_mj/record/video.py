"""An MP4 of a run: MuJoCo's own scene rendered offscreen from the run's logged poses.

The scene is the run's model (``ppfc_mj.sim.parts.make_scene``: drones, floor, obstacles, the
arena's cameras); each frame puts the logged poses (:class:`~ppfc_mj.record.flight.Flight`,
interpolated to the frame's time) into ``qpos``, runs MuJoCo's kinematics (no dynamics, no
second simulation) and renders with ``mujoco.Renderer``. Drawn over the model, as MuJoCo
decoration geoms: the leader's reference path (grey line), the safety spheres (radius ``d / 2``)
of the frame's closest pair, coloured as in the recording (green, orange below
``NEAR_FACTOR * d``, red below ``d``), and, with ``trail_s > 0``, each drone's last ``trail_s``
seconds of flight. Frames go to H.264 in MP4 through PyAV (``av``, the ``video`` extra).

Cameras (``camera``): ``chase`` follows the formation's centre and zooms with its spread;
``top`` looks straight down on the whole flight; ``fixed:NAME`` is the model's camera ``NAME``
(the arena has ``formation``, which tracks the formation's centre of mass).

Headless rendering needs an OpenGL backend: ``MUJOCO_GL=egl`` (set here when no display and no
``MUJOCO_GL`` is set) with Mesa's EGL (``apt-get install libegl1 libgl1-mesa-dri``), or
``MUJOCO_GL=osmesa`` (``libosmesa6``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ppfc_mj.errors import PpfcError
from ppfc_mj.record.flight import Flight

__all__ = [
    "VideoSpec",
    "VideoInfo",
    "VideoError",
    "render_video",
    "parse_size",
    "frame_times",
    "CAMERAS",
]

CAMERAS = ("chase", "top", "fixed:NAME")
CHASE_MIN_M = 2.5  # the chase camera's smallest distance to the formation's centre, m
CHASE_SMOOTH_S = 1.0  # the chase camera follows a moving average over this window, s


class VideoError(PpfcError):
    """A video cannot be made (bad camera, size, no OpenGL backend, unwritable file)."""


@dataclass(frozen=True)
class VideoSpec:
    """How to film a run: ``camera`` (see the module docstring), ``fps`` frames per second of
    simulated time, ``width`` x ``height`` pixels (even: H.264's 4:2:0), ``trail_s`` seconds of
    trail per drone (0: none)."""

    camera: str = "chase"
    fps: float = 30.0
    width: int = 1280
    height: int = 720
    trail_s: float = 0.0

    def check(self) -> None:
        if not (self.camera in ("chase", "top") or self.camera.startswith("fixed:")):
            raise VideoError(f"camera {self.camera!r}: use one of {', '.join(CAMERAS)}")
        if not (math.isfinite(self.fps) and 0 < self.fps <= 240):
            raise VideoError(f"fps {self.fps}: must be in (0, 240]")
        for name, v in (("width", self.width), ("height", self.height)):
            if v < 16 or v > 8192 or v % 2:
                raise VideoError(f"{name} {v}: must be an even number of pixels, 16 to 8192")
        if not (math.isfinite(self.trail_s) and self.trail_s >= 0):
            raise VideoError(f"trail {self.trail_s}: must be >= 0 s")


@dataclass(frozen=True)
class VideoInfo:
    """A written video: its file, frame times ``(F,)`` on the run's time line (s), size, rate."""

    path: Path
    times: np.ndarray
    width: int
    height: int
    fps: float

    @property
    def frames(self) -> int:
        return int(self.times.size)


def parse_size(text: str) -> tuple[int, int]:
    """``"1280x720"`` -> ``(1280, 720)``."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise VideoError(f"size {text!r}: expected WIDTHxHEIGHT, e.g. 1280x720") from None
    return w, h


def frame_times(flight: Flight, fps: float) -> np.ndarray:
    """Frame ``k`` at ``t0 + k / fps`` over the logged span: ``floor(duration fps) + 1`` frames."""
    if flight.t.size == 0:
        return np.zeros(0)
    count = int(math.floor(flight.duration * fps + 1e-9)) + 1
    return flight.t[0] + np.arange(count) / fps


def _gl_backend() -> None:
    """``MUJOCO_GL=egl`` where none is chosen and no display exists. MuJoCo picks its GL context
    from ``MUJOCO_GL`` when ``mujoco.rendering.classic.gl_context`` is imported (with ``import
    mujoco``, usually long before a video, perhaps before ``MUJOCO_GL`` was set): that module is
    reloaded whenever it was loaded for another backend than ``MUJOCO_GL`` names now."""
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"
    want = os.environ.get("MUJOCO_GL", "").lower().strip()
    import importlib

    from mujoco.rendering.classic import gl_context

    if getattr(gl_context, "_MUJOCO_GL", want) != want:
        importlib.reload(gl_context)


def _renderer(model: Any, spec: VideoSpec) -> Any:
    import mujoco

    g = model.vis.global_
    g.offwidth, g.offheight = max(g.offwidth, spec.width), max(g.offheight, spec.height)
    try:
        return mujoco.Renderer(model, spec.height, spec.width, max_geom=20000)
    except Exception as exc:  # MuJoCo raises plain errors for a missing GL library
        backend = os.environ.get("MUJOCO_GL", "the default (glfw)")
        raise VideoError(
            f"cannot render offscreen with MUJOCO_GL={backend}: {exc}. Headless: install Mesa's "
            "EGL (apt-get install libegl1 libgl1-mesa-dri) and set MUJOCO_GL=egl, or OSMesa "
            "(apt-get install libosmesa6) and set MUJOCO_GL=osmesa"
        ) from None


def render_video(
    scene: Any, flight: Flight, path: Path, spec: VideoSpec, *, progress: bool = False
) -> VideoInfo:
    """Render ``flight`` in ``scene`` (a :class:`~ppfc_mj.world.scene.Scene` of the run) to an
    MP4 at ``path`` (written as ``NAME.tmp.mp4``, renamed once complete).

    Raises:
        VideoError: a bad ``spec``, no OpenGL backend, no such camera, an unwritable file.
    """
    spec.check()
    if flight.t.size == 0:
        raise VideoError("the run logged no samples: nothing to film")
    _gl_backend()
    import mujoco

    from ppfc_mj.record.encode import Mp4Writer
    from ppfc_mj.record.overlay import Overlay

    model, data = scene.model, scene.data
    camera = _camera(model, flight, spec)
    renderer = _renderer(model, spec)
    times = frame_times(flight, spec.fps)
    positions, quats = flight.at(times)
    centre = _smoothed_centre(positions, spec.fps)
    spread = _smoothed_spread(positions, centre, spec.fps)
    overlay = Overlay(flight, spec.trail_s)
    qpos = data.qpos.reshape(-1, 7) if data.qpos.size == 7 * flight.n_drones else None
    if qpos is None:
        raise VideoError(f"the scene has {data.qpos.size} qpos, not 7 per drone")
    bar = _bar(len(times), path.name) if progress else None
    path = Path(path)
    try:
        with Mp4Writer(path, spec.width, spec.height, spec.fps) as out:
            for k, t in enumerate(times):
                qpos[:, :3], qpos[:, 3:] = positions[k], quats[k]
                mujoco.mj_kinematics(model, data)
                mujoco.mj_comPos(model, data)
                mujoco.mj_camlight(model, data)
                if isinstance(camera, mujoco.MjvCamera) and spec.camera == "chase":
                    camera.lookat[:] = centre[k]
                    camera.distance = max(CHASE_MIN_M, 3.0 * spread[k] + 4 * flight.safety_distance)
                renderer.update_scene(data, camera=camera)
                overlay.draw(renderer.scene, t, positions[k])
                out.write(renderer.render())
                if bar is not None:
                    bar.update(1)
    finally:
        renderer.close()
        if bar is not None:
            bar.close()
    return VideoInfo(path, times, spec.width, spec.height, spec.fps)


def _camera(model: Any, flight: Flight, spec: VideoSpec) -> Any:
    """The model camera's name for ``fixed:NAME``, else a free ``MjvCamera``."""
    import mujoco

    if spec.camera.startswith("fixed:"):
        name = spec.camera.split(":", 1)[1]
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name) < 0:
            names = [model.camera(i).name for i in range(model.ncam)]
            raise VideoError(f"camera {spec.camera!r}: the model has {', '.join(names) or 'none'}")
        return name
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.azimuth, cam.elevation = model.vis.global_.azimuth, model.vis.global_.elevation
    if spec.camera == "top":
        pos = flight.position.reshape(-1, 3)
        pos = pos[np.all(np.isfinite(pos), axis=1)]
        lo, hi = pos.min(axis=0), pos.max(axis=0)
        half = max(hi[0] - lo[0], (hi[1] - lo[1]) * spec.width / spec.height) / 2 + 0.5
        fovy = math.radians(float(model.vis.global_.fovy))
        cam.lookat[:] = (lo + hi) / 2
        cam.distance = half / math.tan(fovy / 2) * spec.height / spec.width + (hi[2] - lo[2])
        cam.elevation, cam.azimuth = -90.0, 90.0
    return cam


def _moving_average(values: np.ndarray, fps: float) -> np.ndarray:
    """Centred moving average over ``CHASE_SMOOTH_S`` along axis 0 (edges: the shorter window)."""
    k = max(1, int(round(CHASE_SMOOTH_S * fps)))
    pad = [(k // 2, k - 1 - k // 2)] + [(0, 0)] * (values.ndim - 1)
    padded = np.pad(values, pad, mode="edge")
    c = np.cumsum(np.concatenate([np.zeros_like(padded[:1]), padded]), axis=0)
    return (c[k:] - c[:-k]) / k


def _smoothed_centre(positions: np.ndarray, fps: float) -> np.ndarray:
    centre = np.nanmean(positions, axis=1)
    return _moving_average(np.nan_to_num(centre), fps)


def _smoothed_spread(positions: np.ndarray, centre: np.ndarray, fps: float) -> np.ndarray:
    """The formation's radius about its centre per frame, smoothed, m."""
    radius = np.nanmax(np.linalg.norm(positions - centre[:, None], axis=-1), axis=1)
    return _moving_average(np.nan_to_num(radius), fps)


def _bar(total: int, name: str) -> Any:
    import sys

    from tqdm import tqdm

    return tqdm(total=total, desc=f"rendering {name}", unit="frame", leave=False, file=sys.stderr)
