# The paper's third scenario: the thermal the glider circles in dies. The optimal policy is back to
# straight flight. The glider starts banked at 25 deg (the paper's mu_max) on a circle of radius
# V^2 / (g tan mu) = 49 m around the thermal's centre, which lies on its right; the thermal is mature
# at t = 0, fades from about 8 s and is dead at 30 s.
id: thermal_death
version: 1
description: The thermal the glider circles in dies; optimal is to return to straight flight.
seed: 3
backend: pointmass
duration_s: 100
initial: {x_m: 0, y_m: 0, z_m: 300, V_mps: 15, heading_deg: 0, mu_deg: 25}
arena: {radius_m: 550}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  thermals:
    count: 0
    scripted:
      - {x_m: 0, y_m: 49, w_star_mps: 2.56, zi_m: 1401, t_birth_s: -100, t_off_s: 0, t_life_s: 130, xi: 0.2}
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
