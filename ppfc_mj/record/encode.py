"""Frames to an MP4 file (H.264, 4:2:0) with PyAV, and back (for checks and the recording)."""

from __future__ import annotations

import os
from fractions import Fraction
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from ppfc_mj.errors import PpfcError

__all__ = ["Mp4Writer", "EncodeError", "read_frames", "write_poster", "CODEC"]

CODEC = "libx264"  # H.264: what Rerun's video asset and every player decode
CRF = "23"  # x264's constant quality (lower: better, larger)


class EncodeError(PpfcError):
    """The video cannot be encoded or written."""


def _av() -> Any:
    try:
        import av
    except ImportError:
        raise EncodeError(
            "videos need PyAV: pip install 'ppfc-mj[video]' (or pip install av)"
        ) from None
    return av


class Mp4Writer:
    """``with Mp4Writer(path, w, h, fps) as out: out.write(rgb)``: frame ``k`` at ``k / fps``.
    Written to ``NAME.tmp.mp4`` and renamed over ``path`` only when the block ends without an
    error (an error or Ctrl-C leaves no file under the final name)."""

    def __init__(self, path: Path, width: int, height: int, fps: float) -> None:
        av = _av()
        self.path = Path(path)
        self.tmp = self.path.with_name(self.path.stem + ".tmp.mp4")
        try:
            self.container = av.open(str(self.tmp), mode="w", format="mp4")
        except OSError as exc:
            raise EncodeError(f"{self.path}: cannot write the video: {exc.strerror}") from None
        rate = Fraction(fps).limit_denominator(1001)
        self.stream = s = self.container.add_stream(CODEC, rate=rate)
        s.width, s.height, s.pix_fmt = width, height, "yuv420p"
        s.codec_context.time_base = 1 / rate
        s.options = {"crf": CRF, "preset": "veryfast", "bf": "0"}  # no B-frames: plain decode
        self.frames = 0
        self._frame_type = av.VideoFrame

    def write(self, rgb: np.ndarray) -> None:
        frame = self._frame_type.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        frame.pts = self.frames
        self.frames += 1
        self.container.mux(self.stream.encode(frame))

    def __enter__(self) -> Mp4Writer:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            if kind is None:
                self.container.mux(self.stream.encode(None))  # flush the encoder
            self.container.close()
        finally:
            if kind is None:
                os.replace(self.tmp, self.path)
            else:
                self.tmp.unlink(missing_ok=True)


def read_frames(path: Path) -> tuple[list[np.ndarray], list[float]]:
    """Every frame of a video as RGB arrays, with its presentation time (s)."""
    av = _av()
    frames, times = [], []
    with av.open(str(path)) as container:
        for frame in container.decode(video=0):
            frames.append(frame.to_ndarray(format="rgb24"))
            times.append(float(frame.time))
    return frames, times


def write_poster(video: Path, png: Path, time_s: float | None = None) -> float:
    """The frame of ``video`` nearest ``time_s`` (None: the middle frame) as a PNG at ``png``
    (matplotlib writes it); returns the frame's time (s).

    Raises:
        EncodeError: the video cannot be read or the PNG written.
    """
    from matplotlib import image

    frames, times = read_frames(video)
    if not frames:
        raise EncodeError(f"{video}: no frames")
    k = len(frames) // 2 if time_s is None else int(np.argmin(np.abs(np.array(times) - time_s)))
    try:
        image.imsave(png, frames[k])
    except OSError as exc:
        raise EncodeError(f"{png}: cannot write the poster frame: {exc.strerror}") from None
    return times[k]
