# Two lines of eight drones fly through each other to swap sides.
name: crossing_16
description: >-
  Sixteen paper drones hover in two lines of eight, 4 m apart, 2 m up, 0.8 m between lanes.
  At t = 1 s every offset goes to the other line's side over 5 s (formation_schedule, minimum
  jerk): drone i of one line flies head-on at drone i of the other, whose lane is only 0.1 m to
  the side, through each other's slots. Unfiltered, all eight pairs collide near the middle at
  t = 3.5 s. With the CBF safety filter the pairs brake and slide past each other (the 0.1 m
  offset gives the barrier a sideways normal) and every pair stays 0.3 m apart (D_s = 0.278 m by
  the filter's rule; measured 0.324 m). Every drone is pinned to its own slot (H = I); the
  funnel is wide (rho_inf = 1 m) because sliding past needs a detour.
duration: 10.0
seed: 0
physics: {timestep: 0.001, control_rate: 1000}
reference:
  path: {kind: hover, position: [0.0, 0.0, 0.0]}
  yaw: {kind: constant, value: 0.0}
drones:
  - {position: [-2.0, -2.8, 2.0], offset: [-2.0, -2.8, 0.0]}
  - {position: [-2.0, -2.0, 2.0], offset: [-2.0, -2.0, 0.0]}
  - {position: [-2.0, -1.2, 2.0], offset: [-2.0, -1.2, 0.0]}
  - {position: [-2.0, -0.4, 2.0], offset: [-2.0, -0.4, 0.0]}
  - {position: [-2.0, 0.4, 2.0], offset: [-2.0, 0.4, 0.0]}
  - {position: [-2.0, 1.2, 2.0], offset: [-2.0, 1.2, 0.0]}
  - {position: [-2.0, 2.0, 2.0], offset: [-2.0, 2.0, 0.0]}
  - {position: [-2.0, 2.8, 2.0], offset: [-2.0, 2.8, 0.0]}
  - {position: [2.0, -2.7, 2.0], offset: [2.0, -2.7, 0.0]}
  - {position: [2.0, -1.9, 2.0], offset: [2.0, -1.9, 0.0]}
  - {position: [2.0, -1.1, 2.0], offset: [2.0, -1.1, 0.0]}
  - {position: [2.0, -0.3, 2.0], offset: [2.0, -0.3, 0.0]}
  - {position: [2.0, 0.5, 2.0], offset: [2.0, 0.5, 0.0]}
  - {position: [2.0, 1.3, 2.0], offset: [2.0, 1.3, 0.0]}
  - {position: [2.0, 2.1, 2.0], offset: [2.0, 2.1, 0.0]}
  - {position: [2.0, 2.9, 2.0], offset: [2.0, 2.9, 0.0]}
topology:
  pinning: [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]
funnel: {rho0: 2.5, rho_inf: 1.0, decay: 1.0}
formation_schedule:
  - time: 1.0
    duration: 5.0
    offsets: [[2.0, -2.8, 0.0], [2.0, -2.0, 0.0], [2.0, -1.2, 0.0], [2.0, -0.4, 0.0], [2.0, 0.4, 0.0], [2.0, 1.2, 0.0], [2.0, 2.0, 0.0], [2.0, 2.8, 0.0],
              [-2.0, -2.7, 0.0], [-2.0, -1.9, 0.0], [-2.0, -1.1, 0.0], [-2.0, -0.3, 0.0], [-2.0, 0.5, 0.0], [-2.0, 1.3, 0.0], [-2.0, 2.1, 0.0], [-2.0, 2.9, 0.0]]
safety: {distance: 0.25}
safety_filter: {kind: cbf}
logging: {rate: 100}
expect:
  safe: true
  min_distance_m: {min: 0.3}
  collisions: {max: 0}
