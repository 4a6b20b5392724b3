# The formation-safety benchmark: every task a sweep (docs/benchmark.md). Changing a task, or a
# scenario a task flies, changes the suite's digest: bump `version` and register the new digest
# (ppfc_mj/benchmark/suite.py, DIGESTS); tests/test_benchmark.py holds the two together.
name: formation-safety
version: "1"
description: >-
  Eleven tasks of multi-drone formation flight, each a Monte-Carlo sweep flown by every
  controller on the same samples (paired): is the formation safe (no contact, no pair at or
  below the safety distance, no funnel breach), how close do drones come, what does it cost?
tasks:
  paper:
    title: The paper's formation
    tests: >-
      Four paper drones on the paper's helix (paper_safe.yaml, rho0 = 2.75) with the
      followers' starts jittered by up to 5 cm per axis and the sinusoidal force disturbance's
      amplitude in [0, 0.2] N (the paper: 0.1).
    why: >-
      The nominal case: follower 1 closes on the leader near t = 0.65 s (0.265 m on the paper's
      start, a 15 mm margin), so start jitter alone moves samples across the 0.25 m line.
    base: ../scenarios/paper_safe.yaml
    samples: 48
    seed: 28001
    duration: 12
    vary:
      drones[1].position: {jitter: 0.05}
      drones[2].position: {jitter: 0.05}
      drones[3].position: {jitter: 0.05}
      truth.force[0].amplitude: {uniform: [0.0, 0.2]}
  crossing:
    title: Crossing lines
    tests: >-
      Two lines of eight drones swap sides head-on (crossing_16.yaml), each lane 0.1 m beside
      the oncoming one; the first drone of each line starts up to 5 cm off.
    why: >-
      No formation law avoids a head-on crossing: without the safety filter every pair
      collides near t = 3.5 s (safe fraction 0); this task measures what a filter (or a
      controller's own avoidance) buys.
    base: ../scenarios/crossing_16.yaml
    samples: 24
    seed: 28002
    duration: 7
    vary:
      drones[0].position: {jitter: 0.05}
      drones[8].position: {jitter: 0.05}
    quick: {duration: 0.5}
  dense_grid:
    title: A dense grid
    tests: >-
      64 paper drones 0.5 m apart (benchmark/tasks/dense_grid_64.yaml: starts jittered by up
      to 0.1 m, the closest pair 0.313 m apart, the same start in every sample), measured with
      position noise up to 2 mm and velocity noise up to 5 mm/s.
    why: >-
      The margin to the 0.25 m line is a few centimetres at the start and a safety filter
      sized for sparse formations fights the slots (docs/safety_filter.md, "The formation's
      room"); filter on and off must both keep the funnels.
    base: tasks/dense_grid_64.yaml
    samples: 12
    seed: 28003
    duration: 5
    vary:
      sensors.position_noise: {uniform: [0.0, 0.002]}
      sensors.velocity_noise: {uniform: [0.0, 0.005]}
    quick: {duration: 0.3, set: {formation.count: 16}}
  turning_ring:
    title: A turning ring
    tests: >-
      A hexagon of seven drones around a pinned leader (ring_7.yaml) on a level circle, turning
      with the path; three followers start up to 10 cm off their slots.
    why: >-
      The slots' relative velocities and accelerations come from the turn (0.5 m/s,
      0.25 m/s^2); the ring is 1 m apart, so this task mostly measures tracking, not near
      misses.
    base: ../scenarios/ring_7.yaml
    samples: 32
    seed: 28004
    duration: 8
    vary:
      drones[1].position: {jitter: 0.1}
      drones[3].position: {jitter: 0.1}
      drones[5].position: {jitter: 0.1}
  wind:
    title: Wind with gusts
    tests: >-
      windy.yaml (realistic rotors, Dryden turbulence, a 1-cosine side gust at 15 s) with the
      mean wind along x in [0, 4] m/s and the gust's amplitude jittered by up to 2 m/s per
      axis.
    why: >-
      The drag of a 9 m/s airspeed is a few newtons on 6 N rotors; the observers must absorb
      it, and the start-up transient already brings the leader and follower 1 near 0.36 m.
    base: ../scenarios/windy.yaml
    samples: 32
    seed: 28005
    duration: 18
    vary:
      truth.wind.mean[0]: {uniform: [0.0, 4.0]}
      truth.wind.gusts[0].amplitude: {jitter: 2.0}
  rotor_degradation:
    title: A mild rotor degradation
    tests: >-
      rotor_fault.yaml's fault made mild: rotor 0 of follower 1 keeps 70 to 95 % of its thrust
      from t = 4 s on, unknown to the controller.
    why: >-
      The mixer still allocates to four equal rotors: the lost thrust is a torque and a force
      the observers must learn; how much of it a controller tolerates decides the row.
    base: ../scenarios/rotor_fault.yaml
    samples: 32
    seed: 28006
    duration: 10
    set:
      faults[0].time: 4.0
    vary:
      faults[0].thrust_factor: {uniform: [0.7, 0.95]}
  lossy_channel:
    title: A lossy channel
    tests: >-
      lossy_comm.yaml (distributed formation error over a 50 Hz channel) with 0 to 40 % of the
      messages lost and a delay of 20, 50 or 80 ms.
    why: >-
      The start-up transient brings the leader and follower 1 to 0.251 m even over a perfect
      channel (their tilted hulls touch): the safe fraction is low for a reason the channel
      does not cause; the steady error shows what the channel does.
    base: ../scenarios/lossy_comm.yaml
    samples: 32
    seed: 28007
    duration: 10
    vary:
      communication.loss: {uniform: [0.0, 0.4]}
      communication.delay: {choice: [0.02, 0.05, 0.08]}
  noisy_sensors:
    title: Noisy sensors
    tests: >-
      noisy_sensors.yaml (motion-capture position noise, velocity noise, gyroscope noise) with
      the velocity noise in [0.5, 2] cm/s.
    why: >-
      The observers (gain 250 /s) multiply velocity noise: at 2 cm/s ppfc's errors reach the
      edge of the 0.2 m steady funnel (a breach without any near miss), at 1 cm/s they do not.
    base: ../scenarios/noisy_sensors.yaml
    samples: 32
    seed: 28008
    duration: 15
    vary:
      sensors.velocity_noise: {uniform: [0.005, 0.02]}
  model_mismatch:
    title: A model mismatch
    tests: >-
      model_mismatch.yaml: controllers that believe each 1 kg drone weighs 0.8 to 1.2 kg.
    why: >-
      A wrong mass is a constant force of up to 2 m/s^2 per drone that the feed-forward gets
      wrong and the observers (or the integrators) must absorb.
    base: ../scenarios/model_mismatch.yaml
    samples: 32
    seed: 28009
    duration: 10
    vary:
      controller.model.mass: {uniform: [0.8, 1.2]}
  obstacles:
    title: Obstacles
    tests: >-
      obstacle_pass.yaml: a diamond of four realistic drones flies past a column that stands in
      the way of three of them; the column moves by up to 10 cm per axis.
    why: >-
      Without the safety filter two drones touch the column and the run diverges; no shipped
      controller avoids obstacles by itself, so the rows without the filter are unsafe by
      design.
    base: ../scenarios/obstacle_pass.yaml
    samples: 24
    seed: 28010
    duration: 12
    vary:
      obstacles[0].center: {jitter: 0.1}
    quick: {duration: 0.5}
  reconfiguration:
    title: A reconfiguration
    tests: >-
      reconfigure.yaml: five drones climb in a line, switch to a V at 3 s (drones 1 and 2 cross
      the line to their wings) and drone 4 lands at 9 s; the starts are jittered by up to 5 cm.
    why: >-
      The closest pair stays 0.65 m apart on the nominal start: a row here is lost to a
      funnel breach across a switch, not to a near miss.
    base: ../scenarios/reconfigure.yaml
    samples: 24
    seed: 28011
    duration: 13
    vary:
      drones[1].position: {jitter: 0.05}
      drones[2].position: {jitter: 0.05}
