# The paper's second scenario: a thermal is born along the trajectory. The optimal policy is to
# circle up in it. The glider starts 150 m south of the thermal's centre, heading at it; the thermal
# (Allen 2006 with the paper's w* and zi) leaves latency at 5 s and grows to maturity by 8.9 s
# (xi = 0.02: a 3.9 s growth phase), as the glider reaches its centre at about 9.4 s.
id: thermal_birth
version: 1
description: A thermal is born on the glider's track; optimal is to circle up in it.
seed: 2
backend: pointmass
duration_s: 100
initial: {x_m: -150, y_m: 0, z_m: 300, V_mps: 15, heading_deg: 0}
arena: {radius_m: 550}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  thermals:
    count: 0
    scripted:
      - {x_m: 0, y_m: 0, w_star_mps: 2.56, zi_m: 1401, t_birth_s: 0, t_off_s: 5, t_life_s: 200, xi: 0.02}
  noise: {horizontal_std_mps: 0.0, vertical_std_mps: 0.1, dt_s: 0.001}
controller:
  type: qlearning
  # The paper's settings (section 6). mu_max and beta_max look swapped in the paper (MODELS.md §4);
  # they are kept as published.
  params:
    epsilon: 0.01
    learning_rate: 0.001
    discount: 0.99
    dmu_deg: 0.003
    dbeta_deg: 0.003
    mu_max_deg: 25
    beta_max_deg: 45
    reading: post_action
  # Alpha is not an action. Held relative to the air (as a stable airframe weathercocks); Beeler's
  # inertial-referenced hold (mode: constant) pitches the glider up into the 12 deg stall limit in
  # these thermals. See docs/REPRODUCTION.md.
  alpha: {mode: air_relative}
logging: {rate_hz: 50}
