# A diamond of four drones flies through a column: the safety filter takes them around it.
name: obstacle_pass
description: >-
  Four realistic drones (rotors [0, 6] N, 30 ms motor lag) in a diamond 0.8 m long and 0.8 m
  wide fly along x at 0.8 m/s, 1 m up, through a vertical column (radius 0.3 m, 3 m tall) that
  stands 0.25 m to the left of the leader's path: drones 0, 1 and 3 would fly into it (without
  the filter two of them touch it and the run diverges). The CBF safety filter keeps every
  drone's centre 0.168 m from its surface (the rule: obstacle_clearance plus the lag margin
  2 alpha tau^2 with tau = 0.07 s; measured: 0.191 m) and every pair 0.336 m apart; the
  formation squeezes past and closes up again. The funnel is wide (rho_inf = 1 m) because the
  detour is the point of the scenario; the filter takes the errors to 0.67 of it.
duration: 12.0
seed: 0
physics: {timestep: 0.001, control_rate: 1000, gravity: 9.8, floor_collisions: false}
platform:
  mass: 1.0
  inertia: [0.0075, 0.0075, 0.013]
  arm_length: 0.1
  thrust_min: 0.0
  thrust_max: 6.0
  motor_time_constant: 0.03
truth:
  linear_drag: 0.01
  angular_drag: 0.012
  force: [{amplitude: 0.1, frequency: 1.0}]
  torque: [{amplitude: [0.00075, 0.00075, 0.0013], frequency: 1.0}]
reference:
  path: {kind: line, start: [0.0, 0.0, 1.0], velocity: [0.8, 0.0, 0.0]}
  yaw: {kind: constant, value: 0.0}
drones:
  - {position: [0.0, 0.0, 1.0],   offset: [0.0, 0.0, 0.0]}
  - {position: [-0.8, 0.4, 1.0],  offset: [-0.8, 0.4, 0.0]}
  - {position: [-0.8, -0.4, 1.0], offset: [-0.8, -0.4, 0.0]}
  - {position: [-1.6, 0.0, 1.0],  offset: [-1.6, 0.0, 0.0]}
topology:
  pinning: [1, 0, 0, 0]
  edges:
    - {receiver: 1, sender: 0}
    - {receiver: 2, sender: 0}
    - {receiver: 3, sender: 1}
    - {receiver: 3, sender: 2}
funnel: {rho0: 2.5, rho_inf: 1.0, decay: 1.0}
controller:
  kp1: [2, 2, 1]
  kp2: [10, 1, 0.4]
  ka1: [2, 2, 2]
  ka2: [20, 50, 30]
  beta_position: 0.5
  beta_attitude: 0.5
  width_position: 0.5
  width_attitude: 0.5
  observer: {enabled: true, gain_position: 250, gain_attitude: 250}
  network: {enabled: true, scale: 250, gamma: 1, leakage: 2}
  command_filter: {natural_frequency: 50, damping: 1.0}
obstacles:
  - {kind: cylinder, center: [5.0, 0.25, 1.0], radius: 0.3, height: 3.0}
safety: {distance: 0.25, obstacle_clearance: 0.125}
safety_filter: {kind: cbf}
logging: {rate: 100}
expect:
  safe: true
  obstacle_clearance_min_m: {min: 0.168}  # the filter's obstacle_distance (its rule)
  obstacle_contacts: {max: 0}
  funnel_breaches: {max: 0}
