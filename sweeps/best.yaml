# Issue 6: the best candidates of the search on the fixed condition (young_refine, tradeoff), on all
# three conditions, 20 roll-outs each (the criteria table for docs/reproduction_learner.md).
id: best
rollouts: 20
conditions: [still_air, young_thermal, thermal_death]
base: {control_hz: 100, controller.params.scale_zdot_mps: 1.0}
variants:
  h0.5_lr0.1_scale_zdot_mps1.0: {horizon_s: 0.5, controller.params.learning_rate: 0.1}
  h1_lr0.05_scale_zdot_mps1.0: {horizon_s: 1, controller.params.learning_rate: 0.05}
  faithful: {control_hz: 1000, controller.params.scale_zdot_mps: 5.0}
  h0.5_lr0.1_zs2.5_eps0: {horizon_s: 0.5, controller.params.learning_rate: 0.1, controller.params.scale_zdot_mps: 2.5, controller.params.epsilon: 0.0}
  h2_lr0.05_zs2.5_eps0: {horizon_s: 2, controller.params.learning_rate: 0.05, controller.params.scale_zdot_mps: 2.5, controller.params.epsilon: 0.0}
