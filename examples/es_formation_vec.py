"""An evolution strategy (CMA-ES, ``cmaes``) learns a formation-keeping policy on batched worlds.

All four drones of ``scenarios/paper.yaml`` are agents (``control="acceleration"``, a 100 Hz
policy on 1 kHz physics) and fly the PD policy of ``examples/pd_policy_gym.py``::

    a = X_d_ddot - (kp E_i + kd E_dot_i) / h_ii      (per axis: kp, kd = exp(theta))

whose six log-gains ``theta`` CMA-ES learns from nothing but the episodes' rewards
(:class:`~ppfc_mj.env.reward.FormationReward`: formation error and safety margin). Each
generation flies ``--popsize`` candidates on ``--per`` worlds each, all in one batch
(``ppfc_mj.env.make_vec``'s core, every world its own sample: seed and a 5 cm start jitter of
every follower, with light sensor noise), for ``--duration`` s. Start: ``kp = kd = 0.5``.
At the end the best gains fly a fresh world and its ``summary.json`` and ``recording.rrd`` are
written as ``ppfc-mj run`` writes them::

    python examples/es_formation_vec.py --generations 12 --out runs/es_formation
    rerun runs/es_formation/recording.rrd
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from cmaes import CMA

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))

from pd_policy_gym import pd_policy  # noqa: E402

from ppfc_mj.env.batch import OBSERVATION, BatchCore  # noqa: E402

PAPER = ROOT / "scenarios" / "paper.yaml"
SETS = ["physics.control_rate=100", "sensors={position_noise: 0.002, velocity_noise: 0.01}"]
VARY = {f"drones[{i}].position": {"jitter": 0.05} for i in (1, 2, 3)}


def columns() -> dict[str, slice]:
    at, out = 0, {}
    for name, width in OBSERVATION:
        out[name], at = slice(at, at + width), at + width
    return out


def fly(core: BatchCore, gains: np.ndarray) -> np.ndarray:
    """Every world's episode with ``gains`` ``(W, 6)`` (kp, kd per axis); the mean reward per
    step of each world (an ended world's episode counts as far as it flew, its rest at the
    worst reward seen)."""
    cols, w = columns(), core.num_envs
    h = np.diag(core.coupling)[core.agents][:, None]
    kp, kd = gains[:, None, :3], gains[:, None, 3:]
    core.reset_worlds(np.ones(w, bool))
    total, steps = np.zeros(w), 0
    while not core.ended.all():
        obs = {k: core.obs[..., c] for k, c in cols.items()}
        live = ~core.ended
        core.step(pd_policy(obs, h, kp, kd))
        total += np.where(live, core.reward.mean(1), np.minimum(core.reward.mean(1), -10.0))
        steps += 1
    return total / steps


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generations", type=int, default=12, help="CMA-ES generations")
    ap.add_argument("--popsize", type=int, default=8, help="candidates per generation")
    ap.add_argument("--per", type=int, default=4, help="worlds (samples) per candidate")
    ap.add_argument("--duration", type=float, default=3.0, help="s of flight per episode")
    ap.add_argument("--seed", type=int, default=0, help="seed of CMA-ES and of the samples")
    ap.add_argument("--threads", type=int, default=None, help="threads stepping the worlds")
    ap.add_argument(
        "-o",
        "--out",
        type=Path,
        default=Path("runs/es_formation"),
        help="folder for the best policy's summary.json and recording.rrd",
    )
    ap.add_argument("--force", action="store_true", help="overwrite a run in --out")
    args = ap.parse_args(argv)
    w = args.popsize * args.per
    core = BatchCore(PAPER, num_envs=w, control="acceleration", terminate_on=(), vary=VARY,
                     overrides=[f"duration={args.duration}", *SETS], seed=args.seed,
                     threads=args.threads)  # fmt: skip
    es = CMA(mean=np.log(np.full(6, 0.5)), sigma=1.0, population_size=args.popsize,
             seed=args.seed)  # fmt: skip
    t0 = time.perf_counter()
    history = []
    for g in range(args.generations):
        thetas = [es.ask() for _ in range(args.popsize)]
        gains = np.repeat(np.exp(np.array(thetas)), args.per, axis=0)
        score = fly(core, gains).reshape(args.popsize, args.per).mean(1)
        es.tell([(theta, -s) for theta, s in zip(thetas, score, strict=True)])
        best = int(np.argmax(score))
        history.append(float(score[best]))
        kp, kd = np.exp(thetas[best][:3]), np.exp(thetas[best][3:])
        print(f"generation {g:2d}: best mean reward {score[best]:9.4f}  kp {np.round(kp, 2)}  "
              f"kd {np.round(kd, 2)}  ({time.perf_counter() - t0:.0f} s)", flush=True)  # fmt: skip
    start = np.exp(np.log(np.full(6, 0.5)))
    baseline = fly(core, np.repeat(start[None], w, 0)).mean()
    learned = np.exp(es.mean)
    final = fly(core, np.repeat(learned[None], w, 0))
    print(f"mean reward per step over {w} new samples: start gains {baseline:.4f}, learned "
          f"(the strategy's mean) {final.mean():.4f}; kp {np.round(learned[:3], 2)} kd "
          f"{np.round(learned[3:], 2)}; {time.perf_counter() - t0:.0f} s in all")  # fmt: skip
    written = core.write(0, args.out, force=args.force)
    print("wrote " + ", ".join(str(p) for p in written))
    core.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
