"""Every quantitative claim of the paper, as a row: paper's value, measured, how, verdict, why.

Verdicts: ``reproduced``, ``not reproduced``, ``not measurable`` (the claim cannot be decided
here; the row says why), and ``not measured (shortened run)`` for a row measured on runs shorter
than the paper's (``--quick`` / ``--duration``): its values are printed, no verdict is claimed.
Table 3 values count as reproduced within :data:`TOLERANCE` (10 %) of the paper's value;
the decentralized claim when the centralized controller costs at least :data:`SCALE_GAIN` times
the distributed one at the largest formation.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ppfc_mj.claims import measure as m
from ppfc_mj.claims.versus import versus_rows

if TYPE_CHECKING:
    from ppfc_mj.claims.runs import ClaimRuns
    from ppfc_mj.sim.result import RunResult

__all__ = ["CLAIM_IDS", "REPRODUCED", "NOT_REPRODUCED", "NOT_MEASURABLE", "SHORTENED",
           "TOLERANCE", "claim_rows"]  # fmt: skip

REPRODUCED, NOT_REPRODUCED = "reproduced", "not reproduced"
NOT_MEASURABLE, SHORTENED = "not measurable", "not measured (shortened run)"
TOLERANCE = 0.10  # Table 3: reproduced within 10 % of the paper's value (2-3 digits given)
CLAIM_IDS = (
    "setting_as_given", "observer_position", "observer_attitude", "networks", "attitude_2s",
    "funnel_enforced", "followers_above_025", "follower12_above_04", "table3_mse_position",
    "table3_mse_attitude", "table3_min_distance", "table3_thrust", "table3_convergence",
    "safety_condition", "vs_pid_smc_bounds", "vs_pid_smc_adaptation", "decentralized_scale",
)  # fmt: skip
"""Every claim of the table, in its order (the test checks each has a row and a verdict)."""
SCALE_GAIN = 1.25  # "mitigate": a saving of a fifth of the controller's cost at least
SIM = "Simulation results"


def _g(x: float | None, digits: int = 3, unit: str = "") -> str:
    if x is None:
        return "n/a"
    return f"{x:.{digits}g}{' ' + unit if unit else ''}"


def _row(cid: str, section: str, claim: str, paper: str, measured: str, method: str,
         ok: bool | None, why: str, values: dict[str, Any], *, shortened: bool,
         from_runs: bool = True) -> dict[str, Any]:  # fmt: skip
    """``ok``: ``True`` reproduced, ``False`` not, ``None`` not measurable."""
    if shortened and from_runs:
        verdict = SHORTENED
        why = "values of shortened runs; no verdict (" + why + ")"
    else:
        verdict = {True: REPRODUCED, False: NOT_REPRODUCED, None: NOT_MEASURABLE}[ok]
    return {"id": cid, "section": section, "claim": claim, "paper": paper, "measured": measured,
            "method": method, "verdict": verdict, "why": why, "shortened": shortened and from_runs,
            "values": values}  # fmt: skip


def _within(measured: float | None, paper: float) -> bool | None:
    if measured is None:
        return None
    return bool(abs(measured - paper) <= TOLERANCE * abs(paper))


def _observer_row(r: RunResult, subsystem: str, short: bool,
                  safe: RunResult | None) -> dict[str, Any]:  # fmt: skip
    o = m.observer_estimate(r, subsystem)  # type: ignore[arg-type]
    o_safe = m.observer_estimate(safe, subsystem) if safe is not None else None  # type: ignore[arg-type]
    o["paper_safe"] = o_safe
    unit = "m/s^2" if subsystem == "position" else "rad/s^2"
    composite = o["truth"].startswith("d_composite")
    truth_words = (
        (
            "what the observer estimates in its model (less the network's output: d_composite_"
            if composite
            else "the injected truth effects alone (d_true_"
        )
        + subsystem
        + ")"
    )
    settle, frac = o["settle_s"], o["error_after_fraction"]
    ok: bool | None = None if settle is None and not composite else (
        settle is not None and settle <= 3.0)  # fmt: skip
    if settle is not None and settle <= 3.0:
        why = f"within 5 % of {truth_words} from {settle:.2f} s on"
        if subsystem == "position" and o_safe is not None:
            why += (
                f" (paper.yaml's last excursion is its contact at 0.6 s, a force outside the "
                f"logged truth; paper_safe, no contact: from {_g(o_safe['settle_s'], 3, 's')})"
            )
    elif composite:
        why = f"the estimate stays farther than 5 % from {truth_words} after 3 s"
    else:
        ok = None
        why = (f"against {truth_words} the error after 3 s is {_g(frac and 100 * frac)} % of "
               "its amplitude; the composite disturbance (which adds the controller's model error) "
               "is not logged by this run, so the claim cannot be decided")  # fmt: skip
    return _row(
        f"observer_{subsystem}", SIM,
        f"\"the disturbance observers estimate the composite disturbances within 3 seconds\" "
        f"({subsystem} observer)",
        "within 3 s",
        f"5 % band from {_g(settle, 3, 's')}; error after 3 s {_g(o['error_after'], 3, unit)} "
        f"({_g(frac and 100 * frac, 2)} % of {_g(o['scale'], 3, unit)})",
        f"{PAPER_RUN}; max over drones and axes of |d_hat_{subsystem} - {o['truth']}|; settled: "
        "stays within 5 % of the truth's amplitude (its largest |value| from 3 s on) to the end",
        ok, why, o, shortened=short,
    )  # fmt: skip


PAPER_RUN = "paper.yaml (Tables 1-2, rho0 = 2.5)"


def claim_rows(runs: ClaimRuns) -> list[dict[str, Any]]:
    """The table's rows, in the order of :data:`CLAIM_IDS`."""
    r, short = runs.paper, runs.shortened
    s = r.summary
    n = r.n_drones
    followers = list(range(1, n))
    rows = []

    rows.append(_row(
        "setting_as_given", "Simulation (parameters)",
        "the paper's setting as given: rho0 = 2 with the Table 2 start",
        "rho0 = 2", "rejected" if runs.singular else "accepted",
        "ppfc-mj validate of paper.yaml with funnel.rho0=2 (|E(0)| < rho0 needed)",
        None if runs.singular else True,
        (f"singular: {runs.singular}; every row below flies rho0 = 2.5"
         if runs.singular else "the literal setting is well posed"),
        {"rejected": runs.singular}, shortened=short, from_runs=False,
    ))  # fmt: skip
    safe = runs.comparison.runs[0].result  # paper_safe flown by ppfc
    rows.append(_observer_row(r, "position", short, safe))
    rows.append(_observer_row(r, "attitude", short, safe))

    net = m.network_share(r)
    off_rel = None
    a, b = m.mse_from(r, 5.0), m.mse_from(runs.paper_no_network, 5.0)
    if a and b is not None:
        off_rel = abs(b - a) / a
    share = net["share_after"]
    rows.append(_row(
        "networks", SIM,
        "\"The neural networks converge within 4 seconds to approximate the uncertainties\"",
        "within 4 s",
        f"output <= {_g(net['output_max'], 2, 'm/s^2')} (attitude "
        f"{_g(net['attitude_output_max'], 2, 'rad/s^2')}); after 4 s "
        f"{_g(share and 100 * share, 2)} % of the uncertainty; off: MSE after 5 s changes by "
        f"{_g(off_rel, 1)} (relative)",
        f"{PAPER_RUN}; W* is unknown, so 'converge' is read as 'the output approximates "
        "Delta f_1 = -0.01 X_dot': largest |network_position| against largest |0.01 X_dot| from "
        "4 s on; and the run again with controller.network.enabled=false",
        None if share is None else share >= 0.5,
        "the networks stay near zero (their leakage Gamma = 2 and scaling L = 250 keep the "
        "weights small); the observer absorbs the uncertainty, and switching the networks off "
        "changes nothing measurable: they approximate nothing",
        {**net, "mse_after_5s": a, "mse_after_5s_network_off": b, "off_relative_change": off_rel},
        shortened=short,
    ))  # fmt: skip

    att = m.attitude_settling(r, (0.05, 0.01), followers)
    t05, t01 = att["settle_s"]["0.05"], att["settle_s"]["0.01"]
    rows.append(_row(
        "attitude_2s", SIM,
        "\"The attitude tracking errors for all followers converge to zero within 2 seconds\"",
        "within 2 s",
        f"0.05 rad from {_g(t05, 3, 's')}, 0.01 rad from {_g(t01, 3, 's')}; largest after 5 s "
        f"{_g(att['max_after_5s_rad'], 2, 'rad')}",
        f"{PAPER_RUN}; followers 1-{n - 1}, max over axes of |Xi - Xi_d| (Xi_d: the "
        "command-filtered attitude the attitude law tracks); settled: stays in the band to the end",
        None if t05 is None else t05 <= 2.0,
        "'zero' needs a band: to 0.05 rad (3 deg) "
        + ("within" if t05 and t05 <= 2 else "not within")
        + f" 2 s; to 0.01 rad only at {_g(t01, 3, 's')}",
        att, shortened=short,
    ))  # fmt: skip

    whole = s["max_funnel_ratio"]
    mid = m.funnel_window(r, 20.0, 35.0)
    rows.append(_row(
        "funnel_enforced", SIM,
        "\"The prescribed performance bounds are strictly enforced\"; \"from 20 to 35 seconds ... "
        "they stay within the prescribed limits\"",
        "|E| < rho always",
        f"max |E|/rho {_g(whole)} (20-35 s: {_g(mid)}), {s['funnel_breaches']} breaches",
        f"{PAPER_RUN}; formation error E = H X_tilde against rho(t), every logged sample",
        whole is not None and whole < 1.0 and s["funnel_breaches"] == 0,
        "every formation error stays inside its funnel" if whole is not None and whole < 1
        else "a formation error reaches its funnel",
        {"max_funnel_ratio": whole, "max_funnel_ratio_20_35s": mid,
         "funnel_breaches": s["funnel_breaches"]}, shortened=short,
    ))  # fmt: skip

    fol = m.group_minimum(r, followers)
    fol_safe = m.group_minimum(safe, followers) if safe is not None else {"distance_m": None}
    fd = fol["distance_m"]
    rows.append(_row(
        "followers_above_025", SIM,
        "\"the distances between any two followers are always greater than 0.25 m\"",
        "> 0.25 m",
        f"{_g(fd, 3, 'm')} (drone{fol['pair'][0]}-drone{fol['pair'][1]} at "
        f"{_g(fol['time_s'], 3, 's')}); all pairs incl. the leader: "
        f"{_g(s['min_distance_m'], 3, 'm')}; paper_safe followers "
        f"{_g(fol_safe['distance_m'], 3, 'm')}",
        f"{PAPER_RUN}; centre distances of follower pairs, every physics step",
        None if fd is None else fd > 0.25,
        "the followers keep apart; the leader and follower 1 do not (the objective is for any "
        f"two drones): {_g(s['min_distance_m'], 3, 'm')} with {s['collisions']} contact(s)",
        {"followers": fol, "all_pairs_m": s["min_distance_m"], "paper_safe_followers": fol_safe},
        shortened=short,
    ))  # fmt: skip

    d12, t12 = m.pair_minimum(r, 1, 2)
    s12 = m.pair_minimum(safe, 1, 2) if safe is not None else (None, None)
    rows.append(_row(
        "follower12_above_04", SIM,
        "\"the distance between follower 1 and follower 2 never drops below 0.4 m\"",
        ">= 0.4 m", f"{_g(d12, 4, 'm')} at {_g(t12, 3, 's')} (paper_safe {_g(s12[0], 4, 'm')} at "
        f"{_g(s12[1], 3, 's')})",
        f"{PAPER_RUN}; drone1-drone2 centre distance, every physics step",
        None if d12 is None else d12 >= 0.4,
        "0.4 m is their desired spacing, so 'never below' asks for no error toward each other "
        f"at all; the minimum is {_g(d12 and 1000 * (0.4 - d12), 2)} mm below it",
        {"distance_m": d12, "time_s": t12, "paper_safe_m": s12[0], "paper_safe_time_s": s12[1]},
        shortened=short,
    ))  # fmt: skip
    rows.extend(_table3(runs))
    rows.append(_safety_condition(runs))
    rows.extend(_comparison(runs))
    rows.append(_scale(runs))
    assert tuple(row["id"] for row in rows) == CLAIM_IDS
    return rows


