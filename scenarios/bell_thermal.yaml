# A Gaussian bell thermal (ArduSoar's model, soarlab.atmosphere.bell) in place of Allen's: W = 3 m/s at
# the core, R = 80 m (ArduPilot's initial radius estimate), drifting east at 0.5 m/s, with the air
# between thermals sinking at 0.5 m/s. Born 200 s before the start 100 m west of the origin, it is over
# the origin at t = 0 and mature (c = 1) from 0 to 200 s. The glider starts 40 m west of the core,
# heading north, and circles right at 30 deg of bank (a circle of about 40 m radius at 15 m/s): it
# climbs while the thermal drifts slowly out from under its fixed circle.
id: bell_thermal
version: 1
description: A Gaussian bell thermal, circled at a fixed bank.
seed: 5
backend: pointmass
duration_s: 120
initial: {x_m: 0, y_m: -40, z_m: 300, V_mps: 15, heading_deg: 0}
arena: {radius_m: 550}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  model:
    type: bell
    options: {radius_m: 80, sink_mps: 0.5}
  thermals:
    count: 0
    scripted:
      - {x_m: 0, y_m: -100, vy_mps: 0.5, w_star_mps: 3.0, zi_m: 1500, t_birth_s: -200, t_off_s: 0, t_life_s: 600, xi: 0.5}
  noise: {horizontal_std_mps: 0.0, vertical_std_mps: 0.1, dt_s: 0.001}
controller:
  type: fixed_bank
  params: {bank_deg: 30}
  alpha: {mode: air_relative}
logging: {rate_hz: 50}
