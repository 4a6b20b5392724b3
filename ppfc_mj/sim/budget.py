"""What a run will cost, known before it starts: peak memory, result size, rough time.

:func:`estimate` reads only the :class:`~ppfc_mj.runspec.RunSpec` (nothing is allocated); the CLI
prints it (``validate``, ``run``) and refuses a run whose estimated peak memory exceeds the
memory the machine has available, or ``--max-memory`` (:func:`check_fits`), naming what would
make it fit.

The model: the result arrays are one float64 row per logged sample, ``(n_rows, n, width)``
(``width`` values per drone: :data:`~ppfc_mj.sim.result.PLANT_SERIES` and the controller's
telemetry); everything else grows like the drones (the MuJoCo model, the buffers, the static
parts of the recording) or, for the a-priori certificate, a few numbers per pair. Peak memory
is ``MEM_BASE + MEM_PER_DRONE n + LOG_FACTOR log`` (plus ``REC_BASE + REC_PER_DRONE n +
REC_GROUP_COPIES log / groups`` with the recording: it holds about two of its groups of drones
at once, and a few drones make few, large groups). The constants are fitted, with a margin, to
the peak resident memory of ``ppfc-mj run`` on the reference machine (2 cores; 64, 256 and 1024
drones, 0.5 to 20 s, with and without the recording; 4 drones for an hour, ``soak.py``);
``python benchmarks/bench_scale.py`` measures them again and prints each estimate beside the
measurement. The time is the closed loop's cost per physics step
measured by ``ppfc-mj bench`` (``benchmarks/results/speed.json``) times the steps, plus the
scene build and the recording: a rough figure, right to within a factor of about two.

Disk: :func:`check_disk` refuses a run whose outputs (the recording's estimated size, plus
:data:`DISK_MARGIN` for the summary and the scenario) would not fit in the space free on the
output folder's file system (:func:`free_disk`), with the same kind of one-line refusal naming
what fits. Any command that writes a file whose size it can estimate calls it before the work.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

from ppfc_mj.control.base import controller_class
from ppfc_mj.errors import PpfcError
from ppfc_mj.runspec import RunSpec
from ppfc_mj.sim.result import series_shapes

__all__ = [
    "Estimate",
    "estimate",
    "available_memory",
    "parse_size",
    "check_fits",
    "free_disk",
    "check_disk",
    "DISK_MARGIN",
    "BudgetError",
]

MiB = 1 << 20
MEM_BASE = 200 * MiB  # Python, numpy, MuJoCo, numba and the loaded kernel
MEM_PER_DRONE = int(0.26 * MiB)  # model, data, buffers, topology and certificate shares
REC_BASE, REC_PER_DRONE = 120 * MiB, int(0.30 * MiB)  # the recording's static parts
REC_GROUPS = 16  # ppfc_mj.record.writer.SENDS_PER_RUN: the drones' series go in this many groups
REC_GROUP_COPIES = 2.75  # groups' worth of the log held while recording: the group being encoded,
# the next one built, their Arrow columns (benchmarks/soak.py: 4 drones for 3600 s, one drone a
# group, peaked 0.6 x the log above the other terms: 2.4 groups; 2.75 leaves a margin)
LOG_FACTOR = 1.35  # the log, the summary's temporaries and the recording's columns
RRD_PER_DRONE, RRD_PER_LOG = int(0.07 * MiB), 1.2  # recording.rrd on disk
# Closed loop per physics step, us: a + b n + c n^2 (ppfc-mj bench, 2-core reference machine).
STEP_US = {
    ("numba", "wrench"): (5.0, 2.2, 0.0),
    ("numba", "actuators"): (5.0, 2.5, 0.075),
    ("numpy", "wrench"): (700.0, 10.0, 0.004),
    ("numpy", "actuators"): (700.0, 12.0, 0.079),
}
BUILD_S = (1.2, 1.0e-5)  # scene build and kernel load: a + c n^2 s
RECORD_S = (0.004, 0.01)  # recording: per drone, per MiB of log, s


class BudgetError(PpfcError):
    """A run that would not fit: the estimate and what to change (one line)."""


@dataclass(frozen=True)
class Estimate:
    """The estimated cost of one run (bytes and seconds)."""

    n_drones: int
    rows: int
    row_bytes: int
    recording: bool
    peak_bytes: int
    log_bytes: int  # the result arrays in memory
    recording_bytes: int  # recording.rrd on disk (0 without the recording)
    simulate_s: float
    other_s: float  # scene build, kernel load, recording

    @property
    def total_s(self) -> float:
        return self.simulate_s + self.other_s

    def describe(self) -> str:
        """One line: ``peak memory ~1.6 GiB, result 540 MiB (...), recording ~..., time ~...``."""
        rec = f", recording ~{size(self.recording_bytes)}" if self.recording else ""
        return (
            f"peak memory ~{size(self.peak_bytes)}, result {size(self.log_bytes)} "
            f"({self.rows:,} rows x {size(self.row_bytes)}){rec}, time ~{duration(self.total_s)} "
            f"({duration(self.simulate_s)} simulating)"
        )


def _width(spec: RunSpec) -> int:
    """Logged values per drone and row."""
    widths = controller_class(spec.controller_kind).telemetry_widths
    shapes = series_shapes(1, widths, spec.world_series, spec.estimator is not None)
    return sum(w for _, w in shapes.values())


def _group_share(n: int) -> float:
    """The share of the log one recording group holds (``max(1, n // REC_GROUPS)`` drones)."""
    return max(1, n // REC_GROUPS) / max(n, 1)


def _recording_extra(n: int, log_bytes: float = 0.0) -> int:
    """What the recording adds to the peak of ``n`` drones with ``log_bytes`` of results."""
    return int(REC_BASE + REC_PER_DRONE * n + REC_GROUP_COPIES * _group_share(n) * log_bytes)


def _log_factor(n: int, recording: bool) -> float:
    """Peak bytes per byte of log: the log itself and what the summary and recording build."""
    return LOG_FACTOR + (REC_GROUP_COPIES * _group_share(n) if recording else 0.0)


def _peak(n: int, log_bytes: float, recording: bool) -> float:
    """The model's peak memory of ``n`` drones and ``log_bytes`` of results, bytes."""
    fixed = MEM_BASE + MEM_PER_DRONE * n + (_recording_extra(n) if recording else 0)
    return fixed + _log_factor(n, recording) * log_bytes


def estimate(spec: RunSpec, *, recording: bool = True) -> Estimate:
    """The cost of running ``spec`` (see the module docstring for the model)."""
    n, tm = spec.n_drones, spec.timing
    row_bytes = 8 * n * _width(spec)
    log = tm.n_rows * row_bytes
    s = spec.scenario
    backend = "numpy" if spec.estimator is not None else s.controller.backend  # the estimator's
    a, b, c = STEP_US[(backend, s.physics.rotor_route)]
    simulate = tm.n_steps * (a + b * n + c * n * n) * 1e-6
    other = BUILD_S[0] + BUILD_S[1] * n * n
    if recording:
        other += RECORD_S[0] * n + RECORD_S[1] * log / MiB
    return Estimate(
        n_drones=n,
        rows=tm.n_rows,
        row_bytes=row_bytes,
        recording=recording,
        peak_bytes=int(_peak(n, log, recording)),
        log_bytes=log,
        recording_bytes=int(RRD_PER_DRONE * n + RRD_PER_LOG * log) if recording else 0,
        simulate_s=simulate,
        other_s=other,
    )


def available_memory() -> int | None:
    """Bytes the machine can give a new process now (``MemAvailable``), ``None`` if unknown."""
    try:
        text = Path("/proc/meminfo").read_text()
        m = re.search(r"^MemAvailable:\s+(\d+) kB", text, re.MULTILINE)
        if m:
            return int(m.group(1)) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


_UNITS = {"": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}


def parse_size(text: str) -> int:
    """``"3G"``, ``"512M"``, ``"1.5GiB"``, ``"2000000000"`` -> bytes (binary units).

    Raises:
        ValueError: not a size.
    """
    m = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*([KMGT]?)(?:i?B)?\s*", text, re.IGNORECASE)
    if not m or float(m.group(1)) <= 0:
        raise ValueError(f"not a memory size: {text!r} (use e.g. 3G, 512M)")
    return int(float(m.group(1)) * _UNITS[m.group(2).upper()])


def size(n_bytes: float) -> str:
    """Bytes in binary units, three significant digits: ``1.54 TiB``."""
    for unit, scale in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n_bytes >= scale:
            v = n_bytes / scale
            return f"{v:.0f} {unit}" if v >= 100 else f"{v:.3g} {unit}"
    return f"{int(n_bytes)} B"


def duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s" if seconds >= 10 else f"{seconds:.1f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def check_fits(spec: RunSpec, est: Estimate, limit: int, limit_name: str) -> None:
    """Raise :class:`BudgetError` when ``est`` needs more than ``limit`` bytes.

    The message names the scenario file, the estimate, the limit and what fits: the longest
    duration, the highest logging rate and the most drones that would.
    """
    if est.peak_bytes <= limit:
        return
    s = spec.scenario
    room = (limit - _peak(est.n_drones, 0, est.recording)) / _log_factor(est.n_drones,
                                                                        est.recording)  # fmt: skip
    hints = []
    if room > est.row_bytes:
        rows = int(room // est.row_bytes)
        seconds = (rows - 1) / s.logging.rate
        if seconds >= s.physics.timestep:
            hints.append(f"--set duration={_floor(seconds)}")
        rate = _valid_rate(s.physics.timestep, (rows - 1) / s.duration)
        if rate is not None:
            hints.append(f"--set logging.rate={rate:.10g}")
    most = _most_drones(est, limit)
    if most >= 1:
        hints.append(f"--set formation.count={most}" if s.formation is not None
                     else f"{most} drones at most")  # fmt: skip
    fix = "; it fits with " + " or ".join(hints) if hints else "; nothing smaller fits"
    if est.recording:
        fix += f" (--no-record saves {size(_recording_extra(est.n_drones, est.log_bytes))})"
    where = s.source_file or "<scenario>"
    raise BudgetError(
        f"{where}: the run would need ~{size(est.peak_bytes)} of memory, more than {limit_name} "
        f"({size(limit)}): {est.rows:,} logged rows x {size(est.row_bytes)} = "
        f"{size(est.log_bytes)} of results{fix}"
    )


DISK_MARGIN = 256 << 10  # summary.json, scenario.yaml, error.txt: tens of KiB together


def free_disk(path: Path) -> int | None:
    """Bytes free to this user on the file system of ``path`` (or of its nearest existing
    parent, for a folder not made yet); ``None`` if unknown."""
    path = Path(path).absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    try:
        st = os.statvfs(path)
    except OSError:
        return None
    return st.f_bavail * st.f_frsize


def check_disk(spec: RunSpec, est: Estimate, out: Path, free: int | None = None,
               copies: int = 1) -> None:  # fmt: skip
    """Raise :class:`BudgetError` when ``copies`` times the run's files (the recording's
    estimate plus :data:`DISK_MARGIN`) exceed the space free for ``out`` (``free``, default
    :func:`free_disk`), naming the duration that fits or ``--no-record``.

    Args:
        copies: runs writing into ``out`` (``ppfc-mj compare``: one recording holds them all).
    """
    free = free_disk(out) if free is None else free
    need = copies * est.recording_bytes + DISK_MARGIN
    if free is None or need <= free:
        return
    s = spec.scenario
    hints = []
    per_row = copies * RRD_PER_LOG * est.row_bytes
    rows = (free - DISK_MARGIN - copies * RRD_PER_DRONE * est.n_drones) / per_row if per_row else 0
    seconds = (rows - 1) / s.logging.rate
    if est.recording and seconds >= s.physics.timestep:
        hints.append(f"--set duration={_floor(seconds)}")
    if est.recording and free > DISK_MARGIN:
        hints.append("--no-record")
    fix = "; it fits with " + " or ".join(hints) if hints else "; free some space first"
    where = s.source_file or "<scenario>"
    rec = f" (recording ~{size(copies * est.recording_bytes)})" if est.recording else ""
    raise BudgetError(
        f"{where}: the run would write ~{size(need)} into {out}{rec}, more than the "
        f"{size(max(free, 0))} free on its file system{fix}"
    )


def _valid_rate(timestep: float, highest: float) -> float | None:
    """The highest logging rate up to ``highest`` that divides the physics rate, preferring
    a whole number of hertz (``8`` rather than ``8.547``); ``None`` if none is that low."""
    physics = 1.0 / timestep
    k = max(1, math.ceil(physics / highest - 1e-9)) if highest > 0 else 0
    if k == 0 or physics / k < MIN_RATE_HZ:
        return None
    whole = round(physics)
    if abs(physics - whole) < 1e-9:
        for m in range(k, min(whole, 4 * k) + 1):  # a divisor of the physics rate, if near
            if whole % m == 0:
                return whole / m
    return physics / k


MIN_RATE_HZ = 1.0 / 60.0  # a logging rate below one sample a minute is no suggestion


def _floor(x: float) -> str:
    """``x`` rounded down to three significant digits."""
    p = 10.0 ** (math.floor(math.log10(x)) - 2)
    return f"{math.floor(x / p) * p:.6g}"


def _most_drones(est: Estimate, limit: int) -> int:
    """The most drones that fit ``limit`` with this duration and logging rate (bisection)."""
    log_per_drone = est.log_bytes / est.n_drones
    lo, hi = 0, est.n_drones
    while lo < hi:
        mid = (lo + hi + 1) // 2
        fits = _peak(mid, log_per_drone * mid, est.recording) <= limit
        lo, hi = (mid, hi) if fits else (lo, mid - 1)
    return lo
