# Your controllers in a Monte-Carlo sweep beside the paper's (docs/tutorial-controller.md):
# every sample (the followers' starts jittered, the disturbance drawn) is flown by each controller
# of the list, paired. my_controller:FormationPD has no compiled step: it flies on the numpy
# backend (the sweep says so); my_cascade:CascadePD on its compiled step.
#   PYTHONPATH=examples ppfc-mj sweep examples/my_sweep.yaml -o runs/my_sweep
name: my_sweep
description: paper_safe.yaml, 8 samples of 10 s, flown by ppfc and both tutorial controllers.
base: ../scenarios/paper_safe.yaml
samples: 8
seed: 3
duration: 10.0
controllers: [ppfc, "my_cascade:CascadePD", "my_controller:FormationPD"]
vary:
  drones[1].position: {jitter: 0.03}
  drones[2].position: {jitter: 0.03}
  truth.force[0].amplitude: {uniform: [0.05, 0.2]}
