# The still-air learner condition (learner_still_air.yaml, same field and starts) flown by the cue
# learner: it must not circle here.
id: learner_still_air_cues
version: 1
description: Still air with a noisy downdraft, 300 s; optimal is straight flight.
seed: 61
backend: pointmass
duration_s: 300
initial: {x_m: 0, y_m: 0, z_m: 300, V_mps: 15, heading_deg: 0, random_heading: true}
arena: {radius_m: 5000}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  wind_mps: {north_mps: 0, east_mps: 0, up_mps: -0.128}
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
logging: {rate_hz: 10, theta_rate_hz: 1, figures: false}
