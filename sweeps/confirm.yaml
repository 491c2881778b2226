# Issue 6, search step 9: the best horizon.yaml screen cells on the fixed condition (8 roll-outs there)
# confirmed over 20 roll-outs, with neighbours, on the young thermal and the thermal death.
id: confirm
rollouts: 20
conditions: [young_thermal, thermal_death]
variants:
  hz10_h0.1_lr0.05: {control_hz: 10, horizon_s: 0.1, controller.params.learning_rate: 0.05}
  hz10_h0.1_lr0.1: {control_hz: 10, horizon_s: 0.1, controller.params.learning_rate: 0.1}
  hz10_h0.3_lr0.05: {control_hz: 10, horizon_s: 0.3, controller.params.learning_rate: 0.05}
  hz10_h0.1_lr0.05_eps0: {control_hz: 10, horizon_s: 0.1, controller.params.learning_rate: 0.05, controller.params.epsilon: 0.0}
  hz10_h0.1_lr0.05_zs1: {control_hz: 10, horizon_s: 0.1, controller.params.learning_rate: 0.05, controller.params.scale_zdot_mps: 1.0}
  hz100_h0.1_lr0.05: {control_hz: 100, horizon_s: 0.1, controller.params.learning_rate: 0.05}
