# How often does the paper's safe setting stay safe when the start, the disturbance and the
# sensors are not exactly the paper's? ppfc (the paper's controller) and pid (the cascaded PID
# baseline, gains from docs/baselines.md) fly the same 200 samples (paired).
name: paper_robustness
description: >-
  paper_safe.yaml (4 drones, the paper's helix, rho0 = 2.75, 0.25 m safety distance) for 20 s,
  with the three followers' starting positions jittered by up to 5 cm per axis, the amplitude
  of the sinusoidal force disturbance drawn in [0, 0.3] N (the paper: 0.1) and measurement
  noise: position noise in [0, 2] mm and velocity noise one of 0, 0.5, 1 and 2 cm/s
  (noisy_sensors.yaml: 2 cm/s already breaks ppfc's funnel).
base: ../scenarios/paper_safe.yaml
samples: 200
seed: 7
duration: 20
controllers: [ppfc, pid]
vary:
  drones[1].position: {jitter: 0.05}
  drones[2].position: {jitter: 0.05}
  drones[3].position: {jitter: 0.05}
  truth.force[0].amplitude: {uniform: [0.0, 0.3]}
  sensors.position_noise: {uniform: [0.0, 0.002]}
  sensors.velocity_noise: {choice: [0.0, 0.005, 0.01, 0.02]}
