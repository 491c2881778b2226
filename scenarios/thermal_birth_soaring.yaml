# The best learner candidate of the issue-6 search (docs/reproduction_learner.md), on the
# thermal_birth setting. It does NOT meet the issue's soaring criteria: over 8 screened roll-outs of
# learner_young_thermal it lost a median 54 m in 300 s (the climb_rule baseline: see the results
# table), against 207 m for the paper's configuration. Changes from thermal_birth.yaml, and why:
# - control at 100 Hz (physics RK4 at the same 10 ms), increments 0.03 deg per step: the paper's
#   3 deg/s bank-rate limit;
# - discount 0.9967 per 10 ms step: a horizon dt / (1 - eta) = 3 s instead of the paper's 0.1 s
#   (0.99 per 1 ms step), long enough to see a bank's effect through the phugoid (~7 s period);
# - learning rate 0.05: TD(0) converges in about horizon / learning_rate seconds (3 s / 0.05 = 60 s),
#   the paper's 0.001 would need 3000 s.
id: thermal_birth_soaring
version: 1
description: thermal_birth flown by the best issue-6 learner candidate (100 Hz, 3 s horizon).
seed: 2
backend: pointmass
duration_s: 100
initial: {x_m: -150, y_m: 0, z_m: 300, V_mps: 15, heading_deg: 0}
arena: {radius_m: 550}
timing: {control_dt_s: 0.01, physics_substeps: 1}
atmosphere:
  thermals:
    count: 0
    scripted:
      - {x_m: 0, y_m: 0, w_star_mps: 2.56, zi_m: 1401, t_birth_s: 0, t_off_s: 5, t_life_s: 200, xi: 0.02}
  noise: {horizontal_std_mps: 0.0, vertical_std_mps: 0.1, dt_s: 0.001}
controller:
  type: qlearning
  params:
    epsilon: 0.01
    learning_rate: 0.05
    discount: 0.9966666666666667
    dmu_deg: 0.03
    dbeta_deg: 0.03
    mu_max_deg: 25
    beta_max_deg: 45
    reading: post_action
  alpha: {mode: air_relative}
logging: {rate_hz: 50}
