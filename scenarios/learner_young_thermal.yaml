# Learner research condition (issue 6): a young thermal, 300 s, the paper's settings. Each roll-out
# starts at a random point within 100 m of the thermal's centre with a random heading; the thermal
# (the paper's w* and zi) leaves latency at 5 s, is mature by 8.9 s (xi = 0.02, as in
# thermal_birth.yaml) and lives past the end of the flight. Judged against the `climb_rule` baseline
# flown from the same starts (same roll-out seeds).
id: learner_young_thermal
version: 1
description: Start within 100 m of a thermal being born; optimal is to circle up in it.
seed: 62
backend: pointmass
duration_s: 300
initial: {x_m: 0, y_m: 0, z_m: 300, V_mps: 15, heading_deg: 0, random_heading: true, random_offset_m: 100}
arena: {radius_m: 550}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  thermals:
    count: 0
    scripted:
      - {x_m: 0, y_m: 0, w_star_mps: 2.56, zi_m: 1401, t_birth_s: 0, t_off_s: 5, t_life_s: 600, xi: 0.02}
  noise: {horizontal_std_mps: 0.0, vertical_std_mps: 0.1, dt_s: 0.001}
controller:
  type: qlearning
  # The paper's settings (section 6), as in thermal_birth.yaml.
  params:
    epsilon: 0.01
    learning_rate: 0.001
    discount: 0.99
    dmu_deg: 0.003
    dbeta_deg: 0.003
    mu_max_deg: 25
    beta_max_deg: 45
    reading: post_action
  alpha: {mode: air_relative}
logging: {rate_hz: 10, theta_rate_hz: 1, figures: false}
