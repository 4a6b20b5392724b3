"""A hand-written PD policy flies one drone of the paper's formation through Gymnasium.

Drone 1 of ``scenarios/paper.yaml`` is the agent (``ppfc_mj.env.make_gym``, ``control=
"acceleration"``); the leader and the other followers are flown by the scenario's own PPF
controller, under the same physics, truth effects, sensors and safety metrics as ``ppfc-mj
run``. The policy sees only its observation (``docs/env.md``) and asks for the acceleration of
a PD on its formation error ``E_i = (H X_tilde)_i``, the error the funnel bounds::

    a = X_d_ddot - (kp E_i + kd E_dot_i) / h_ii      (kp = 9 1/s^2, kd = 6 1/s: a double pole
                                                     at -3 1/s; h_ii: the drone's row of H)

which the environment turns into collective thrust, roll and pitch (the yaw follows the
reference) through the position laws and the PID baseline's attitude loop. The episode ends on
a contact or a funnel breach, or when the scenario's duration runs out; its ``summary.json``
and ``recording.rrd`` are written as ``ppfc-mj run`` writes them::

    python examples/pd_policy_gym.py --duration 10 --out runs/pd_policy
    rerun runs/pd_policy/recording.rrd
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ppfc_mj.env import make_gym

ROOT = Path(__file__).resolve().parents[1]


def pd_policy(
    obs: dict[str, np.ndarray], h_ii: float, kp: float = 9.0, kd: float = 6.0
) -> np.ndarray:
    """The desired acceleration: a PD on the formation error, with the reference's feedforward
    (the neighbours' errors in ``E_i`` are left to them)."""
    pd = kp * obs["formation_error"] + kd * obs["formation_error_rate"]
    return obs["desired_accel"] - pd / h_ii


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "paper.yaml")
    ap.add_argument("--agent", type=int, default=1, help="the drone the policy flies")
    ap.add_argument("--duration", type=float, default=None, help="s (default: the scenario's)")
    ap.add_argument("--out", type=Path, default=Path("runs") / "pd_policy")
    ap.add_argument("--force", action="store_true", help="overwrite an earlier run in --out")
    args = ap.parse_args(argv)
    overrides = [] if args.duration is None else [f"duration={args.duration}"]
    env = make_gym(args.scenario, agent=args.agent, control="acceleration", overrides=overrides)
    h_ii = float(env.core.spec.topology.coupling[args.agent, args.agent])  # in-degree + pinning
    obs, info = env.reset()
    total, steps, done = 0.0, 0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(pd_policy(obs, h_ii))
        total, steps, done = total + reward, steps + 1, terminated or truncated
    summary = env.result().summary
    written = env.write(args.out, force=args.force)
    print(f"{steps} steps, {info['time']:.2f} s: episode ended by {info['reason']} "
          f"({info['detail'] or 'the scenario ran to its end'}); return {total:.1f}")  # fmt: skip
    print(
        f"min distance {summary['min_distance_m']:.3f} m (safety {summary['safety_distance_m']}"
        f" m), funnel breaches {summary['funnel_breaches']}, collisions {summary['collisions']}"
    )
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
