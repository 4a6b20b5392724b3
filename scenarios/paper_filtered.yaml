# paper.yaml with the collision-avoidance safety filter on (docs/safety_filter.md).
name: paper_filtered
description: >-
  paper.yaml (the paper's Tables 1 and 2, its gains, rho0 = 2.5) with the CBF safety filter
  between the controller's thrust vector and the attitude: every pair keeps the braking-distance
  barrier of Wang, Ames and Egerstedt (2017) for D_s = 0.278 m (the rule: safety.distance plus
  the lag margin 2 A tau^2). Unfiltered, the leader and follower 1 touch at t = 0.6 s
  (0.245 m); filtered the closest pair stays at 0.299 m, no contact, no funnel breach, and the
  position MSE after 5 s is unchanged to 0.1 %.
reproduces: paper             # print the paper's Table 3 beside the measured values
duration: 40.0
seed: 0
physics: {timestep: 0.001, control_rate: 1000, gravity: 9.8, floor_collisions: false}
platform:                     # Table 1; ideal bidirectional rotors
  mass: 1.0
  inertia: [1.25, 1.25, 2.5]
  arm_length: 0.1
truth:                        # Table 1: Delta_f1 = -0.01 X_dot, Delta_f2 = -0.012 Xi_dot, 0.1 sin(t)
  linear_drag: 0.01
  angular_drag: 0.012
  force: [{amplitude: 0.1, frequency: 1.0}]
  torque: [{amplitude: 0.1, frequency: 1.0}]
reference:                    # X_Ld = [2 sin t, 2 cos t, t], psi_d = sin t
  path: {kind: helix, radius: 2.0, angular_rate: 1.0, climb_rate: 1.0}
  yaw: {kind: sine, amplitude: 1.0, frequency: 1.0}
drones:                       # Table 2; a straight line 0.4 m apart along -x
  - {position: [2.0, 2.0, 0.0],   offset: [0.0, 0, 0]}
  - {position: [1.7, 1.7, 0.0],   offset: [-0.4, 0, 0], velocity: [0.3, 0.3, 0], attitude_deg: [10, 10, 10]}
  - {position: [1.25, 1.25, 0.0], offset: [-0.8, 0, 0], velocity: [0.2, 0.2, 0], attitude_deg: [20, 20, 20]}
  - {position: [0.85, 0.85, 0.0], offset: [-1.2, 0, 0], velocity: [0.1, 0.1, 0], attitude_deg: [30, 30, 30]}
topology:                     # leader pinned; leader -> followers 1 and 3; followers 1 <-> 2
  pinning: [1, 1, 0, 1]
  edges: [{receiver: 1, sender: 2, both_ways: true}]
funnel: {rho0: 2.5, rho_inf: 0.2, decay: 1.0}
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
safety: {distance: 0.25}
safety_filter: {kind: cbf}    # the rules' defaults: D_s 0.278 m, brake 4.41 m/s^2, gamma 16.7 s/m^2
logging: {rate: 100}
expect:
  safe: true
  min_distance_m: {min: 0.278}  # D_s: the line the barrier keeps
  funnel_breaches: {max: 0}
