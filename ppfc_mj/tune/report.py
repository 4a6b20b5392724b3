"""What a tune writes: ``tuned_<kind>.yaml`` (runnable), ``tune.json``, ``tune.png``,
``tune.html``, and the table it prints."""

from __future__ import annotations

import base64
import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ppfc_mj.sweep.spec import Item, scenario_of
from ppfc_mj.tune.spec import Tune, overrides_of
from ppfc_mj.tune.study import UNTUNED, complete, pick

__all__ = ["TuneOutcome", "write_outputs", "format_table", "tuned_file", "PICK_RULE", "TUNE_JSON"]

TUNE_JSON = "tune.json"

PICK_RULE = ("lexicographic: the best maximize value, then the smallest of each minimize value "
             "in turn, then the earliest trial (a point of the Pareto front); the untuned gains "
             "are kept where no trial beats them in that order")  # fmt: skip


@dataclass
class TuneOutcome:
    """What a tune left: per controller its report entry, the files written."""

    tune: Tune
    out: Path
    status: str  # completed | interrupted
    controllers: dict[str, dict[str, Any]]
    files: list[Path] = field(default_factory=list)
    wall_s: float = 0.0
    note: str = ""


def tuned_file(out: Path, kind: str) -> Path:
    """``DIR/tuned_<kind>.yaml``."""
    return out / f"tuned_{''.join(ch if ch.isalnum() or ch in '-_' else '_' for ch in kind)}.yaml"


def _write_tuned(tune: Tune, out: Path, kind: str, entry: dict[str, Any]) -> Path:
    """The base scenario (its own duration, seed and ``on_breach``) flown by ``kind`` with the
    chosen gains, with its provenance in a comment header."""
    from dataclasses import replace

    from ppfc_mj.outputs import write_text_atomic
    from ppfc_mj.scenario.load import effective_yaml, read_scenario

    plan = tune.sweep.plan
    base = read_scenario(plan.base_file, tune.sets)
    sets = [(k, v) for k, v in plan.controller_sets[kind] if k != "controller.on_breach"]
    sets += [("controller.on_breach", base.controller.on_breach),
             *entry["chosen"]["overrides"].items()]  # fmt: skip
    plan = replace(plan, controller_sets={kind: tuple(sets)})
    scenario = scenario_of(plan, Item(0, kind, base.seed, (("duration", base.duration),)))
    c = entry["chosen"]
    which = f"trial {c['trial']}" if c["trial"] is not None else "the untuned gains (kept)"
    test = entry["test"].get("tuned") or {}
    header = [
        f"Tuned gains of controller {kind}: ppfc-mj tune {tune.file} ({tune.name}).",
        f"Chosen: {which}"
        + f" of {entry['trials_complete']} complete trials, sampler {tune.config.sampler.kind} "
        f"seed {tune.config.sampler.seed}; tuning samples 0..{tune.samples - 1} of sweep seed "
        f"{tune.sweep.config.seed}, duration {plan.base_data['duration']} s.",
        f"Objective values on the tuning samples: {c['values']}.",
        f"Held-out samples {tune.samples}..{tune.samples + tune.test_samples - 1}: "
        f"{tune.config.objective.maximize} {test.get('fraction')} "
        f"(Wilson 95 % {test.get('wilson95')}).",
        f"Base scenario: {tune.sweep.plan.base_file}; gains set:",
        *(f"  {k} = {v}" for k, v in c["overrides"].items()),
        "Fly it with: ppfc-mj run THIS_FILE",
    ]
    path = tuned_file(out, kind)
    write_text_atomic(path, effective_yaml(scenario, header))
    return path


def _importances(study, names: list[str], sign: float) -> dict[str, float]:
    """Optuna's default importance evaluator (PED-ANOVA: which parameters matter for landing in
    the best trials) for the first objective (``sign`` -1: maximised)."""
    import warnings

    import optuna

    if len(complete(study)) < 2:
        return {}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            found = optuna.importance.get_param_importances(
                study, target=lambda t: sign * t.values[0]
            )
    except (RuntimeError, ValueError, ZeroDivisionError):  # one value only, too few trials
        return {}
    return {k: float(v) for k, v in found.items() if k in names and math.isfinite(v)}


