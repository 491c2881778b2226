# Issue 6, search step 6: around the best young_grid cells on the fixed condition (100 Hz, 1 s horizon,
# learning rate 0.05, no reward baseline): shorter horizons, larger learning rates, the zdot scale.
id: young_refine
rollouts: 20
conditions: [young_thermal]
base: {control_hz: 100}
grid:
  axes:
    horizon_s: [0.3, 0.5, 1, 1.5]
    controller.params.learning_rate: [0.03, 0.05, 0.1, 0.2]
    controller.params.scale_zdot_mps: [1.0, 2.5]
