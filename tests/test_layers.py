"""The package's shape, read from its source: one direction of imports, no circles, small modules.

Every ``import`` of every module counts, also those inside functions. Layers, lowest first::

    base       errors, _resources, registry, lawkit, rotation, jitkit
    parts      reference | control | world | estimation   (independent of one another)
    scenario   schema, loading, formations
    runspec    scenario -> RunSpec
    sim        loop, backends, kernel, events, result
    analysis   metrics, certificate
    record     the Rerun recording
    api        api, outputs, snapshot
    sweep      Monte-Carlo sweeps (below the tools: the benchmark measures them)
    tools      the safety gate, the speed benchmark, the formation-safety benchmark, the
               comparison of controllers, the environments, the tuner
    claims     the paper's claims measured (it uses the benchmark and the comparison)
    app        cli, pytest_plugin, the package itself (its lazy API)

A module may import from lower layers and from its own room (its package); nothing else.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "ppfc_mj"

LAYERS: list[tuple[str, ...]] = [
    (
        "ppfc_mj.errors",
        "ppfc_mj._resources",
        "ppfc_mj.registry",
        "ppfc_mj.lawkit",
        "ppfc_mj.rotation",
        "ppfc_mj.jitkit",
        "ppfc_mj.provenance",
        "ppfc_mj.arguments",
    ),
    ("ppfc_mj.reference", "ppfc_mj.control", "ppfc_mj.world", "ppfc_mj.estimation"),
    ("ppfc_mj.scenario",),
    ("ppfc_mj.runspec",),
    ("ppfc_mj.sim",),
    ("ppfc_mj.analysis",),
    ("ppfc_mj.record",),
    ("ppfc_mj.api", "ppfc_mj.outputs", "ppfc_mj.snapshot", "ppfc_mj.report"),
    ("ppfc_mj.sweep",),
    (
        "ppfc_mj.gate",
        "ppfc_mj.bench",
        "ppfc_mj.benchmark",
        "ppfc_mj.compare",
        "ppfc_mj.env",
        "ppfc_mj.tune",
        "ppfc_mj.video",
    ),  # fmt: skip
    ("ppfc_mj.claims",),
    ("ppfc_mj.cli", "ppfc_mj.pytest_plugin", "ppfc_mj"),
]
BASE = set(LAYERS[0])  # the base modules may use one another (no circles, checked below)
MAX_LINES = 500
MAX_COMPILED_LINES = 535  # the orchestration's compiled code: ppfc_mj/sim and ppfc_mj.jitkit
# (350 until issue 17: the callback engine, ppfc_mj/sim/callback.py, adds about 85 lines of
# compiled orchestration, no law: the control callback that finds a world through mjData, the
# world step around the same kernel with the loop's breach and contact bookkeeping, and the
# stepper that calls mj_step without the GIL.)
# (440 until the batched environments: ppfc_mj/sim/vec.py adds about 50 lines of compiled
# orchestration, no law: the wrapped controller step that puts the agents' wrench rows after
# the controller's own, and three loops over many worlds' records: sense with the kernel's own
# functions, put the agents' rows, mj_step without the GIL.)
# (490 until the batched observation: sim/vec.py's observe_many, 30 lines, no law (the
# funnel stays the numpy law's): the differences, the coupling product and the nearest drone of
# every agent of every world, which in numpy cost more than the physics of a period at W = 1.)
# (520 until the profile: the kernel's laps between its parts, one line each, and jitkit's
# cycle counter and lap, about 25 lines, less the 12 saved by writing the controller's call on
# five lines instead of sixteen.)
# Exempt from it: the law rooms, whose compiled parts are laws written beside their numpy twins
# (ppfc_mj/control: the controllers' compiled steps; ppfc_mj/world: the effects' and the plant's;
# ppfc_mj/estimation: the filters' compiled twin, held equal to the numpy filters by its tests).
LAW_ROOMS = ("ppfc_mj.control", "ppfc_mj.world", "ppfc_mj.estimation")
PROBES = ("ppfc_mj.bench.floor",)
# Also exempt, and the one numba user outside the step: the benchmark's probe that times each
# elementary function the laws call in a compiled loop (ppfc-mj bench --profile's floor): a
# measurement, never part of a step.


def _modules() -> dict[str, Path]:
    out = {}
    for f in PKG.rglob("*.py"):
        parts = f.relative_to(PKG.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = f
    return out


MODULES = _modules()


def _room(module: str) -> str:
    """The layer entry a module belongs to (``ppfc_mj.world.effects.drag`` -> ``ppfc_mj.world``)."""
    best = ""
    for layer in LAYERS:
        for room in layer:
            inside = module == room or (room != "ppfc_mj" and module.startswith(room + "."))
            if inside and len(room) > len(best):
                best = room
    if not best:
        raise AssertionError(f"{module} belongs to no layer: add it to LAYERS")
    return best


def _layer(module: str) -> int:
    room = _room(module)
    return next(k for k, layer in enumerate(LAYERS) if room in layer)


def _imports(module: str) -> set[str]:
    """The ppfc_mj modules ``module`` imports anywhere in its source."""
    path = MODULES[module]
    is_pkg = path.name == "__init__.py"
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = module.split(".") if is_pkg else module.split(".")[:-1]
                parts = parts[: len(parts) - (node.level - 1)]
                base = ".".join([*parts, base] if base else parts)
            names = [
                f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names
            ]
        for name in names:
            while name and name not in MODULES:
                name = name.rpartition(".")[0]
            if name and name != module:
                found.add(name)
    return found


GRAPH = {m: _imports(m) for m in MODULES}


def test_every_module_has_a_layer() -> None:
    for m in MODULES:
        _layer(m)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_only_run_downward(module: str) -> None:
    mine, room = _layer(module), _room(module)
    for target in sorted(GRAPH[module]):
        theirs, other = _layer(target), _room(target)
        if other == room or (room in BASE and other in BASE):
            continue
        assert theirs < mine, (
            f"{module} (layer {LAYERS[mine]}) imports {target} (layer {LAYERS[theirs]})"
        )


def test_the_parts_do_not_know_one_another() -> None:
    parts = LAYERS[1]
    for m in MODULES:
        if _room(m) in parts:
            crossing = {t for t in GRAPH[m] if _room(t) in parts and _room(t) != _room(m)}
            assert not crossing, f"{m} imports {sorted(crossing)}"


def test_no_import_circles() -> None:
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    assert not circles, f"import circles: {circles}"


def test_modules_stay_small() -> None:
    sizes = {m: p.read_text(encoding="utf-8").count("\n") + 1 for m, p in MODULES.items()}
    big = {m: n for m, n in sizes.items() if n > MAX_LINES}
    assert not big, f"modules over {MAX_LINES} lines: {big}"


def _compiled_lines(path: Path) -> int:
    """Lines of functions that run compiled: ``@njit``/``@compiled_part`` and the kernel's
    closure (a function defined inside a function of a module that makes kernels)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    total = 0
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef):
            marks = " ".join(ast.unparse(d) for d in node.decorator_list)
            if any(k in marks for k in ("njit", "jit", "cfunc", "vectorize", "compiled_part")):
                total += node.end_lineno - node.lineno + 1
    text = path.read_text(encoding="utf-8")
    if "CompiledStep(" in text or "compiled_part(" in text:  # a kernel's or a wrapped step's
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef) and node.name in (
                "closed_loop_step",
                "agent_compute",
            ):
                total += node.end_lineno - node.lineno + 1
    if "cfunc(" in path.read_text(encoding="utf-8"):  # a C callback factory's closures
        for node in tree.body:
            if isinstance(node, ast.FunctionDef):
                inner = [n for n in node.body if isinstance(n, ast.FunctionDef)]
                total += sum(n.end_lineno - n.lineno + 1 for n in inner)
    return total


