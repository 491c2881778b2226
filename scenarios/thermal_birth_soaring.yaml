# The closest learner candidate of the issue-6 search (docs/reproduction_learner.md), on the
# thermal_birth setting. It does NOT meet the issue's soaring criteria: it meets 4 of 5. Over 20
# roll-outs of each condition: still air, mean abs mu 1.0 deg and sink 1.002 x straight's; after a
# thermal's death, mean abs mu 3.9 deg; in the fixed learner_young_thermal (start circling within
# 100 m of a young thermal, 300 s), its median roll-out gains 47 m, but climb_rule gains 330 m from
# the same starts, and the criterion needs half of that. (A faster sibling, 0.5 s horizon and
# learning rate 0.1, gains 159 m but keeps 7.7 deg of bank after a death.)
# On this scenario itself (the paper's narrow thermal, 100 s) it does not climb either: 20 roll-outs
# lose a median 46.5 m (43-64 m; 0 climb), against 62.1 m for thermal_birth.yaml, with mean |mu| 7.4 deg
# (`soarlab batch scenarios/thermal_birth_soaring.yaml --rollouts 20`, altitude_change_m). Its climb
# shows in learner_young_thermal.yaml's wider, younger thermal (tests/study/test_soaring_regression.py).
# Changes from thermal_birth.yaml, and why:
# - control at 100 Hz (physics RK4 at the same 10 ms), increments 0.03 deg per step: the paper's
#   3 deg/s bank-rate limit;
# - discount 0.995 per 10 ms step: a horizon dt / (1 - eta) = 2 s instead of the paper's 0.1 s;
# - learning rate 0.05: TD(0) converges in about horizon / learning_rate = 40 s;
# - zdot scale 2.5 m/s instead of 5 m/s, so that a thermal's 1-2 m/s climb fills more of the range;
# - epsilon 0 (greedy): at a 0.5 s horizon and learning rate 0.1 it gained a median 131 m in the young
#   thermal, against 113 m with the paper's 0.01.
id: thermal_birth_soaring
version: 1
description: thermal_birth flown by the best issue-6 learner candidate (100 Hz, 2 s horizon).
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
logging: {rate_hz: 50}
