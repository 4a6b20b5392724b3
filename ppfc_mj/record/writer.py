"""The Rerun recording of a run: ``recording.rrd``, logged from the result arrays afterwards.

Everything is on the ``sim_time`` timeline (a duration, one row per logged sample); styling is
static. Entity tree::

    /world/drone{i}                    Transform3D (world frame), body arms + rotor discs (static)
    /world/drone{i}/safety             sphere of radius d/2, coloured by the distance margin
    /world/drone{i}/label              the drone's number, above its sphere (static)
    /world/trails/drone{i}             the drone's position, one point per sample (trail)
    /world/reference                   the reference X_Ld, one point per sample (the lookahead)
    /world/reference/path              the whole reference path, one line strip (static)
    /world/slots                       the formation slots X_Ld + h_i
    /distance/drone{i}-drone{j}        inter-drone distance; /distance/safety, /distance/minimum
    /distance/nearest                  (more than 16 drones) each drone's nearest-neighbour distance
    /funnel/drone{i}/{x,y,z}           formation error E with its funnel +-rho
    /transformed_error/drone{i}        eps, per axis
    /observer/drone{i}/{position,attitude}   D_hat beside the true composite disturbance (where the
                                       controller has observers; networks and eps likewise)
    /network/drone{i}/{position,attitude}                    RBF network outputs
    /attitude/drone{i}                  roll, pitch, yaw beside their desired values, degrees
    /rotors/drone{i}, .../limits/{min,max}   rotor thrusts beside commands, and the limits
    /u1/drone{i}                        collective thrust U1
    /telemetry/<name>/drone{i}          a controller's own telemetry (PID integral, SMC sliding...)
    /truth/<name>/drone{i}              the world's truth: wind, downwash, message age (if any)
    /run/status, /run/summary, /run/scenario, /run/events    text
    /video                              the run's MP4 (``run --video``), frames on sim_time

Pairs: up to 16 drones every pair has its ``/distance/drone{i}-drone{j}``. In larger formations
(``n (n - 1) / 2`` series would dominate the file: 32,640 at 256 drones) the logged pairs are
each drone's 4 nearest drones at ``t = 0`` and each drone's closest approach over the run
(physics rate), at most 5 n pairs; ``/distance/nearest`` then has every drone's
nearest-neighbour distance, and ``/run/status`` states the rule with its numbers. What the
default blueprint shows of them: :mod:`ppfc_mj.record.layout`, :mod:`ppfc_mj.record.blueprint`.

Two drones touch their safety spheres exactly when their distance equals the safety distance d.
A sphere is green while the drone's nearest neighbour is farther than ``NEAR_FACTOR * d``, orange
below that, red below ``d``.

How (it has to be cheap next to a fast simulation): the component arrays are built in Arrow
straight from the result arrays and go to Rerun as a few record batches, each cut into one chunk
per entity by Rerun itself (:mod:`ppfc_mj.record.columns`), instead of one ``log`` /
``send_columns`` call per entity and component with Rerun's per-call Python conversions. The
blueprint goes first (a viewer streaming the file applies it from the start), then the data in
groups, each sent as soon as it is built so that Rerun's writer thread encodes one group while
Python builds the next; before a group is sent, the one before it is flushed to the file, so
that at most two groups are in memory (a long flight's recording is written group by group, not
queued whole). The file is written to ``NAME.tmp`` and renamed over ``NAME`` only once
complete: Rerun's writer thread only logs its own write errors (a full disk: "No space left on
device" on stderr, the file cut short), so the file is checked before the rename: it must end
with the RRD footer Rerun writes last (:func:`rrd_complete`); one that does not raises
:class:`RecordingError` with the space left, and the cut file is removed.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import struct
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from ppfc_mj.analysis.verdict import verdict_words
from ppfc_mj.errors import PpfcError
from ppfc_mj.record.blueprint import default_blueprint
from ppfc_mj.record.columns import ColumnSet, strings
from ppfc_mj.record.layout import (
    NEAR_FACTOR,
    TIMELINE,
    RecordingPlan,
    drone_path,
    pair_path,
    plan_recording,
)
from ppfc_mj.record.scene3d import log_margins, log_world
from ppfc_mj.record.series import log_distances, log_drone_series
from ppfc_mj.record.style import Sets
from ppfc_mj.record.video import VideoInfo
from ppfc_mj.record.video_asset import log_video
from ppfc_mj.sim.result import RunResult

__all__ = [
    "write_recording",
    "save_rrd",
    "default_blueprint",
    "recording_id",
    "scenario_recording_id",
    "APPLICATION_ID",
    "RecordingError",
    "check_room",
    "rrd_complete",
    "TIMELINE",
    "NEAR_FACTOR",
    "drone_path",
    "pair_path",
]

APPLICATION_ID = "ppfc-mj"
SENDS_PER_RUN = 16  # the drones' series go to Rerun in up to this many groups (it encodes one
# group while Python builds the next)


class RecordingError(PpfcError):
    """The recording cannot be written."""


def recording_id(result: RunResult) -> uuid.UUID:
    """Deterministic: the same scenario text, seed and duration give the same recording id."""
    return scenario_recording_id(result.scenario)


def scenario_recording_id(s: Any) -> uuid.UUID:
    """:func:`recording_id` of a run of scenario ``s`` (known before the run: a live stream's)."""
    text = hashlib.sha256(s.source_text.encode()).hexdigest()[:16]
    return uuid.uuid5(uuid.NAMESPACE_URL, f"ppfc-mj/{s.name}/seed{s.seed}/{s.duration}/{text}")


def write_recording(
    result: RunResult,
    path: Path,
    summary: dict[str, Any] | None = None,
    video: VideoInfo | None = None,
) -> Path:
    """Write ``result`` as a Rerun recording with its default blueprint; return ``path``.

    Written to ``path.name + ".tmp"`` and renamed over ``path`` once complete: an error (or
    Ctrl-C) part-way leaves no file under the final name. A partial run (``result.partial``) is
    recorded with what it has and marked ``PARTIAL`` in ``/run/status`` and the recording name.

    Args:
        result: the run (arrays at the scenario's logging rate).
        path: the ``.rrd`` file to write.
        summary: the run's metrics; defaults to ``result.summary``.
        video: the run's video (:func:`ppfc_mj.record.video.render_video`), logged under
            ``/video`` on the time line and shown in the 3D view's second tab.
    """
    summary = result.summary if summary is None else summary
    s = result.scenario
    plan = plan_recording(result, summary)
    title = f"{s.name} (seed {s.seed})" + (" PARTIAL" if result.partial else "")
    return save_rrd(
        path, recording_id(result),
        default_blueprint(result, summary, plan, video=video is not None), title,
        lambda rec: _log_all(rec, result, summary, plan, video),
    )  # fmt: skip


def save_rrd(
    path: Path,
    rid: uuid.UUID,
    blueprint: Any,
    title: str,
    send: Callable[[rr.RecordingStream], None],
) -> Path:
    """A recording file written safely: ``path.name + ".tmp"`` first, renamed over ``path`` once
    complete, so that an error (or Ctrl-C) part-way leaves no file under the final name.

    Args:
        path: the ``.rrd`` file; rid: the recording id; blueprint: its default blueprint;
        title: the recording's name; send: ``send(rec)`` sends every chunk to ``rec``.

    Raises:
        RecordingError: the file cannot be written.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    check_room(path)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=rid)
    try:
        # The blueprint ahead of everything in the file: a viewer streaming the file applies it
        # from the start (one arriving after the recording would find a blueprint made by the
        # viewer's heuristics already active).
        rec.save(tmp, default_blueprint=blueprint)
        rec.send_recording_name(title)
        send(rec)
        rec.disconnect()  # flushes everything to the file, then closes it
        if not rrd_complete(tmp):
            raise RecordingError(f"{path}: cannot write the recording: {_why_cut(tmp)}")
        os.replace(tmp, path)
    except BaseException as exc:
        why = _why_cut(tmp) if isinstance(exc, Exception) else ""
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        if isinstance(exc, RecordingError):
            raise
        if isinstance(exc, OSError):
            raise RecordingError(f"{path}: cannot write the recording: {exc}") from exc
        if why.startswith("no space left"):  # Rerun's own error about its failed file sink
            raise RecordingError(f"{path}: cannot write the recording: {why}") from exc
        raise
    return path


OPEN_ROOM_BYTES = 1 << 20
"""Free space a recording needs before Rerun opens its file: Rerun 0.41 writes the blueprint
inside ``save()`` itself and, on a full disk there, blocks for good (its writer thread, later,
only logs the error and stops: :func:`rrd_complete` catches that)."""


def check_room(path: Path) -> None:
    """Refuse (``RecordingError``) a recording whose folder has less than
    :data:`OPEN_ROOM_BYTES` free: the disk filled after the run's own check."""
    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:
        return  # a folder that does not exist: Rerun's own error says so
    if free < OPEN_ROOM_BYTES:
        raise RecordingError(
            f"{path}: cannot write the recording: no space left on the device "
            f"({free / (1 << 20):.2f} MiB free; Rerun needs {OPEN_ROOM_BYTES >> 20} MiB to open "
            "the file)"
        )


_FOOTER = b"RRF2FOOT"  # what Rerun (0.41) writes last in an .rrd file: magic, then a u32 version
_FOOTER_TAIL = 8 + 8 + 4 + len(_FOOTER) + 4  # footer offset u64, length u64, checksum, magic, u32


def rrd_complete(path: Path) -> bool:
    """Whether ``path`` is a whole ``.rrd`` file: it ends with Rerun's footer, whose offset and
    length account for the file's size (a file cut by a full disk, or by a writer that stopped,
    does not)."""
    try:
        n = os.path.getsize(path)
        if n < _FOOTER_TAIL:
            return False
        with open(path, "rb") as f:
            f.seek(n - _FOOTER_TAIL)
            tail = f.read(_FOOTER_TAIL)
    except OSError:
        return False
    offset, length = struct.unpack("<QQ", tail[:16])
    return tail[20:28] == _FOOTER and offset + length + _FOOTER_TAIL == n


def _why_cut(tmp: Path) -> str:
    """Why Rerun's writer stopped short, in words (a full disk, else unknown)."""
    try:
        cut = os.path.getsize(tmp)
        free = shutil.disk_usage(tmp.parent).free
    except OSError:
        return "the file was not written (the folder is not writable?)"
    if free < (1 << 20):
        return (f"no space left on the device ({free / (1 << 20):.1f} MiB free; the file was cut "
                f"at {cut / (1 << 20):.1f} MiB and removed)")  # fmt: skip
    return f"Rerun's writer stopped at {cut / (1 << 20):.1f} MiB (see its message above)"


def _log_all(
    rec: rr.RecordingStream,
    result: RunResult,
    summary: dict[str, Any],
    plan: RecordingPlan | None = None,
    video: VideoInfo | None = None,
    *,
    skip: frozenset[str] = frozenset(),
) -> None:
    """Build the entities' columns group by group, each group sent as soon as it is built: Rerun
    encodes and writes one group (its own thread) while Python builds the next. ``skip``:
    entities whose ``sim_time`` series were sent already (a live stream's), left out of the
    series here (their styling, two-point lines and static parts are sent)."""
    plan = plan_recording(result, summary) if plan is None else plan
    t = np.asarray(result.t, dtype=float)
    series = ColumnSet(TIMELINE, t).index
    ends = ColumnSet(TIMELINE, t[[0, -1]] if t.size else t).index  # two-point lines: first to last

    def group() -> Sets:
        rows = ColumnSet(TIMELINE, series, skip=skip)
        return Sets(ColumnSet(TIMELINE), rows, ColumnSet(TIMELINE, ends))

    sets = group()
    _log_documents(sets, result, summary, plan)
    _log_events(sets, result)
    log_world(sets, result, plan)
    log_margins(sets, result, plan)
    rec.send_chunks(sets.chunks())
    n = result.n_drones
    step = max(1, n // SENDS_PER_RUN)
    for lo in range(0, n, step):
        sets = group()
        log_drone_series(sets, result, range(lo, min(n, lo + step)))
        chunks = sets.chunks()
        rec.flush()  # the group before is written: at most two groups in memory (long flights)
        rec.send_chunks(chunks)
    sets = group()  # a small group last: little left to encode once Python is done
    log_distances(sets, result, summary, plan)
    rec.send_chunks(sets.chunks())
    if video is not None:
        log_video(rec, video)


# --- text --------------------------------------------------------------------------------------


def _log_documents(
    sets: Sets, result: RunResult, summary: dict[str, Any], plan: RecordingPlan
) -> None:
    md, static = "text/markdown", sets.static
    status = _status_text(result, summary, plan)
    static.add_archetype("/run/status", rr.TextDocument(status, media_type=md))
    summary_md = "```json\n" + json.dumps(summary, indent=2, default=str) + "\n```"
    static.add_archetype("/run/summary", rr.TextDocument(summary_md, media_type=md))
    source = result.scenario.source_text or "(scenario built in code: no source text)"
    scenario_md = f"```yaml\n{source}\n```"
    static.add_archetype("/run/scenario", rr.TextDocument(scenario_md, media_type=md))


def _status_text(
    result: RunResult, summary: dict[str, Any], plan: RecordingPlan | None = None
) -> str:
    """The markdown shown first: the verdict and why (``PARTIAL: reason`` for partial runs)."""
    lines = []
    if result.partial:
        lines.append(f"# PARTIAL: {result.reason or result.status}\n")
    verdict, because = verdict_words(summary, result.scenario.expect)
    lines.append(f"## {verdict}\n")
    if because:
        lines.append(f"*{because}*\n")
    sim = summary.get("simulated_s") or 0.0
    lines.append(
        f"**{summary.get('scenario')}**, seed {summary.get('seed')}: status "
        f"**{summary.get('status')}**, {sim:.2f} s of {summary.get('duration_s')} s simulated\n"
    )
    d_safe = summary.get("safety_distance_m")
    d_min = summary.get("min_distance_m")
    if d_min is not None:
        pair = summary.get("min_distance_pair") or ("?", "?")
        ok = "ok" if d_min >= d_safe else "**BELOW**"
        lines.append(
            f"- minimum distance **{d_min:.3f} m** (drone{pair[0]}-drone{pair[1]} at "
            f"t = {summary.get('min_distance_time_s', 0.0):.2f} s): {ok} the safety distance "
            f"{d_safe:g} m"
        )
    ratio = summary.get("max_funnel_ratio")
    breaches = summary.get("funnel_breaches", 0)
    lines.append(
        f"- funnels: max |E|/rho = {ratio:.3f}, {breaches} breach(es)"
        if ratio is not None
        else f"- funnels: {breaches} breach(es)"
    )
    lines.append(f"- drone-drone contacts: {summary.get('collisions', 0)}")
    cert = summary.get("a_priori_certificate") or {}
    if cert:
        lines.append(f"- safety from the funnels alone (a-priori certificate): {cert['in_words']}")
    if plan is not None:
        lines += plan.describe()
    return "\n".join(lines)


_LEVELS = {"funnel_breach": "WARN", "fault": "WARN"}
"""Text-log level of each kind of event (others: ``ERROR``, a contact or the run diverging). A
rotor fault is what the scenario asked the formation to fly through: a warning, like a breach
of a funnel, never an error of the run."""


def _log_events(sets: Sets, result: RunResult) -> None:
    """``/run/events``: the partial marker (static) and the safety events at their times."""
    if result.partial:
        marker = rr.TextLog(f"PARTIAL: {result.reason}", level="ERROR")
        sets.static.add_archetype("/run/events", marker)
    if not result.events:
        return
    events = sorted(result.events, key=lambda e: e.time_s)
    cols = ColumnSet(TIMELINE, np.array([e.time_s for e in events], dtype=float))
    cols.add_instances(
        "/run/events",
        rr.TextLog.descriptor_text(),
        strings(f"{e.kind}: {e.detail}" for e in events),
    )
    levels = (_LEVELS.get(e.kind, "ERROR") for e in events)
    cols.add_instances("/run/events", rr.TextLog.descriptor_level(), strings(levels))
    sets.extra += cols.chunks()
