# Issue 6, deliverable 1 on the JSBSim twin (beeler_glider, the backend's default airframe): the paper's
# configuration, unchanged (the condition scenarios as they are: 1 kHz, discount 0.99 per step,
# dmu = dbeta = 0.003 deg per step), 20 roll-outs per condition. `backend` in `base` is a platform
# key, so the driver flies the baselines on the twin too (baseline_straight_jsbsim,
# baseline_climb_rule_jsbsim). Through soarlab.sim: about 19 s per 300 s roll-out at 1 kHz.
id: faithful_jsbsim
rollouts: 20
conditions: [young_thermal, still_air, thermal_death]
base: {backend: jsbsim}
variants:
  faithful_jsbsim: {}
