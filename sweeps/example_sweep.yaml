# A small example of `soarlab sweep`: the still-air scenario, shortened to 2 s at 100 Hz, flown with
# two learning rates x two discounts, two seeded roll-outs per grid point (8 roll-outs in all).
scenario: ../scenarios/still_air.yaml
grid:
  controller.params.learning_rate: [0.001, 0.01]
  controller.params.discount: [0.99, 0.999]
seeds: 2
overrides:
  - duration_s=2
  - timing.control_dt_s=0.01
