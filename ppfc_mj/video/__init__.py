"""``ppfc-mj video``: an MP4 of a run, rendered by MuJoCo from the run's logged poses.

:mod:`ppfc_mj.record.video` renders and encodes; :mod:`.film` films a run folder (its
``recording.rrd`` and ``scenario.yaml``: no second simulation) or a result, and logs the video
into the recording; :mod:`.command` is ``ppfc-mj video`` and the video options of ``ppfc-mj run``.
"""

from ppfc_mj.video.command import (
    COMMAND,
    DESCRIPTION,
    EPILOG,
    HELP,
    add_arguments,
    add_video_options,
    add_watch_options,
    film_for_run,
    live_for_run,
    run_from_args,
    run_video_spec,
    video_spec,
)

__all__ = [
    "COMMAND",
    "HELP",
    "DESCRIPTION",
    "EPILOG",
    "add_arguments",
    "add_video_options",
    "add_watch_options",
    "run_from_args",
    "video_spec",
    "run_video_spec",
    "live_for_run",
    "film_for_run",
]
