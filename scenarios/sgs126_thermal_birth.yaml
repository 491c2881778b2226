# thermal_birth scaled to the full-size Schweizer 1-26 (JSBSim's bundled sgs126, flown by soarlab's
# inner loops; best glide about 19 m/s, minimum sink about 0.6 m/s, see aircraft/sgs126/soarlab.yaml).
# A summer-day thermal: w* = 3.5 m/s and zi = 2000 m (Allen 2006 gives w* of 1-4 m/s and zi of
# 1-3 km for convective days). At z = 600 m its outer radius r2 is about 120 m, at 19 m/s a crossing of
# ~13 s, and the 1-26's 30-degree circle (radius ~ 60 m) fits inside its core region. The glider starts
# 250 m south of the centre; it arrives at about 13 s, as the thermal (xi = 0.02) reaches maturity at 13.9 s.
# The learner keeps the paper's settings; the sigmoid scales of zdot grow with the airframe's speed.
id: sgs126_thermal_birth
version: 1
description: A summer-day thermal is born on the track of the full-size 1-26 (JSBSim).
seed: 12
backend: jsbsim
duration_s: 120
aircraft: {airframe: sgs126}
initial: {x_m: -250, y_m: 0, z_m: 600, V_mps: 20, heading_deg: 0}
arena: {radius_m: 1500, guard: {bank_deg: 30}}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  thermals:
    count: 0
    scripted:
      - {x_m: 0, y_m: 0, w_star_mps: 3.5, zi_m: 2000, t_birth_s: 0, t_off_s: 8, t_life_s: 300, xi: 0.02}
  noise: {horizontal_std_mps: 0.0, vertical_std_mps: 0.1, dt_s: 0.001}
controller:
  type: qlearning
  params:
    epsilon: 0.01
    learning_rate: 0.001
    discount: 0.99
    dmu_deg: 0.003
    dbeta_deg: 0.003
    mu_max_deg: 25
    beta_max_deg: 45
    reading: post_action
    scale_zdot_mps: 6.0
  alpha: {mode: air_relative}
logging: {rate_hz: 50}
