# Issue 6, search step 7: the last screen around the best young_refine cell (100 Hz, 0.5 s horizon,
# learning rate 0.1, zdot scale 1 m/s): control rate, learning rate and a tighter zdot scale.
id: young_last
rollouts: 20
conditions: [young_thermal]
base: {horizon_s: 0.5, controller.params.scale_zdot_mps: 1.0}
variants:
  hz1000_h0.5_lr0.1_zs1: {control_hz: 1000, controller.params.learning_rate: 0.1}
  hz100_h0.5_lr0.07_zs1: {control_hz: 100, controller.params.learning_rate: 0.07}
  hz100_h0.5_lr0.15_zs1: {control_hz: 100, controller.params.learning_rate: 0.15}
  hz100_h0.5_lr0.1_zs0.5: {control_hz: 100, controller.params.learning_rate: 0.1, controller.params.scale_zdot_mps: 0.5}
  hz100_h0.7_lr0.1_zs1: {control_hz: 100, controller.params.learning_rate: 0.1, horizon_s: 0.7}
  hz100_h0.5_lr0.1_zs1_eps0: {control_hz: 100, controller.params.learning_rate: 0.1, controller.params.epsilon: 0.0}
