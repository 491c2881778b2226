# Issue 6, search step 5: a wider screen on the fixed young-thermal condition (the fast engine flies a
# 20-roll-out cell at 100 Hz in about 1.5 s): horizon x learning rate x reward baseline x zdot scale.
id: young_grid
rollouts: 20
conditions: [young_thermal]
base: {control_hz: 100}
grid:
  axes:
    horizon_s: [1, 3, 10]
    controller.params.learning_rate: [0.01, 0.05, 0.1]
    controller.params.reward_baseline_mps: [0.0, -0.7]
    controller.params.scale_zdot_mps: [1.0, 2.5, 5.0]
    controller.params.epsilon: [0.0, 0.01]
