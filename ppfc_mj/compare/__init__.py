"""``ppfc-mj compare``: one scenario flown by several controllers, side by side.

Every controller flies the same scenario: the same file with the same ``--set`` overrides, seed
and duration, so the same drones, start, reference, truth effects and sensor noise. Two keys are
set for each: ``controller.kind`` (each kind reads its own gain block of the same controller
block) and ``controller.on_breach: continue``, so that every controller flies the whole scenario
and the metrics cover the same time: a funnel breach is counted (the table's breaches and
verdict), it does not end the run. A controller without a compiled step flies on the numpy
backend (the same laws; it says so). ``filter="both"`` (``--filter both``) flies each
controller without and with the safety filter, rows ``KIND`` and ``KIND+cbf``. Outputs
(:func:`write_outputs`): the table, ``compare.json``, ``compare.csv`` and ``compare.rrd``
(:mod:`ppfc_mj.record.compare`); docs/compare.md.

:mod:`.runs` plans and flies the runs, :mod:`.columns` says what a row holds, :mod:`.report`
makes the table and writes the files, :mod:`.command` is ``ppfc-mj compare``.

From Python::

    from ppfc_mj.compare import compare_controllers, format_table
    comparison = compare_controllers("scenarios/paper_safe.yaml", ["ppfc"], duration=5)
    print(format_table(comparison))
"""

from ppfc_mj.compare.columns import COLUMNS, Column
from ppfc_mj.compare.command import COMMAND, DESCRIPTION, EPILOG, HELP, add_arguments, run_from_args
from ppfc_mj.compare.report import format_table, table_markdown, write_outputs
from ppfc_mj.compare.runs import (
    COMPARE_FILES,
    FILTERS,
    PER_CONTROLLER,
    CompareError,
    Comparison,
    ControllerRun,
    compare_controllers,
    fly,
    plan_comparison,
)

__all__ = [
    "COMPARE_FILES",
    "FILTERS",
    "PER_CONTROLLER",
    "CompareError",
    "ControllerRun",
    "Comparison",
    "plan_comparison",
    "fly",
    "compare_controllers",
    "Column",
    "COLUMNS",
    "format_table",
    "table_markdown",
    "write_outputs",
    "COMMAND",
    "HELP",
    "DESCRIPTION",
    "EPILOG",
    "add_arguments",
    "run_from_args",
]
