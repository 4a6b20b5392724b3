"""``ppfc-mj claims``: every quantitative claim of the paper, measured, with a verdict.

:mod:`.runs` flies what the claims need, :mod:`.measure` holds the measurements (one function
per kind: the observers' is :func:`~ppfc_mj.claims.measure.observer_estimate`), :mod:`.scale`
times centralized against distributed coupling, :mod:`.rows` turns them into the table's rows
and verdicts, :mod:`.command` is ``ppfc-mj claims``. docs/claims.md describes each row.

From Python::

    from ppfc_mj.claims import claims_report
    from ppfc_mj.claims.runs import fly_claims
    report = claims_report(fly_claims(duration_s=2.0))

Importing the package is cheap (the CLI's parser does it); the runs and rows load numpy and the
simulation when the claims are measured.
"""

from ppfc_mj.claims.command import (
    COMMAND,
    DESCRIPTION,
    EPILOG,
    HELP,
    add_arguments,
    claims_report,
    run_from_args,
    table_markdown,
)

__all__ = [
    "claims_report",
    "table_markdown",
    "COMMAND",
    "HELP",
    "DESCRIPTION",
    "EPILOG",
    "add_arguments",
    "run_from_args",
]
