"""A run's video in its recording: Rerun's video asset, one frame reference per frame on the
run's time line, so that the viewer plays the video in sync with the plots."""

from __future__ import annotations

import numpy as np
import rerun as rr

from ppfc_mj.record.layout import TIMELINE
from ppfc_mj.record.video import VideoInfo

__all__ = ["VIDEO_PATH", "log_video"]

VIDEO_PATH = "/video"


def log_video(rec: rr.RecordingStream, video: VideoInfo) -> None:
    """``/video``: the MP4 as a static ``AssetVideo`` and, on ``sim_time`` at each frame's time,
    a ``VideoFrameReference`` to that frame's presentation time in the file."""
    asset = rr.AssetVideo(path=video.path)
    rec.log(VIDEO_PATH, asset, static=True)
    frame_ns = np.asarray(asset.read_frame_timestamps_nanos(), dtype=np.int64)
    times = np.asarray(video.times, dtype=float)[: frame_ns.size]
    ns = np.rint(times * 1e9).astype("timedelta64[ns]")  # as the recording's other series
    rec.send_columns(
        VIDEO_PATH,
        indexes=[rr.TimeColumn(TIMELINE, duration=ns)],
        columns=rr.VideoFrameReference.columns_nanos(frame_ns[: times.size]),
    )
