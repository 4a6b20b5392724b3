# The default search space of each controller kind (docs/tune.md): key paths as --set spells
# them, each a range {low, high, log}; lists give one parameter per entry (per-axis gains x, y,
# z). A tune file's `space.<kind>` replaces its kind's entry here as a whole. Every range holds
# the kind's untuned gains (the paper's for ppfc, the rule of docs/baselines.md for the
# baselines, on paper_safe.yaml) about in its middle on a log scale: a factor of about 4 either
# way. The untuned gains are flown as well and kept when no trial beats them.
ppfc:
  controller.kp1: {low: [0.5, 0.5, 0.25], high: [8, 8, 4], log: true}
  controller.kp2: {low: [2.5, 0.25, 0.1], high: [40, 4, 1.6], log: true}
  controller.beta_position: {low: 0.1, high: 2.0, log: true}
  controller.width_position: {low: 0.1, high: 2.0, log: true}
pid:
  controller.pid.kp: {low: [8.5, 1.4, 0.5], high: [137, 22.4, 7.9], log: true}
  controller.pid.kd: {low: [3.5, 1.1, 0.66], high: [55.8, 17.6, 10.5], log: true}
  controller.pid.ki: {low: [5.2, 0.4, 0.083], high: [82.6, 6.4, 1.33], log: true}
smc:
  controller.smc.surface: {low: [0.5, 0.5, 0.25], high: [8, 8, 4], log: true}
  controller.smc.linear_gain: {low: [2.5, 0.25, 0.1], high: [40, 4, 1.6], log: true}
  controller.smc.switching_gain: {low: 0.025, high: 0.4, log: true}
  controller.smc.boundary_layer: {low: 0.025, high: 0.4, log: true}
geometric:
  controller.geometric.kx: {low: [5.5, 1.0, 0.35], high: [88, 16, 5.6], log: true}
  controller.geometric.kv: {low: [3.25, 1.0, 0.6], high: [52, 16, 9.6], log: true}
