# 64 paper drones in an 8 x 8 grid 0.5 m apart, starts jittered: the benchmark's dense-grid task.
name: dense_grid_64
description: >-
  grid_64.yaml at half its spacing: 64 paper drones (Table 1) 0.5 m apart in an 8 x 8 grid,
  each hearing its four grid neighbours (nearest-neighbour graph), only the leader pinned to
  the paper's helix; every drone starts up to 0.1 m off its slot per axis (formation jitter,
  seed 0: the closest pair, drones 1 and 9, starts 0.313 m apart). Safe without the safety
  filter (minimum 0.311 m); with it, the filter's distance is lowered to fit the closest start
  (docs/safety_filter.md, "The formation's room").
duration: 10.0
seed: 0
physics: {timestep: 0.001, control_rate: 1000, rotor_route: wrench}
formation: {kind: grid, count: 64, spacing: 0.5, jitter: 0.1, topology: nearest}
funnel: {rho0: 2.5, rho_inf: 0.2, decay: 1.0}
safety: {distance: 0.25}
logging: {rate: 100}
