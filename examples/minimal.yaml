# A complete scenario: three drones, a leader on the paper's helix and two followers.
# Every key left out takes its documented default (docs/scenarios.md): the paper's drone
# (1 kg, Table 1), its disturbances, its gains and the 0.25 m safety distance.
name: minimal                  # names the output folder and the recording
duration: 10.0                 # simulated seconds
drones:                        # drone 0 is the leader; offset: its slot relative to the leader (m)
  - {position: [2.0, 2.0, 0.0], offset: [0.0, 0.0, 0.0]}
  - {position: [1.6, 2.0, 0.0], offset: [-0.5, 0.0, 0.0]}
  - {position: [2.0, 1.6, 0.0], offset: [0.0, -0.5, 0.0], attitude_deg: [10, 0, 0]}
topology:                      # who measures whom
  pinning: [1, 1, 0]           # drones 0 and 1 see the leader's reference
  edges:                       # drone 2 measures drone 1 (receiver <- sender)
    - {receiver: 2, sender: 1}
funnel: {rho0: 2.5, rho_inf: 0.2, decay: 1.0}   # |E| < rho(t) = (rho0 - rho_inf) e^(-decay t) + rho_inf
expect: {safe: true}           # the safety gate (pytest --ppfc-scenarios) asserts it
