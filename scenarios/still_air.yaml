# The paper's first scenario (Lecarpentier et al. 2017, section 6): still air with no thermal but a
# noisy downdraft. The optimal policy is straight flight, mu = beta = 0.
# The paper gives neither the sink nor the noise level. The mean sink here is the environment sink of
# Allen's check case at these w* and zi (MODELS.md §1: -0.128 m/s); the noise std is soarlab's choice.
id: still_air
version: 1
description: Still air with a noisy downdraft; optimal is straight flight.
seed: 1
backend: pointmass
duration_s: 100
initial: {x_m: 0, y_m: 0, z_m: 300, V_mps: 15, heading_deg: 0}
arena: {radius_m: 550}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  wind_mps: {north_mps: 0, east_mps: 0, up_mps: -0.128}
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
