# 256 paper drones in a 16 x 16 grid, generated (ppfc_mj.formations), chain graph.
name: grid_256
description: >-
  The largest shipped formation: 256 drones of the paper in a 16 x 16 grid with 1 m spacing on
  the paper's helix. Chain graph: a drone hears its left neighbour in its row, the first drone of
  a row hears the first drone of the row ahead (a comb of depth 30). Kept short (5 s) and logged
  at 20 Hz because the safety gate runs it in full; the minimum distance is over all 32,640
  pairs at every physics step (each drone's nearest neighbour, by a cell list). Rotor forces as external wrenches (physics.rotor_route: wrench); with site actuators a
  physics step would cost about 10x more.
duration: 5.0
seed: 0
physics: {timestep: 0.001, control_rate: 1000, rotor_route: wrench}
formation: {kind: grid, count: 256, spacing: 1.0, topology: chain}
funnel: {rho0: 2.5, rho_inf: 0.2, decay: 1.0}
safety: {distance: 0.25}
logging: {rate: 20}
