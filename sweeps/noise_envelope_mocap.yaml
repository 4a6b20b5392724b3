# The noise envelope on estimated states: mocap_lab.yaml's sensors (the mocap_lab preset) with
# every noise and bias term scaled by 1 to 64, each controller on the same samples (paired).
name: noise_envelope_mocap
description: >-
  mocap_lab.yaml (paper_safe's formation, an EKF on a Crazyflie-class IMU and 100 Hz motion
  capture) for 3 s (the start-up transient: the closest approach at t ~ 0.65 s and most of the
  funnel's convergence), with estimator.noise_scale on a grid of 1, 2, 4, 8, 16, 32 and 64
  (20 samples each, each sample its own seed: its own noise, biases and drop-outs), from the
  scenario's own start: a start jitter would move samples across the 0.25 m line by itself
  (paper_safe's margin is 15 mm), and this sweep measures the noise. A controller's envelope
  is the largest scale at which at least 19 of its 20 samples (95 %) are safe.
base: ../scenarios/mocap_lab.yaml
samples: 140
seed: 29
duration: 3
controllers: [ppfc, pid, smc, geometric]
vary:
  estimator.noise_scale: {grid: [1, 2, 4, 8, 16, 32, 64]}
