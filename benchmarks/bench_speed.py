"""Speed of the closed loop against bare ``mj_step`` (N = 4, 16, 64 drones, both rotor routes).

Not a test. Prints the table and writes ``benchmarks/results/speed.json`` of this checkout
(the file the README's speed numbers come from; ``-o FILE`` writes elsewhere)::

    python benchmarks/bench_speed.py [-o FILE] [--drones 4 16 64] [--steps K] [--quick]
                                     [--check]

The same as ``ppfc-mj bench``, which writes no file unless ``-o`` says where; see
:mod:`ppfc_mj.bench` for what is measured and the exit status.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout

from ppfc_mj.bench import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(default_json=ROOT / "benchmarks" / "results" / "speed.json"))
