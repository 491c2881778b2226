# The closest issue-6 learner candidate (the same settings as thermal_birth_soaring.yaml; the changes
# and why are listed there) in the condition where it does circle and climb: learner_young_thermal.yaml's
# start, circling within 100 m of a young, wide thermal (zi 3000 m), for 300 s. Over that condition's 20
# seeded roll-outs it holds a mean |mu| of 22 deg in lift and gains a median 47.1 m (13 of 20 climb;
# `soarlab batch scenarios/learner_young_thermal_soaring.yaml --rollouts 20`); on the JSBSim twin
# (--backend jsbsim) a median 100 m (14 of 20). climb_rule gains 330 m from the same starts: the
# variant meets 4 of the issue's 5 criteria, not "half of climb_rule" (docs/reproduction_learner.md;
# tests/study/test_soaring_regression.py pins that it circles and climbs).
id: learner_young_thermal_soaring
version: 1
description: The closest issue-6 learner (100 Hz, 2 s horizon) started circling near a young thermal.
seed: 62
backend: pointmass
duration_s: 300
initial: {x_m: 0, y_m: 0, z_m: 300, V_mps: 16.75, gamma_deg: 1.0, heading_deg: 0, mu_deg: 25, random_offset_m: 40}
arena: {radius_m: 550}
timing: {control_dt_s: 0.01, physics_substeps: 1}
atmosphere:
  thermals:
    count: 0
    scripted:
      - {x_m: 0, y_m: 61, w_star_mps: 2.56, zi_m: 3000, t_birth_s: -11, t_off_s: 5, t_life_s: 600, xi: 0.02}
  noise: {horizontal_std_mps: 0.0, vertical_std_mps: 0.1, dt_s: 0.001}
controller:
  type: qlearning
  params:
    epsilon: 0.0
    learning_rate: 0.05
    discount: 0.995
    dmu_deg: 0.03
    dbeta_deg: 0.03
    mu_max_deg: 25
    beta_max_deg: 45
    scale_zdot_mps: 2.5
    reading: post_action
  alpha: {mode: air_relative}
logging: {rate_hz: 10, theta_rate_hz: 1, figures: false}
