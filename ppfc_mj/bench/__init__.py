"""Speed benchmark: bare ``mj_step`` against the closed loop, with and without the recording.

For each drone count and rotor route, in one process, on the same compiled scene:

- ``bare``: ``mujoco.mj_step`` alone with constant rotor commands (hover thrust in ``ctrl`` on
  the actuator route, the same hover wrench in ``xfrc_applied`` on the wrench route);
- ``closed``: the whole closed loop per physics step (:func:`ppfc_mj.simulate`, controller
  every step, plant, result arrays; its ``wall_time_s``, so scene building and the kernel's
  compilation are not counted);
- ``recorded``: ``closed`` plus :func:`ppfc_mj.record.write_recording` of that run (which
  computes the run's summary first), per step.

``bare`` and ``closed`` are measured alternately ``--repeat`` times and the fastest of each is
kept: on a shared 2-core machine the minimum is the cost of the work, the rest is other load.

The scenario for ``N`` drones is a generated grid (``ppfc_mj.formations``, nearest-neighbour
graph, 1 m spacing) of the paper's drones on the paper's helix. Also measured: the paper
scenario's closed loop over its full 40 s and ``ppfc-mj run scenarios/paper.yaml`` end to end in
a fresh process (process start and recording included), and the kernel's compile time (cold,
into an empty numba cache) and load time (warm). Run it as ``ppfc-mj bench`` or
``python benchmarks/bench_speed.py``.

``--controller K`` (default ``ppfc``; a shipped kind or ``module:Class``) flies every one of
these runs with ``controller.kind: K`` on ``--backend`` (default ``numba``, the compiled step),
and each with ``controller.on_breach: continue``, so that every controller is timed over the
same steps (a controller that leaves the funnel would otherwise stop early).

The rows are printed as they are measured, then the paper lines and the targets (:data:`TARGETS`),
each line naming what is measured against what limit. ``ppfc-mj bench`` is a measurement, not a
gate: it exits 0 whatever the targets, unless ``--check`` asks it to exit 1 when one is missed.
It writes a JSON report only where ``--json FILE`` says (``ppfc-mj bench`` writes nothing by
default; ``python benchmarks/bench_speed.py`` writes ``benchmarks/results/speed.json`` of its
checkout, the file the README's numbers come from).
"""

from ppfc_mj.bench.cli import COMMAND, DESCRIPTION, EPILOG, HELP, add_arguments, main, run_from_args
from ppfc_mj.bench.measure import (
    DEFAULT_STEPS,
    WORLD,
    bare_step_us,
    closed_step_us,
    controller_overrides,
    formation_scenario,
    run_benchmark,
)
from ppfc_mj.bench.report import _HEADER, TARGETS, print_report

__all__ = [
    "main",
    "add_arguments",
    "run_from_args",
    "run_benchmark",
    "print_report",
    "formation_scenario",
    "controller_overrides",
    "bare_step_us",
    "closed_step_us",
    "DEFAULT_STEPS",
    "TARGETS",
    "WORLD",
    "COMMAND",
    "HELP",
    "DESCRIPTION",
    "EPILOG",
    "_HEADER",
]
