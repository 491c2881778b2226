# Issue 6, search step 8: greedy (epsilon 0) learners around the best young_last cell, on the young
# thermal and the thermal death (the two criteria the best cells miss).
id: greedy
rollouts: 20
conditions: [young_thermal, thermal_death]
base: {control_hz: 100, controller.params.scale_zdot_mps: 1.0, controller.params.epsilon: 0.0}
grid:
  axes:
    horizon_s: [0.5, 0.7, 1]
    controller.params.learning_rate: [0.1, 0.15]
