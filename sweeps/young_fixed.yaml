# Issue 6, search step 4: the fixed young-thermal condition (trimmed start, thermal out of latency at
# t = 0; docs/reproduction_learner.md). Re-flies the faithful configuration and the best screen cells,
# then the untried candidates, 20 roll-outs each, on the young thermal only (the blocker).
id: young_fixed
rollouts: 20
conditions: [young_thermal]
base: {control_hz: 100}
variants:
  hz100_h3_lr0.05: {horizon_s: 3, controller.params.learning_rate: 0.05}
  hz100_h1_lr0.01: {horizon_s: 1, controller.params.learning_rate: 0.01}
  hz100_h0.1_lr0.001: {horizon_s: 0.1, controller.params.learning_rate: 0.001}
  h3_lr0.05_base-0.7: {horizon_s: 3, controller.params.learning_rate: 0.05, controller.params.reward_baseline_mps: -0.7}
  h3_lr0.05_zs1: {horizon_s: 3, controller.params.learning_rate: 0.05, controller.params.scale_zdot_mps: 1.0}
  h2_lr0.05: {horizon_s: 2, controller.params.learning_rate: 0.05}
  h5_lr0.05: {horizon_s: 5, controller.params.learning_rate: 0.05}
  h3_lr0.1: {horizon_s: 3, controller.params.learning_rate: 0.1}
  h3_lr0.02: {horizon_s: 3, controller.params.learning_rate: 0.02}
  h3_lr0.05_per_action: {horizon_s: 3, controller.params.learning_rate: 0.05, controller.params.reading: per_action}
  h3_lr0.05_increment: {horizon_s: 3, controller.params.learning_rate: 0.05, controller.params.reading: increment}
  faithful: {control_hz: 1000}
