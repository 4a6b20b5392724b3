"""The names the benchmark's command and its runs share (no imports: the CLI parser reads them)."""

__all__ = ["CONTROLLERS", "FILTERS"]

CONTROLLERS = ("ppfc", "pid", "smc", "geometric")
"""The shipped controllers, the default ``--controllers``."""
FILTERS = {"none": ("none",), "cbf": ("cbf",), "both": ("none", "cbf")}
"""``--filter``: the ``safety_filter.kind`` of each pass over the suite."""
