# 1024 paper drones in a 32 x 32 grid, generated (ppfc_mj.formations), on the paper's helix.
name: grid_1024
description: >-
  The largest formation the schema allows: 1024 drones of the paper (Table 1) in a 32 x 32 grid
  with 1 m spacing, each hearing its four grid neighbours (nearest-neighbour graph, both ways),
  only the leader pinned to the paper's helix. Kept short (1 s) because the safety gate runs it
  in full in CI: building the MuJoCo model of 1024 drones takes about 8 s, the closed loop about
  2 ms per physics step (2 us per drone) on two cores. Every drone's nearest neighbour is found
  at every physics step with a cell list (ppfc_mj.sim.neighbours), so the minimum distance is
  over all 523,776 pairs; `ppfc-mj validate` prints the estimated memory and time of a longer run
  (--set duration=...). Rotor forces as external wrenches (physics.rotor_route: wrench).
duration: 1.0
seed: 0
physics: {timestep: 0.001, control_rate: 1000, rotor_route: wrench}
formation: {kind: grid, count: 1024, spacing: 1.0, topology: nearest}
funnel: {rho0: 2.5, rho_inf: 0.2, decay: 1.0}
safety: {distance: 0.25}
logging: {rate: 50}
