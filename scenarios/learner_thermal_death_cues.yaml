# The thermal-death learner condition (learner_thermal_death.yaml, same field and starts) flown by the
# cue learner: it must level the wings within 60 s of the death.
id: learner_thermal_death_cues
version: 1
description: The thermal the glider circles in dies at 150 s; optimal is then straight flight.
seed: 63
backend: pointmass
duration_s: 300
initial: {x_m: 0, y_m: 0, z_m: 300, V_mps: 15, heading_deg: 0, mu_deg: 25, random_offset_m: 10}
arena: {radius_m: 550}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  thermals:
    count: 0
    scripted:
      - {x_m: 0, y_m: 49, w_star_mps: 2.56, zi_m: 1401, t_birth_s: -100, t_off_s: 0, t_life_s: 250, xi: 0.2}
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
