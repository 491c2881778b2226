# The paper's long flight (its Figures 4-6): about 1200 s in the 1100 m arena with several thermals.
# N = 4 thermals are kept alive at all times: each one that dies is replaced at once by a new one with
# freshly drawn parameters. The ranges are soarlab's choice around Allen's w* and zi.
id: long_flight
version: 1
description: 1200 s among four drifting, living and respawning thermals.
seed: 4
backend: pointmass
duration_s: 1200
initial: {x_m: 0, y_m: 0, z_m: 300, V_mps: 15, heading_deg: 0}
arena: {radius_m: 550}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  thermals:
    count: 4
    ranges:
      w_star_mps: [2.0, 3.0]
      zi_m: [1200, 1600]
      vx_mps: [-0.5, 0.5]
      vy_mps: [-0.5, 0.5]
      t_off_s: [0, 60]
      t_life_s: [200, 600]
      xi: [0.1, 0.9]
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
logging: {rate_hz: 20}
