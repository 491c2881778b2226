# Issue 6, search step 10: greedy learners on the two criteria that conflict (young-thermal gain and
# abs mu after a death): control rate x horizon x learning rate x zdot scale.
id: tradeoff
rollouts: 20
conditions: [young_thermal, thermal_death]
base: {controller.params.epsilon: 0.0}
grid:
  axes:
    control_hz: [10, 100]
    horizon_s: [0.3, 0.5, 1, 2]
    controller.params.learning_rate: [0.05, 0.1, 0.2]
    controller.params.scale_zdot_mps: [1.0, 2.5]
