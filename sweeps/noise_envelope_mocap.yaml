# The noise envelope on estimated states: mocap_lab.yaml's sensors (the mocap_lab preset) with
# every noise and bias term scaled by 1, 4, 16 and 64, each controller on the same samples (paired).
name: noise_envelope_mocap
description: >-
  mocap_lab.yaml (paper_safe's formation, an EKF on a Crazyflie-class IMU and 100 Hz motion
  capture) for 3 s (the start-up transient: the closest approach at t ~ 0.65 s and most of the
  funnel's convergence), with estimator.noise_scale on a grid of 1, 4, 16 and 64 (3 samples
  each, each sample its own seed:
  its own noise, biases and drop-outs) and the followers' starts jittered by up to 1 cm.
base: ../scenarios/mocap_lab.yaml
samples: 12
seed: 29
duration: 3
controllers: [ppfc, pid, smc, geometric]
vary:
  estimator.noise_scale: {grid: [1, 4, 16, 64]}
  drones[1].position: {jitter: 0.01}
  drones[2].position: {jitter: 0.01}
  drones[3].position: {jitter: 0.01}
