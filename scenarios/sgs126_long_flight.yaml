# long_flight scaled to the full-size Schweizer 1-26 (JSBSim's bundled sgs126): 1200 s in a 3 km
# arena among 4 summer-day thermals (w* 3-4 m/s, zi 1.5-2.5 km) that live, drift and respawn.
id: sgs126_long_flight
version: 1
description: 1200 s of the full-size 1-26 among four summer-day thermals (JSBSim).
seed: 14
backend: jsbsim
duration_s: 1200
aircraft: {airframe: sgs126}
initial: {x_m: 0, y_m: 0, z_m: 600, V_mps: 20, heading_deg: 0}
arena: {radius_m: 1500, guard: {bank_deg: 30}}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  thermals:
    count: 4
    ranges:
      w_star_mps: [3.0, 4.0]
      zi_m: [1500, 2500]
      vx_mps: [-1.0, 1.0]
      vy_mps: [-1.0, 1.0]
      t_off_s: [0, 60]
      t_life_s: [300, 900]
      xi: [0.1, 0.9]
  noise: {horizontal_std_mps: 0.0, vertical_std_mps: 0.1, dt_s: 0.001}
controller:
  type: qlearning
  params: {scale_zdot_mps: 6.0}
  alpha: {mode: air_relative}
logging: {rate_hz: 20}
