# Issue 6, search step 1: the horizon. The paper's discount 0.99 per 1 ms step looks dt/(1 - eta)
# = 0.1 s ahead, far shorter than a thermalling circle (~20 s at 25 deg) or the phugoid (~7 s).
# Control rate x horizon (seconds) x learning rate; increments keep the paper's 3 deg/s bank rate.
id: horizon
rollouts: 8
conditions: [still_air, young_thermal, thermal_death]
grid:
  axes:
    control_hz: [10, 100]
    horizon_s: [0.1, 1, 3, 10, 30]
    controller.params.learning_rate: [0.001, 0.01, 0.05]
