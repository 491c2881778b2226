# The paper's second scenario: a thermal is born along the trajectory. The optimal policy is to
# circle up in it. The glider starts 100 m south of the thermal's centre, heading at it; the thermal
# (Allen 2006 with the paper's w* and zi) leaves latency after 5 s and is mature from about 23 s
# (xi = 0.1 gives a short growth phase), while the glider passes over its centre at about 6 s.
id: thermal_birth
version: 1
description: A thermal is born on the glider's track; optimal is to circle up in it.
seed: 2
backend: pointmass
duration_s: 100
initial: {x_m: -100, y_m: 0, z_m: 300, V_mps: 15, heading_deg: 0}
arena: {radius_m: 550}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  thermals:
    count: 0
    scripted:
      - {x_m: 0, y_m: 0, w_star_mps: 2.56, zi_m: 1401, t_birth_s: 0, t_off_s: 5, t_life_s: 200, xi: 0.1}
  noise: {horizontal_std_mps: 0.0, vertical_std_mps: 0.1, dt_s: 0.001}
controller:
  type: qlearning
logging: {rate_hz: 50}