def _table3(runs: ClaimRuns) -> list[dict[str, Any]]:
    r, short = runs.paper, runs.shortened
    s = r.summary
    t3 = "Table 3"
    out = []
    mse, steady = s["mse_position_m2"], s["mse_position_steady_m2"]
    t0 = m.mse_window_start(r, 0.005)
    out.append(_row(
        "table3_mse_position", t3, "MSE for position tracking, \"average squared error over time\"",
        "0.005 m^2", f"{_g(mse, 3, 'm^2')} (from {_g(s['steady_after_s'])} s on {_g(steady, 2)})",
        f"{PAPER_RUN}; mean over drones, axes and all logged samples of (X - X_d)^2",
        _within(mse, 0.005),
        "the paper does not define its window; the whole-run mean is dominated by the 2 m start "
        f"errors; a window from {_g(t0, 3, 's')} to the end gives 0.005",
        {"mse_m2": mse, "mse_steady_m2": steady, "window_start_for_paper_value_s": t0},
        shortened=short,
    ))  # fmt: skip
    ma, mc = s["mse_attitude_rad2"], s.get("mse_attitude_command_rad2")
    out.append(_row(
        "table3_mse_attitude", t3, "MSE for attitude tracking", "0.003 rad^2",
        f"{_g(ma, 3, 'rad^2')} (against the unfiltered command {_g(mc, 3)}; from "
        f"{_g(s['steady_after_s'])} s on "
        f"{_g(s['mse_attitude_steady_rad2'], 2)})",
        f"{PAPER_RUN}; mean over drones, axes and samples of (Xi - Xi_d)^2, Xi_d command-filtered",
        _within(ma, 0.003),
        f"{_g(ma and 100 * (ma / 0.003 - 1), 2)} % from the paper's value "
        f"(tolerance {100 * TOLERANCE:g} %); dominated by the start-up tilts of up to 30 deg",
        {"mse_rad2": ma, "mse_command_rad2": mc}, shortened=short,
    ))  # fmt: skip
    d0 = float(np.linalg.norm(r.position[0, 0] - r.position[0, 1]))
    md = s["min_distance_m"]
    pair = s["min_distance_pair"] or [0, 0]
    out.append(_row(
        "table3_min_distance", t3, "Minimum inter-drone distance", "0.42 m",
        f"{_g(md, 3, 'm')} (drone{pair[0]}-drone{pair[1]} at "
        f"{_g(s['min_distance_time_s'], 3, 's')})",
        f"{PAPER_RUN}; all pairs, centre distances, every physics step",
        _within(md, 0.42),
        "0.42 m exceeds the 0.4 m desired spacing, so no formation that converges can keep it; it "
        f"is the leader-follower-1 distance at t = 0 ({d0:.3f} m)",
        {"min_distance_m": md, "pair": pair, "leader_follower1_at_t0_m": d0}, shortened=short,
    ))  # fmt: skip
    th = s["mean_thrust_n"]
    path = r.scenario.reference.path
    mass = float(np.mean(r.spec.mass))
    need = mass * float(np.hypot(r.scenario.physics.gravity, path.radius * path.angular_rate**2))
    out.append(_row(
        "table3_thrust", t3, "Control effort (average thrust per drone)", "12.5 N",
        f"{_g(th, 4, 'N')}", f"{PAPER_RUN}; sum of the four rotor forces produced, mean over "
        "drones and samples after t = 0",
        _within(th, 12.5),
        f"on this trajectory a {mass:g} kg drone needs m sqrt(g^2 + (R w^2)^2) = {need:.2f} N; "
        "12.5 N would be a sustained 2.5 m/s^2 of extra acceleration",
        {"mean_thrust_n": th, "physics_n": need}, shortened=short,
    ))  # fmt: skip
    ct, band = s["convergence_time_s"], s["settling_band_m"]
    out.append(_row(
        "table3_convergence", t3, "Convergence time, \"time to reach steady-state tracking\"",
        "2 s", _g(ct, 3, "s"),
        f"{PAPER_RUN}; first time after which every drone's position error norm stays within "
        f"{band:g} m",
        _within(ct, 2.0),
        f"{_g(ct and 100 * (ct / 2 - 1), 2)} % from the paper's value (tolerance "
        f"{100 * TOLERANCE:g} %); the paper gives no band",
        {"convergence_time_s": ct, "band_m": band}, shortened=short,
    ))  # fmt: skip
    return out


