"""The estimators against theory: NEES consistency, white innovations, exactness without noise,
latency compensation on a ramp (synthetic truth: the filters see only readings)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from scipy.stats import chi2

from ppfc_mj.estimation.compiled import CompiledFilter
from ppfc_mj.estimation.filters import EstimatorSpec, make_estimator
from ppfc_mj.rotation import quat_exp, quat_mul, quat_wxyz_to_matrix

G = 9.81
DT = 0.01


@dataclass
class Rd:
    accel: np.ndarray
    gyro: np.ndarray
    fix: np.ndarray
    fix_ok: np.ndarray
    att: np.ndarray
    att_ok: np.ndarray


def _spec(kind="ekf", *, acc=0.05, bw=1e-3, gyro=0.01, gw=1e-4, fix=0.02, att=0.01,
          delay=0, compensate=True, bias0=0.05, gbias0=0.01) -> EstimatorSpec:  # fmt: skip
    return EstimatorSpec(kind, DT, G, acc**2, bw**2 * DT, gyro**2, gw**2 * DT, bias0**2,
                         gbias0**2, fix**2, delay, 5 * DT, att**2, 0, 5 * DT,
                         compensate=compensate)  # fmt: skip


def _fly(spec: EstimatorSpec, n: int, steps: int, seed: int, *, every: int = 5,
         velocity: float = 0.5, rate: float = 0.0, make=make_estimator):  # fmt: skip
    """Constant-velocity truth for ``n`` independent drones (body rates ``rate`` about z);
    the estimates, the truth and the EKF's covariances at every step (``make``: the numpy
    filters, or their compiled twin)."""
    rng = np.random.default_rng(seed)
    p = rng.normal(0, 1, (n, 3))
    v = np.full((n, 3), velocity)
    q = np.tile([1.0, 0, 0, 0], (n, 1))
    b = np.sqrt(spec.accel_bias_var) * rng.standard_normal((n, 3))  # world frame
    bg = np.sqrt(spec.gyro_bias_var) * rng.standard_normal((n, 3))
    est = make(spec, p, v, q)
    w = np.zeros((n, 3))
    w[:, 2] = rate
    hist_p = [p.copy()]
    out = []
    for c in range(steps):
        if c > 0:
            p = p + DT * v
            e = quat_exp(*(w * DT).T)
            q = np.stack(quat_mul(*q.T, *e), axis=-1)
            b = b + np.sqrt(spec.qb) * rng.standard_normal((n, 3))
            bg = bg + np.sqrt(spec.qgb) * rng.standard_normal((n, 3))
        hist_p.append(p.copy())
        rot = quat_wxyz_to_matrix(q)
        f = np.einsum("nji,nj->ni", rot, np.array([0, 0, G]) + b)  # R^T (a - g + b), a = 0
        f += np.sqrt(spec.qa) * np.einsum("nji,nj->ni", rot, rng.standard_normal((n, 3)))
        gyro = w + bg + np.sqrt(spec.qg) * rng.standard_normal((n, 3))
        ok = float(c % every == 0 and c >= spec.fix_delay)
        late = hist_p[max(-1 - spec.fix_delay, -len(hist_p))]
        fix = late + np.sqrt(spec.fix_var) * rng.standard_normal((n, 3))
        tilt = quat_exp(*(np.sqrt(spec.att_var) * rng.standard_normal((n, 3))).T)
        att = np.stack(quat_mul(*q.T, *tilt), axis=-1)
        rd = Rd(f, gyro, fix, np.full(n, ok), att, np.full(n, ok))
        e = est.step(c, rd)
        row = {"p": p - e.position, "v": v - e.velocity, "b": b - est.b, "innov":
               est.logged["innovation_position"].copy(), "estimate": e,
               "logged": {k: a.copy() for k, a in est.logged.items()}}  # fmt: skip
        if spec.kind == "ekf":
            row["P"] = est.P.copy()
            th = np.stack(quat_mul(*(q * [1, -1, -1, -1]).T, *est.q.T), axis=-1)  # q^-1 q_hat
            row["dth"] = -2 * th[:, 1:] * np.sign(th[:, :1])  # truth relative to the estimate
            row["dbg"], row["A"] = bg - est.bg, est.A.copy()
        out.append(row)
    return out


def test_ekf_nees_within_chi_square_bounds_over_50_runs():
    """Translation with an exact attitude fix (its filter does not carry the attitude error's
    cross-covariance: docs/estimation.md), attitude with a noisy one."""
    runs, dims = 50, 3  # per axis: [p, v, b]
    rows = _fly(_spec(att=0.0), runs, 400, seed=1)
    lo, hi = chi2.ppf(0.025, runs * dims) / runs, chi2.ppf(0.975, runs * dims) / runs
    means = []
    for r in rows[100::50]:  # checkpoints after the start-up
        pp, pv, pb, vv, vb, bb = r["P"]
        cov = np.stack([np.stack([pp, pv, pb], -1), np.stack([pv, vv, vb], -1),
                        np.stack([pb, vb, bb], -1)], -2)  # (n, 3 axes, 3, 3)  # fmt: skip
        e = np.stack([r["p"], r["v"], r["b"]], -1)
        nees = np.einsum("nai,naij,naj->na", e, np.linalg.inv(cov), e)
        means.append(nees.mean(axis=0))  # per axis, averaged over the runs
    per_axis = np.mean(means, axis=0)
    assert np.all((lo < per_axis) & (per_axis < hi)), (per_axis, lo, hi)
    # the attitude half, per body axis: [dtheta, dbias]
    lo2, hi2 = chi2.ppf(0.025, runs * 2) / runs, chi2.ppf(0.975, runs * 2) / runs
    rows = _fly(_spec(), runs, 400, seed=1)
    means = []
    for r in rows[100::50]:
        tt, tb, bb = r["A"]
        det = tt * bb - tb * tb
        e1, e2 = r["dth"], r["dbg"]
        means.append(((bb * e1 * e1 - 2 * tb * e1 * e2 + tt * e2 * e2) / det).mean(axis=0))
    per_axis = np.mean(means, axis=0)
    assert np.all((lo2 < per_axis) & (per_axis < hi2)), (per_axis, lo2, hi2)


def test_ekf_innovation_is_white():
    rows = _fly(_spec(att=0.0), 10, 1500, seed=2)  # the linear filter: see the NEES test
    y = np.array([r["innov"] for r in rows[300::5]])  # (fixes, n, 3) after convergence
    assert np.isfinite(y).all()
    y = y - y.mean(axis=0)
    lag1 = (y[1:] * y[:-1]).sum() / (y * y).sum()
    pairs = (len(y) - 1) * y.shape[1] * y.shape[2]
    assert abs(lag1) < 2.0 / np.sqrt(pairs), lag1


@pytest.mark.parametrize("kind", ["ekf", "complementary"])
@pytest.mark.parametrize("make", [make_estimator, CompiledFilter], ids=["numpy", "compiled"])
def test_zero_noise_estimate_equals_truth(kind, make):
    spec = _spec(kind, acc=0, bw=0, gyro=0, gw=0, fix=0, att=0, bias0=0, gbias0=0)
    rows = _fly(spec, 3, 300, seed=3, rate=0.7, make=make)
    worst = max(max(np.abs(r["p"]).max(), np.abs(r["v"]).max()) for r in rows)
    assert worst < 1e-9


@pytest.mark.parametrize("every", [5, 2])  # fixes 5 and 2 steps apart, 10 steps late
def test_latency_compensation_removes_the_ramp_bias(every):
    delay, speed = 10, 0.5  # a fix 0.1 s late on a 0.5 m/s ramp: 5 cm behind
    bias = {}
    for compensate in (True, False):
        spec = _spec(delay=delay, compensate=compensate)
        rows = _fly(spec, 10, 600, seed=4, velocity=speed, every=every)
        bias[compensate] = np.mean([r["p"] for r in rows[300:]])  # truth - estimate, m
    lag = speed * delay * DT
    assert abs(bias[False] - lag) < 0.25 * lag, bias  # the estimate trails by v * latency
    assert abs(bias[True]) < 0.05 * lag, bias


@pytest.mark.parametrize("kind", ["ekf", "complementary"])
@pytest.mark.parametrize(("delay", "compensate"), [(0, True), (3, True), (3, False)])
def test_compiled_filter_equals_the_numpy_filter(kind, delay, compensate):
    """The compiled twin calls the same laws in the same order: every estimate, covariance and
    logged series equal to 1e-12 (NaN where the numpy filter's is), turning, with late fixes."""
    spec = _spec(kind, delay=delay, compensate=compensate)
    ref = _fly(spec, 5, 400, seed=5, every=2, rate=0.3)
    got = _fly(spec, 5, 400, seed=5, every=2, rate=0.3, make=CompiledFilter)
    for a, b in zip(ref, got, strict=True):
        ea, eb = a["estimate"], b["estimate"]
        for name in ("position", "velocity", "euler", "euler_rate", "rotation"):
            np.testing.assert_allclose(getattr(eb, name), getattr(ea, name), rtol=0, atol=1e-12)
        for name, series in a["logged"].items():
            np.testing.assert_allclose(b["logged"][name], series, rtol=0, atol=1e-12, err_msg=name)
        for name in ("b", "P", "A", "dth", "dbg"):
            if name in a:
                np.testing.assert_allclose(b[name], a[name], rtol=0, atol=1e-12, err_msg=name)