def _finite(values: list[float]) -> list[float | None]:
    return [v if math.isfinite(v) and abs(v) < 1e299 else None for v in values]


def _entry(tune: Tune, kind: str, study, tested: dict[str, Any]) -> dict[str, Any]:
    from optuna.trial import TrialState

    best, keep_untuned = pick(tune, study)
    untuned = study.user_attrs.get(UNTUNED)
    params = tune.params[kind]
    if best is not None and not keep_untuned:
        chosen = {"source": "trial", "trial": best.number, "params": best.params,
                  "overrides": dict(overrides_of(params, best.params)),
                  "values": _finite(best.values),
                  "counts": best.user_attrs.get("counts")}  # fmt: skip
    else:
        chosen = {"source": UNTUNED, "trial": None, "params": {}, "overrides": {},
                  "values": _finite(untuned["values"]) if untuned else None,
                  "counts": untuned["counts"] if untuned else None}  # fmt: skip
    front = study.best_trials if complete(study) else []
    return {
        "study": study.study_name,
        "trials_complete": len(complete(study)),
        "trials_failed": len(study.get_trials(deepcopy=False, states=(TrialState.FAIL,))),
        "space": {k: r.model_dump(mode="json") for k, r in tune.spaces[kind].items()},
        "chosen": chosen,
        "untuned_tuning": untuned,
        "test": tested.get(kind, {}),
        "pareto_front": [
            {"trial": t.number, "values": _finite(t.values), "params": t.params}
            for t in sorted(front, key=lambda t: t.number)
        ],  # fmt: skip
        "importances": _importances(
            study, [p.name for p in params], -1.0 if tune.directions[0] == "maximize" else 1.0
        ),
        "history": [{"trial": t.number, "values": _finite(t.values)} for t in complete(study)],
    }


def write_outputs(tune: Tune, out: Path, studies: dict[str, Any], tested: dict[str, Any],
                  status: str, note: str, wall_s: float, plots: bool,
                  cost: dict[str, Any] | None = None) -> TuneOutcome:  # fmt: skip
    """Every output of the tune (the tuned files only with the held-out check done)."""
    import optuna

    from ppfc_mj.outputs import json_safe, write_json_atomic
    from ppfc_mj.provenance import VERSION, machine, versions

    entries = {kind: _entry(tune, kind, s, tested) for kind, s in studies.items()}
    files = []
    for kind, entry in entries.items():
        if status == "completed":
            files.append(_write_tuned(tune, out, kind, entry))
            entry["file"] = str(files[-1])
    c = tune.config
    report = {
        "tune": tune.name, "tune_file": str(tune.file), "status": status, "note": note,
        "fingerprint": tune.fingerprint, "wall_s": round(wall_s, 3),
        "this_call": cost or {},
        "sweep": {"base": tune.sweep.plan.base_file, "seed": tune.sweep.config.seed,
                  "duration_s": tune.sweep.plan.base_data["duration"], "set": list(tune.sets),
                  "vary": {k: {d.kind: d.args} for k, d in tune.sweep.config.vary.items()}},
        "tuning_samples": [0, tune.samples - 1],
        "test_samples": [tune.samples, tune.samples + tune.test_samples - 1],
        "disjoint": "tuning and test samples are children 0..N-1 and N..N+M-1 of one "
                    "SeedSequence(seed): other spawn keys of the same distribution",
        "objective": {**c.objective.model_dump(mode="json"), "pick": PICK_RULE},
        "trials": c.trials,
        "sampler": {**c.sampler.model_dump(mode="json"), "optuna": optuna.__version__,
                    "resume_reseed": "seed + the trials already in the study"},
        "controllers": entries, "ppfc_mj_version": VERSION, "versions": versions(),
        "machine": machine(),
    }  # fmt: skip
    write_json_atomic(out / TUNE_JSON, json_safe(report))
    files.append(out / TUNE_JSON)
    if plots:
        files.append(_write_png(tune, entries, out / "tune.png"))
        files.append(_write_html(tune, report, out / "tune.html"))
    return TuneOutcome(tune, out, status, entries, files, wall_s, note)