def _safety_condition(runs: ClaimRuns) -> dict[str, Any]:
    cert = runs.paper.summary["a_priori_certificate"]["paper_condition"]
    ok = bool(cert["holds_steady"]) and bool(cert["holds_initially"])
    return _row(
        "safety_condition", "Prescribed performance (safety condition)",
        "\"to ensure no collision ... d_ij < |X_id - X_jd| - (rho_ix + rho_jx + ... + rho_jz)\", "
        "with the paper's parameters",
        "holds (d = 0.25 m)",
        f"margin {cert['margin_initial_m']:.3f} m at t = 0, {cert['margin_steady_m']:.3f} m at "
        "steady state",
        "paper.yaml's a-priori certificate (ppfc-mj validate): right side minus d, worst pair",
        ok,
        "with 0.4 m spacing and rho_inf = 0.2 the right side is 0.4 - 1.2 = -0.8 m: the paper's "
        "own parameters never satisfy its condition (the distances measured: rows 7, 8 and 11)",
        cert, shortened=runs.shortened, from_runs=False,
    )  # fmt: skip


def _comparison(runs: ClaimRuns) -> list[dict[str, Any]]:
    by_scenario = {"paper_safe": runs.comparison, **runs.adaptation}
    return versus_rows(by_scenario, runs.shortened, _row)


