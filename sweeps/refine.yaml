# Issue 6, search step 2: around the best screen cell of horizon.yaml (100 Hz, 3 s horizon, learning
# rate 0.05): horizon, learning rate, and a reward baseline (the energy rate minus the ~0.7 m/s still-air
# sink of straight flight, so that only lift pays).
id: refine
rollouts: 8
conditions: [still_air, young_thermal, thermal_death]
base: {control_hz: 100}
grid:
  axes:
    horizon_s: [2, 3, 5]
    controller.params.learning_rate: [0.05, 0.1]
    controller.params.reward_baseline_mps: [0.0, -0.7]