def test_compiled_step_code_outside_the_laws_is_small() -> None:
    """The compiled step outside the law rooms (:data:`LAW_ROOMS`) keeps only the buffer layout
    and the step order (issue 10): the kernel and the rest of ``ppfc_mj/sim`` and
    ``ppfc_mj.jitkit`` stay within :data:`MAX_COMPILED_LINES`. A controller's compiled step
    (``ppfc_mj/control/<kind>/compiled.py``) and the world's compiled parts (the effects' and the
    plant's loops in ``ppfc_mj/world``, each beside its numpy twin) are laws and do not count."""
    outside = {
        m: _compiled_lines(p)
        for m, p in MODULES.items()
        if not any(m == room or m.startswith(room + ".") for room in LAW_ROOMS) and m not in PROBES
    }
    outside = {m: n for m, n in outside.items() if n}
    total = sum(outside.values())
    print(f"compiled-step code outside {', '.join(LAW_ROOMS)}: {total} lines {outside}")
    assert total <= MAX_COMPILED_LINES, outside


def test_the_sim_layer_alone_chooses_backends() -> None:
    """numba reaches the numpy path nowhere: only jitkit, the kernel, the callback engine (its C
    callbacks), the batched worlds' loops (sim/vec) and controllers' compiled steps import it,
    and the benchmark's probes (:data:`PROBES`), which time compiled loops."""
    users = set()
    for m, p in MODULES.items():
        tree = ast.parse(p.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            mods = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and not node.level:
                mods = [node.module or ""]
            if any(x == "numba" or x.startswith("numba.") for x in mods):
                users.add(m)
    assert users == {
        "ppfc_mj.jitkit",
        "ppfc_mj.sim.kernel",
        "ppfc_mj.sim.callback",
        "ppfc_mj.sim.vec",
        *PROBES,
    }, users
