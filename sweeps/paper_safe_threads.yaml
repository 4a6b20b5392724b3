# The threaded engine's measurement: 100 samples of paper_safe.yaml at its full 40 s, the followers'
# starts jittered by up to 2 cm per axis and the disturbance's amplitude drawn around the
# paper's 0.1 N, flown by ppfc. Run it with --executor threads and --executor local: the rows
# are the same but for their wall-time columns (docs/speed.md, "Engines").
name: paper_safe_threads
description: >-
  paper_safe.yaml for its full 40 s, 100 samples: follower starts jittered by up to 2 cm per
  axis, force disturbance amplitude uniform in [0.05, 0.15] N; ppfc only.
base: ../scenarios/paper_safe.yaml
samples: 100
seed: 17
controllers: [ppfc]
vary:
  drones[1].position: {jitter: 0.02}
  drones[2].position: {jitter: 0.02}
  drones[3].position: {jitter: 0.02}
  truth.force[0].amplitude: {uniform: [0.05, 0.15]}
