# The default scenario of the cue environment (soarlab/CueSoaring-v0, soarlab/gym_env.py): the young
# thermal of learner_young_thermal_cues.yaml, 300 s (300 one-second decisions), with the point mass
# stepped by RK4 at 0.01 s (the notes' cue learner soared at this step) and the vertical noise drawn every
# 0.01 s (one value per physics step, as at 1 ms in the learner scenarios), so that an episode is cheap.
# The controller section only supplies the alpha policy (air-relative best glide): the agent flies.
id: env_young_thermal_cues
version: 1
description: Start circling within 100 m of a young thermal; optimal is to keep circling up in it.
seed: 62
backend: pointmass
duration_s: 300
initial: {x_m: 0, y_m: 0, z_m: 300, V_mps: 16.75, gamma_deg: 1.0, heading_deg: 0, mu_deg: 25, random_offset_m: 40}
arena: {radius_m: 550}
timing: {control_dt_s: 0.01, physics_substeps: 1}
atmosphere:
  thermals:
    count: 0
    scripted:
      - {x_m: 0, y_m: 61, w_star_mps: 2.56, zi_m: 3000, t_birth_s: -11, t_off_s: 5, t_life_s: 600, xi: 0.02}
  noise: {horizontal_std_mps: 0.0, vertical_std_mps: 0.1, dt_s: 0.01}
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
