# Issue 6, the JSBSim-twin criterion: the closest point-mass variant (4 of 5 criteria, `best.yaml`'s
# h2_lr0.05_zs2.5_eps0 and scenarios/thermal_birth_soaring.yaml), unchanged, on the twin
# (beeler_glider), 20 roll-outs per condition, against baselines flown on the twin from the same starts;
# and the variant that gains most on the point mass (0.5 s horizon, learning rate 0.1; 3 of 5).
# Through soarlab.sim: about 5-9 s per 300 s roll-out at 100 Hz.
id: best_jsbsim
rollouts: 20
conditions: [young_thermal, still_air, thermal_death]
base: {backend: jsbsim}
variants:
  h2_lr0.05_zs2.5_eps0_jsbsim: {control_hz: 100, horizon_s: 2, controller.params.learning_rate: 0.05, controller.params.scale_zdot_mps: 2.5, controller.params.epsilon: 0.0}
  h0.5_lr0.1_zs2.5_eps0_jsbsim: {control_hz: 100, horizon_s: 0.5, controller.params.learning_rate: 0.1, controller.params.scale_zdot_mps: 2.5, controller.params.epsilon: 0.0}
