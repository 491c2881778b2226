# The thermal_birth setting (see thermal_birth.yaml) flown by the `climb_rule` baseline, for comparison.
id: baseline_climb_rule
version: 1
description: The thermal_birth setting flown by the climb_rule baseline.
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
  type: climb_rule
  alpha: {mode: air_relative}
logging: {rate_hz: 50}
