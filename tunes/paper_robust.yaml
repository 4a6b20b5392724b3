# Which controller is safest after equal tuning? ppfc (the paper's), pid, smc and geometric each
# get 100 trials of the same 16 tuning samples; then the chosen gains and the untuned ones fly
# 32 held-out samples of the same distribution (docs/tune.md).
name: paper_robust
description: >-
  paper_safe.yaml (4 drones, the paper's helix, rho0 = 2.75, 0.25 m safety distance) for 10 s,
  with the distribution of sweeps/paper_robustness.yaml without its sensor noise: the three
  followers' starting positions jittered by up to 5 cm per axis and the amplitude of the
  sinusoidal force disturbance drawn in [0, 0.3] N (the paper: 0.1).
sweep:
  base: ../scenarios/paper_safe.yaml
  samples: 16              # tuning samples: 0..15 of SeedSequence(7)
  seed: 7
  duration: 10
  vary:
    drones[1].position: {jitter: 0.05}
    drones[2].position: {jitter: 0.05}
    drones[3].position: {jitter: 0.05}
    truth.force[0].amplitude: {uniform: [0.0, 0.3]}
controllers: [ppfc, pid, smc, geometric]
trials: 100                # complete trials per controller
test: {samples: 32}        # held out: samples 16..47 of the same SeedSequence(7)
objective:
  maximize: safe_fraction
  minimize: [rms_position_steady_m, rms_thrust_deviation_n]
sampler: {kind: tpe, seed: 0, startup_trials: 10}
# space: the defaults of ppfc_mj/tune/spaces.yaml (docs/tune.md)
