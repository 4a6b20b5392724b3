"""The sweep benchmark (``ppfc-mj bench --sweep``), writing ``benchmarks/results/sweep.json``.

Run it as ``.ci/loopback python benchmarks/bench_sweep.py`` so that the Ray executor is measured
too (a local Ray needs a loopback-only network namespace on the project's machines); without it
the Ray row reads "not measured". Arguments as ``ppfc-mj bench --sweep`` (``--sweep-samples K``,
``--workers N``, ``--repeat R``, ``--sweep-file FILE``).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ppfc_mj.bench import main

if __name__ == "__main__":
    out = Path(__file__).resolve().parent / "results" / "sweep.json"
    sys.exit(main(["--sweep", *sys.argv[1:]], default_json=out))
