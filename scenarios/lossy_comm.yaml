# Communication: realistic.yaml flown distributed over a delayed, lossy, 50 Hz channel.
name: lossy_comm
description: >-
  realistic.yaml (a physical 1 kg quadrotor, rotors within [0, 6] N, 30 ms lag) flown
  distributed (each drone's formation error from its own measurement and what it has received)
  over a channel with 50 ms delay, 20 % of the messages lost and messages at 50 Hz.
duration: 40.0
seed: 0
physics: {timestep: 0.001, control_rate: 1000, gravity: 9.8, floor_collisions: false}
platform:                     # a physical drone, not Table 1
  mass: 1.0
  inertia: [0.0075, 0.0075, 0.013]
  arm_length: 0.1
  thrust_min: 0.0
  thrust_max: 6.0
  motor_time_constant: 0.03
truth:                        # Table 1: Delta_f1 = -0.01 X_dot, Delta_f2 = -0.012 Xi_dot, 0.1 sin(t)
  linear_drag: 0.01
  angular_drag: 0.012
  force: [{amplitude: 0.1, frequency: 1.0}]
  # 0.1 sin(t) rad/s^2 as in the paper's attitude model (d_Xi adds to Xi_ddot): I * 0.1 N m.
  # The paper's 0.1 N m on this 0.0075 kg m^2 airframe would be 13 rad/s^2 and on yaw would use
  # almost all of the 0.12 N m of yaw authority that [0, 6] N rotors have.
  torque: [{amplitude: [0.00075, 0.00075, 0.0013], frequency: 1.0}]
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
communication: {delay: 0.05, loss: 0.2, rate: 50}   # implies controller.coupling: distributed
safety: {distance: 0.25}
logging: {rate: 100}
expect:                       # measured: the start-up transient touches
  safe: false
  because: >-
    the leader and follower 1 close to 0.251 m in the start-up transient (t = 0.55 s) and
    their tilted hulls touch (t = 0.53 s); the same distributed flight over a perfect channel
    closes to 0.253 m without contact, the paper's H^-1 coupling to 0.256 m. After the
    transient the delayed, lossy messages (up to 0.16 s old) change the steady error by less
    than 0.1 mm
  min_distance_m: {min: 0.25}
