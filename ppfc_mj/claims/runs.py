"""What the claims table flies: the paper's run, its ablation, the comparison, the scale timing."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ppfc_mj._resources import scenarios_dir

if TYPE_CHECKING:
    from ppfc_mj.compare import Comparison
    from ppfc_mj.sim.result import RunResult

__all__ = ["ClaimRuns", "fly_claims", "PAPER", "PAPER_SAFE", "BASELINES", "QUICK_DURATION_S",
           "ADAPTATION_SCENARIOS"]  # fmt: skip

PAPER = "paper"  # the paper's setting (rho0 = 2.5: the literal 2 is singular)
PAPER_SAFE = "paper_safe"  # the comparison's scenario (rho0 = 2.75)
BASELINES = ("ppfc", "pid", "smc")  # the paper compares with PID and sliding-mode control
ADAPTATION_SCENARIOS = ("realistic", "harsh_disturbance", "windy")
"""Where the comparison rows are measured besides paper_safe (limited rotors and motor lag; a
stronger disturbance; wind), each with the ablations of ``compare --ablations`` (not with
``--quick``: the rows then say they hold paper_safe alone)."""
QUICK_DURATION_S = 2.0  # --quick without --duration


@dataclass
class ClaimRuns:
    """Everything the rows are measured from. ``duration_s`` is ``None`` for the scenarios' own
    durations (the full table), else every run's shortened duration."""

    paper: RunResult
    paper_no_network: RunResult
    comparison: Comparison
    singular: str | None  # why the paper's literal rho0 = 2 is rejected (None: it is not)
    scale: list[dict[str, Any]]
    duration_s: float | None
    quick: bool
    wall_s: dict[str, float] = field(default_factory=dict)
    adaptation: dict[str, Comparison] = field(default_factory=dict)  # ADAPTATION_SCENARIOS
    changed: bool = False  # flown with --seed or --set: not the paper's setting

    @property
    def shortened(self) -> bool:
        """No verdicts: shortened runs, or runs changed by ``--seed`` / ``--set``."""
        return self.duration_s is not None or self.quick or self.changed

    def scenario_path(self, name: str) -> Path:
        return scenario_file(name)


def scenario_file(name: str) -> Path:
    return scenarios_dir() / f"{name}.yaml"


def fly_claims(
    duration_s: float | None = None,
    quick: bool = False,
    say: Callable[[str], None] | None = None,
    *,
    seed: int | None = None,
    overrides: Sequence[str] = (),
) -> ClaimRuns:
    """Fly every run of the table (``duration_s``: shorten each; ``quick``: shorten to
    :data:`QUICK_DURATION_S` unless ``duration_s`` says otherwise, and time the scale at
    :data:`~ppfc_mj.claims.scale.QUICK_SIZES` with fewer steps; ``seed`` and ``overrides``,
    ``KEY=VALUE`` as ``--set`` spells them, change every scenario flown, not the scale timing's
    generated grids). Any of them makes the table values only (:attr:`ClaimRuns.shortened`)."""
    import time

    from ppfc_mj.api import load_scenario, simulate
    from ppfc_mj.claims.scale import QUICK_SIZES, SIZES, coupling_cost
    from ppfc_mj.compare import compare_controllers
    from ppfc_mj.errors import ScenarioError

    if quick and duration_s is None:
        duration_s = QUICK_DURATION_S
    note = say or (lambda _text: None)
    wall: dict[str, float] = {}

    def fly(label: str, extra: list[str]) -> RunResult:
        t0 = time.perf_counter()
        s = load_scenario(scenario_file(PAPER), [*overrides, *extra]).with_overrides(
            duration=duration_s, seed=seed
        )
        note(f"{label}: flying {s.name} for {s.duration:g} s")
        r = simulate(s, progress=False)
        wall[label] = round(time.perf_counter() - t0, 2)
        return r

    paper = fly("paper", [])
    no_net = fly("paper_no_network", ["controller.network.enabled=false"])
    try:
        load_scenario(scenario_file(PAPER), [*overrides, "funnel.rho0=2"])
        singular = None
    except ScenarioError as exc:
        singular = exc.reason
    t0 = time.perf_counter()
    note(f"compare: flying {PAPER_SAFE} with {', '.join(BASELINES)}")
    comparison = compare_controllers(scenario_file(PAPER_SAFE), list(BASELINES),
                                     duration=duration_s, keep_results=True, seed=seed,
                                     overrides=overrides, ablations=True)  # fmt: skip
    wall["compare"] = round(time.perf_counter() - t0, 2)
    adaptation = {}
    for name in () if quick else ADAPTATION_SCENARIOS:  # --quick: paper_safe only
        t0 = time.perf_counter()
        note(f"compare: flying {name} with {', '.join(BASELINES)} and their ablations")
        adaptation[name] = compare_controllers(scenario_file(name), list(BASELINES),
                                               duration=duration_s, keep_results=False,
                                               seed=seed, overrides=overrides,
                                               ablations=True)  # fmt: skip
        wall[f"compare_{name}"] = round(time.perf_counter() - t0, 2)
    t0 = time.perf_counter()
    sizes = QUICK_SIZES if quick or duration_s is not None else SIZES
    note(f"scale: timing inverse against distributed coupling at {', '.join(map(str, sizes))} "
         "drones")  # fmt: skip
    scale = coupling_cost(
        sizes, quick=quick or duration_s is not None, repeat=1 if quick else 5,
        on_row=lambda r: note(f"scale: {r['drones']} drones: inverse {r['inverse_us']} us, "
                              f"distributed {r['distributed_us']} us, bare {r['bare_us']} us"),
    )  # fmt: skip
    wall["scale"] = round(time.perf_counter() - t0, 2)
    return ClaimRuns(paper, no_net, comparison, singular, scale, duration_s, quick, wall,
                     adaptation, changed=seed is not None or bool(overrides))  # fmt: skip
