# long_flight.yaml (1200 s among four drifting, living and respawning thermals) flown by the cue learner.
id: long_flight_cues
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
  type: cue_sarsa
  # Reddy-style tabular SARSA on wing-span cues (soarlab/control/cue_sarsa.py): a decision a second,
  # bank levels 15 deg apart within +-45 deg at 30 deg/s, alpha at the air-relative best glide, and the
  # energy reward relative to the best-glide sink. Span and baseline come from the airframe.
  params:
    decision_s: 1.0
    bank_step_deg: 15
    bank_max_deg: 45
    bank_rate_dps: 30
    epsilon: 0.05
    learning_rate: 0.1
    discount: 0.9
  alpha: {mode: air_relative}
logging: {rate_hz: 20}
