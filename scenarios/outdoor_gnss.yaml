# paper_safe's formation flown on estimated states outdoors: RTK-class GNSS (docs/estimation.md).
name: outdoor_gnss
description: >-
  paper_safe (rho0 = 2.75) with the controller fed by an error-state Kalman filter: a
  consumer-grade IMU at the control rate (accelerometer 4e-3 m/s^2/sqrt(Hz), gyroscope 5e-4
  rad/s/sqrt(Hz), turn-on biases 0.1 m/s^2 and 0.01 rad/s that walk), an RTK-class GNSS fix at
  10 Hz with 100 ms latency, 2 cm noise and 5 % of the fixes lost, and an AHRS-class attitude
  reference at 50 Hz with 1 deg noise (estimator.preset outdoor_gnss).
duration: 10.0
seed: 0
estimator: {kind: ekf, preset: outdoor_gnss}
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
funnel: {rho0: 2.75, rho_inf: 0.2, decay: 1.0}   # the one change from paper.yaml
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
logging: {rate: 100}
expect:                       # a measurement: outdoor GNSS is too coarse for this formation
  safe: false
  because: >-
    the 2 cm GNSS noise reaches the controller through the filter's estimate: the leader and
    follower 1, 15 mm above the safety line at their closest in paper_safe (t = 0.65 s), touch
    (0.246 m at t = 0.66 s), and drone 0's estimated y error leaves its 0.2 m steady funnel at
    t = 6.5 s; mocap_lab.yaml, the same formation on motion capture, stays safe
  min_distance_m: {max: 0.25}
  funnel_breaches: {min: 1}
