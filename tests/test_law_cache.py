"""A changed law reaches the compiled path without clearing any cache.

numba's on-disk cache is keyed on the cached function's own file only (numba issues #1833,
#9483); the kernel is therefore a closure over a digest of every law's source file
(:mod:`ppfc_mj.jitkit`), which numba's cache key includes. Shown twice: on a two-line law with
the same machinery (fast), and on the real closed-loop kernel in a copy of the package, whose
numba cache is the copy's own and is never cleared between the runs.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(code: str, path: Path, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE")}
    env["PYTHONPATH"] = str(path)
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)  # fmt: skip


_TINY = """
import json, sys
import numpy as np
from ppfc_mj.jitkit import CompiledStep
import tinylaw

def make(version):
    def step(k, out):
        if k < 0:
            return version
        out[0] = tinylaw.double(out[0])
        return 0
    return step

kernel = CompiledStep(make, "tiny kernel")
out = np.array([3.0])
kernel.prepare(out)
kernel.function(0, out)
stats = kernel.function.stats
print(json.dumps({"value": out[0], "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values())}))
"""


def test_a_changed_law_recompiles_a_small_kernel(tmp_path: Path) -> None:
    lib = tmp_path / "lib"
    lib.mkdir()
    law = lib / "tinylaw.py"
    law.write_text("from ppfc_mj.lawkit import law\n\n@law\ndef double(x):\n    return 2.0 * x\n")
    (lib / "kernel_main.py").write_text(_TINY)
    path = os.pathsep.join([str(lib), str(ROOT)])
    run = lambda: _run("import runpy; runpy.run_path('kernel_main.py')", path, lib)  # noqa: E731
    first = run()
    assert first.returncode == 0, first.stderr
    a = json.loads(first.stdout.splitlines()[-1])
    assert a["value"] == 6.0 and a["misses"] == 1
    again = json.loads(run().stdout.splitlines()[-1])
    assert again["value"] == 6.0 and again["hits"] == 1 and again["misses"] == 0  # cached
    law.write_text(law.read_text().replace("2.0 * x", "3.0 * x"))
    edited = run()
    assert edited.returncode == 0, edited.stderr
    b = json.loads(edited.stdout.splitlines()[-1])
    assert b["value"] == 9.0 and b["misses"] == 1, b  # the edit is picked up: recompiled


_PAPER = """
import json
import ppfc_mj
out = {}
for backend in ("numba", "numpy"):
    s = ppfc_mj.load_scenario("scenarios/paper.yaml",
                              ["duration=0.02", f"controller.backend={backend}",
                               "controller.engine=loop"])  # the kernel's cache, not the engine
    out[backend] = ppfc_mj.simulate(s, progress=False).wrench[0, :, 0].tolist()
print(json.dumps(out))
"""


def test_a_changed_law_reaches_the_closed_loop_kernel(tmp_path: Path) -> None:
    copy = tmp_path / "repo"
    shutil.copytree(ROOT / "ppfc_mj", copy / "ppfc_mj",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    for data in ("models", "scenarios"):
        shutil.copytree(ROOT / data, copy / data)
    first = _run(_PAPER, copy, copy)
    assert first.returncode == 0, first.stderr
    assert "compiling the closed-loop kernel" in first.stderr
    before = json.loads(first.stdout.splitlines()[-1])
    assert (
        before["numba"] == before["numpy"]
        or max(abs(x - y) for x, y in zip(before["numba"], before["numpy"], strict=True)) < 1e-9
    )
    again = _run(_PAPER, copy, copy)
    assert "compiling" not in again.stderr  # loaded from the copy's cache
    # Edit one law in the copy: the collective thrust is 1.5 times the paper's.
    law = copy / "ppfc_mj" / "control" / "laws" / "position.py"
    text = law.read_text(encoding="utf-8")
    old = "    return uz / np.maximum(np.cos(phi) * np.cos(theta), MIN_TILT_COS)"
    assert old in text
    law.write_text(
        text.replace(
            old,
            textwrap.indent(
                "return 1.5 * uz / np.maximum(np.cos(phi) * np.cos(theta), MIN_TILT_COS)", "    "
            ),
        ),
        encoding="utf-8",
    )
    edited = _run(_PAPER, copy, copy)
    assert edited.returncode == 0, edited.stderr
    assert "compiling the closed-loop kernel" in edited.stderr  # the cache was not trusted
    after = json.loads(edited.stdout.splitlines()[-1])
    for backend in ("numba", "numpy"):  # the first command: 1.5 times the paper's hover thrust
        assert abs(after[backend][0] - 1.5 * before[backend][0]) < 1e-9 * before[backend][0]
    assert max(abs(x - y) for x, y in zip(after["numba"], after["numpy"], strict=True)) < 1e-9


def test_the_digest_covers_what_the_kernel_refers_to() -> None:
    """Not only the laws: the step-code bits (an IntEnum numba freezes into the kernel), the
    controller's compiled step and the buffer views are part of the key."""
    import ppfc_mj.control.ppfc.compiled as ppfc_compiled
    import ppfc_mj.sim.kernel as kernel
    from ppfc_mj import lawkit

    files = {p.relative_to(ROOT).as_posix() for p in lawkit.source_files(kernel, ppfc_compiled)}
    assert {
        "ppfc_mj/sim/kernel.py",
        "ppfc_mj/sim/events.py",
        "ppfc_mj/jitkit.py",
        "ppfc_mj/control/ppfc/compiled.py",
        "ppfc_mj/control/laws/funnel.py",
        "ppfc_mj/world/rotors.py",
        "ppfc_mj/rotation.py",
    } <= files


def test_a_kernels_digest_does_not_depend_on_what_else_was_imported():
    """Only what a kernel's modules reach counts: importing other controllers first must not
    give the same kernel a second cache key (a second 20 s compile in the same process)."""
    import subprocess
    import sys

    probe = (
        "import sys; {pre}from ppfc_mj import jitkit; import ppfc_mj.sim.kernel as k; "
        "import ppfc_mj.control.ppfc.compiled as c; print(jitkit.law_digest(k, c))"
    )
    others = "import ppfc_mj.control.pid.compiled, ppfc_mj.control.geometric.compiled; "
    digests = {
        subprocess.run(
            [sys.executable, "-c", probe.format(pre=pre)], capture_output=True, text=True,
            check=True, cwd=Path(__file__).resolve().parents[1],
        ).stdout.strip()
        for pre in ("", others)
    }  # fmt: skip
    assert len(digests) == 1, digests


def test_every_kernel_has_a_compiled_name_and_a_version_of_its_own():
    """Numba names compiled code after the function's qualname and a per-process counter, so two
    kernels cached by different processes under one name would share a symbol, and a process
    loading both would run one body for both (numba issue #10486: seen here as a geometric run
    on the callback engine diverging at its first step after an SMC run in the same process).
    Each controller's kernel, and the profiled twin of one, has a qualname and a law version of
    its own; so has the world step of the callback engine that calls it."""
    from ppfc_mj.control.base import controller_class
    from ppfc_mj.sim import callback
    from ppfc_mj.sim.kernel import kernel_for

    kinds = ("ppfc", "pid", "smc", "geometric")
    kernels = [kernel_for(controller_class(kind).compiled(), profiled)
               for kind in kinds for profiled in (False, True)]  # fmt: skip
    names = {k.function.py_func.__qualname__ for k in kernels}
    assert len(names) == len({k.version for k in kernels}) == len(kernels), names
    steps = [callback._step_for(k) for k in kernels[:2]]  # a plain kernel and its profiled twin
    assert steps[0] is not steps[1] and steps[0].address != steps[1].address