def _scale(runs: ClaimRuns) -> dict[str, Any]:
    rows = runs.scale
    ratios = ", ".join(f"N={x['drones']}: {x['controller_ratio']}x" for x in rows)
    first, last = rows[0], rows[-1]
    ok = (last["controller_ratio"] or 0) >= SCALE_GAIN
    per = ", ".join(f"{x['controller_distributed_us_per_drone']:.2f}" for x in rows)
    per_inv = ", ".join(f"{x['controller_inverse_us_per_drone']:.2f}" for x in rows)
    why = (
        f"up to {last['drones']} drones the controller costs about the same per drone with "
        f"either coupling (centralized {per_inv} us, distributed {per} us): the networks and "
        "observers are local, linear in N, and the centralized H^-1 product is not yet the "
        "bottleneck; what a decentralized implementation does give is a constant cost on each "
        "drone's own processor, not less total work"
    )
    if ok:
        why = (
            f"the centralized controller costs {last['controller_ratio']}x the distributed one "
            f"at {last['drones']} drones, growing from {first['controller_ratio']}x at "
            f"{first['drones']}: its H^-1 product grows as N^2; " + why
        )
    return _row(
        "decentralized_scale", "Discussion (computational complexity)",
        "\"for large-scale drone formation, computational complexity may increase ... but "
        "decentralized implementation can mitigate this issue\"",
        "decentralized cheaper at scale",
        f"controller cost per step, centralized / distributed: {ratios} (closed loop "
        f"{first['closed_ratio']}x -> {last['closed_ratio']}x); distributed us per drone: {per}",
        "generated grids (ppfc_mj.bench.formation_scenario), compiled backend, wrench route, "
        "controller.coupling inverse vs distributed; controller = closed loop minus bare mj_step, "
        "fastest of alternate repeats in one process (ppfc-mj bench's rule)",
        ok, why, {"rows": rows, "gain_needed": SCALE_GAIN}, shortened=runs.shortened,
    )  # fmt: skip
