# Issue 6, search step 3: eligibility traces. Watkins's Q(lambda) (soarlab.control.q_lambda) on the
# paper's features at 10 Hz, so credit reaches back over dt / (1 - eta lambda) seconds.
id: traces
rollouts: 4
conditions: [still_air, young_thermal, thermal_death]
base: {controller.type: qlambda, control_hz: 10}
grid:
  axes:
    horizon_s: [10]
    controller.params.trace_decay: [0.9, 0.97]
    controller.params.learning_rate: [0.01, 0.05]