def _write_png(tune: Tune, entries: dict[str, Any], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(entries)
    fig, axes = plt.subplots(n, 2, figsize=(11, 3.2 * n), squeeze=False)
    what = tune.config.objective.maximize
    for row, (kind, e) in zip(axes, entries.items(), strict=True):
        hist = [(h["trial"], h["values"][0]) for h in e["history"]]
        if hist:
            x, y = zip(*hist, strict=True)
            row[0].plot(x, y, "o", ms=3, alpha=0.6, label="trial")
            best = [max(y[: i + 1]) for i in range(len(y))]
            row[0].step(x, best, where="post", label="best so far")
        if e["untuned_tuning"]:
            kept = e["chosen"]["source"] == UNTUNED
            row[0].axhline(e["untuned_tuning"]["fraction"], ls="--", c="red" if kept else "grey",
                           label="untuned (chosen: kept)" if kept else "untuned")  # fmt: skip
        if e["chosen"]["trial"] is not None:
            row[0].plot([e["chosen"]["trial"]], [e["chosen"]["values"][0]], "r*", ms=12,
                        label="chosen")  # fmt: skip
        row[0].set(title=f"{kind}: optimisation history", xlabel="trial",
                   ylabel=f"{what} (tuning)", ylim=(-0.05, 1.05))  # fmt: skip
        row[0].legend(fontsize=7)
        imp = e["importances"]
        if imp:
            names = list(imp)[::-1]
            row[1].barh(names, [imp[k] for k in names])
        row[1].set(title=f"{kind}: parameter importance for {what}", xlabel="importance")
        row[1].tick_params(axis="y", labelsize=7)
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=90)
    plt.close(fig)
    tmp.replace(path)
    return path


def _write_html(tune: Tune, report: dict[str, Any], path: Path) -> Path:
    png = path.with_name("tune.png")
    img = (f'<img alt="tune.png" src="data:image/png;base64,'
           f'{base64.b64encode(png.read_bytes()).decode()}">' if png.exists() else "")  # fmt: skip
    table = html.escape(format_table(tune, report["controllers"]))
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>tune {html.escape(tune.name)}</title>
<style>body{{font-family:sans-serif;margin:1em}} img{{max-width:100%}}</style></head><body>
<h1>tune {html.escape(tune.name)}</h1>
<p>{html.escape(str(tune.file))}: status {html.escape(report["status"])}.
{html.escape(report["note"])}</p><pre>{table}</pre>{img}
<details><summary>tune.json</summary><pre>{html.escape(json.dumps(report, indent=1))}</pre>
</details></body></html>
"""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(page, encoding="utf-8")
    tmp.replace(path)
    return path


def _frac(d: dict[str, Any] | None) -> str:
    if not d or d.get("fraction") is None:
        return "-"
    lo, hi = d["wilson95"] or (math.nan, math.nan)
    return f"{d['fraction']:.3f} [{lo:.2f}, {hi:.2f}]"


def format_table(tune: Tune, entries: dict[str, Any]) -> str:
    """Per controller: trials, the tuning and test fractions untuned and tuned (Wilson 95 %),
    the chosen point's minimize values."""
    what = tune.config.objective.maximize
    heads = ["controller", "trials", "chosen", f"tuning {what}: untuned", "tuned",
             f"test ({tune.test_samples}): untuned", "tuned",
             *tune.config.objective.minimize]  # fmt: skip
    lines = []
    for kind, e in entries.items():
        c = e["chosen"]
        tuned_tuning = None
        if c["values"] is not None and c["counts"] is not None:
            from ppfc_mj.sweep.aggregate import wilson

            k = round(c["values"][0] * tune.samples)
            tuned_tuning = {"fraction": c["values"][0],
                            "wilson95": list(wilson(k, tune.samples) or ())}  # fmt: skip
        means = [f"{v:.4g}" if v is not None else "-" for v in (c["values"] or [None])[1:]]
        lines.append([kind, str(e["trials_complete"]),
                      f"trial {c['trial']}" if c["trial"] is not None else c["source"],
                      _frac(e["untuned_tuning"]), _frac(tuned_tuning),
                      _frac(e["test"].get("untuned")), _frac(e["test"].get("tuned")),
                      *means])  # fmt: skip
    widths = [max(len(h), *(len(r[i]) for r in lines)) if lines else len(h)
              for i, h in enumerate(heads)]  # fmt: skip
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return "\n".join([fmt.format(*heads), *(fmt.format(*r) for r in lines)])
