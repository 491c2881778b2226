# Issue 6, deliverable 1: the paper's configuration as the condition scenarios have it (1 kHz,
# discount 0.99 per step = a 0.1 s horizon, dmu = dbeta = 0.003 deg per step), 20 roll-outs each.
id: faithful
rollouts: 20
conditions: [still_air, young_thermal, thermal_death]
variants:
  faithful: {}
