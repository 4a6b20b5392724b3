# Downwash: two drones fly into the wakes of two others, 0.8 m below them.
name: stacked
description: >-
  Four physical 1 kg quadrotors (platform.preset quad_1kg) on a line at 0.5 m/s, 2 m up: the
  leader and drone2 fly level, drone1 and drone3 start 1 m to the side and slide in 0.8 m below
  them, into their wakes (truth.downwash on). The position observers must absorb a downward push
  of up to 1.07 N (11 % of the lower drone's weight) that appears as it passes beneath.
duration: 20.0
seed: 0
physics: {timestep: 0.001, control_rate: 1000, gravity: 9.8}
platform: {preset: quad_1kg}
truth:
  downwash: true
  force: [{amplitude: 0.1, frequency: 1.0}]
  torque: [{amplitude: [0.00075, 0.00075, 0.0013], frequency: 1.0}]
reference:
  path: {kind: line, start: [0.0, 0.0, 2.0], velocity: [0.5, 0.0, 0.0]}
  yaw: {kind: constant, value: 0.0}
drones:
  - {position: [0.0, 0.0, 2.0],  offset: [0.0, 0.0, 0.0]}
  - {position: [0.0, 1.0, 1.2],  offset: [0.0, 0.0, -0.8]}
  - {position: [-1.0, 0.0, 2.0], offset: [-1.0, 0.0, 0.0]}
  - {position: [-1.0, -1.0, 1.2], offset: [-1.0, 0.0, -0.8]}
topology:                     # the leader pinned; 1 and 2 hear the leader, 3 hears 2
  pinning: [1, 0, 0, 0]
  edges:
    - {receiver: 1, sender: 0}
    - {receiver: 2, sender: 0}
    - {receiver: 3, sender: 2}
funnel: {rho0: 2.0, rho_inf: 0.2, decay: 1.0}
safety: {distance: 0.25}
expect:                       # measured: the observers absorb the wake
  safe: true
  min_distance_m: {min: 0.75}
  because: >-
    the wake pushes drone1 and drone3 down with up to 1.07 N once beneath; their position
    observers take it for a disturbance (steady error 6 mm against 4 mm without downwash)
