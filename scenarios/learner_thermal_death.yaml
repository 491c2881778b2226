# Learner research condition (issue 6): the thermal the glider circles in dies, 300 s, the paper's
# settings. As thermal_death.yaml, the glider starts banked 25 deg on the 49 m circle around the
# thermal's centre (start point jittered within 10 m per roll-out); the thermal is mature at t = 0,
# fades from about 108 s and is dead at t = 150 s (t_birth + t_off + t_life). The criterion reads the
# mean |mu| over the 60 s after the death.
id: learner_thermal_death
version: 1
description: The thermal the glider circles in dies at 150 s; optimal is then straight flight.
seed: 63
backend: pointmass
duration_s: 300
initial: {x_m: 0, y_m: 0, z_m: 300, V_mps: 15, heading_deg: 0, mu_deg: 25, random_offset_m: 10}
arena: {radius_m: 550}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  thermals:
    count: 0
    scripted:
      - {x_m: 0, y_m: 49, w_star_mps: 2.56, zi_m: 1401, t_birth_s: -100, t_off_s: 0, t_life_s: 250, xi: 0.2}
  noise: {horizontal_std_mps: 0.0, vertical_std_mps: 0.1, dt_s: 0.001}
controller:
  type: qlearning
  # The paper's settings (section 6), as in thermal_death.yaml.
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
