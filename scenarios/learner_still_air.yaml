# Learner research condition (issue 6): still air for 300 s, the paper's settings. The still_air
# scenario with a random heading per roll-out and an arena wide enough (radius 5 km > 300 s x 15 m/s)
# that the guard never turns the glider: a guard turn banks 25 deg and would hide the learner's own
# bank in mean |mu|. Judged against the `straight` baseline flown from the same starts.
id: learner_still_air
version: 1
description: Still air with a noisy downdraft, 300 s; optimal is straight flight.
seed: 61
backend: pointmass
duration_s: 300
initial: {x_m: 0, y_m: 0, z_m: 300, V_mps: 15, heading_deg: 0, random_heading: true}
arena: {radius_m: 5000}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  wind_mps: {north_mps: 0, east_mps: 0, up_mps: -0.128}
  noise: {horizontal_std_mps: 0.0, vertical_std_mps: 0.1, dt_s: 0.001}
controller:
  type: qlearning
  # The paper's settings (section 6), as in still_air.yaml.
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
