# Five drones climb in a line, change to a V on the way up, and the last one lands.
name: reconfigure
description: >-
  Five paper drones climb along x (0.5 m/s forward, 0.3 m/s up) in a line 0.8 m apart. At
  t = 3 s the offsets change to a V (0.8 m steps, 45 degrees) over 4 s along a minimum-jerk
  profile (formation_schedule); drones 1 and 2 cross the line to their wings. At t = 9 s drone 4
  leaves the formation and lands over 3 s where its slot was. The funnel is kept across both
  switches; the CBF safety filter keeps every pair D_s = 0.278 m apart (it does not act here:
  the closest pair stays 0.65 m apart).
duration: 14.0
seed: 0
physics: {timestep: 0.001, control_rate: 1000}
reference:
  path: {kind: line, start: [0.0, 0.0, 1.0], velocity: [0.5, 0.0, 0.3]}
  yaw: {kind: constant, value: 0.0}
drones:
  - {position: [0.0, 0.0, 1.0],  offset: [0.0, 0.0, 0.0]}
  - {position: [-0.8, 0.0, 1.0], offset: [-0.8, 0.0, 0.0]}
  - {position: [-1.6, 0.0, 1.0], offset: [-1.6, 0.0, 0.0]}
  - {position: [-2.4, 0.0, 1.0], offset: [-2.4, 0.0, 0.0]}
  - {position: [-3.2, 0.0, 1.0], offset: [-3.2, 0.0, 0.0]}
topology:
  pinning: [1, 0, 0, 0, 0]
  edges:
    - {receiver: 1, sender: 0}
    - {receiver: 2, sender: 0}
    - {receiver: 3, sender: 1}
    - {receiver: 4, sender: 2}
funnel: {rho0: 2.5, rho_inf: 0.3, decay: 1.0}
formation_schedule:
  - {time: 3.0, duration: 4.0, formation: {kind: v, spacing: 0.8, v_angle_deg: 45}}
  - {time: 9.0, duration: 3.0, leave: land, drones: [4]}
safety: {distance: 0.25}
safety_filter: {kind: cbf}
logging: {rate: 100}
expect:
  safe: true
  funnel_breaches: {max: 0}
