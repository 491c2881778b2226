# Issue 6, deliverable 1 on the JSBSim twin (beeler_glider): the paper's configuration, unchanged.
id: faithful_jsbsim
rollouts: 20
conditions: [young_thermal]
variants:
  faithful_jsbsim: {backend: jsbsim}
