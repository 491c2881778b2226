# Learner research condition (issue 6): a young thermal, 300 s, the paper's learner settings. Each
# roll-out starts circling (25 deg bank, the paper's mu_max) on a circle whose centre is within 40 m of
# the thermal's centre, so the start is within 100 m of the centre (61 +- 40 m). The thermal left its
# latency 6 s before the start, is at half strength at t = 0 and mature by t = 6 s (xi = 0.02), and
# lives past the end of the flight. Judged against the `climb_rule` baseline (its own defaults) flown
# from the same starts (same roll-out seeds). Why this geometry (docs/reproduction_learner.md,
# "The young-thermal condition, fixed"):
# - a random heading (the first version of this file) crossed the thermal during its latency, and even started in lift,
#   climb_rule's 3 deg/s roll-in takes 8 s (~130 m) to reach 25 deg, longer than a crossing of the
#   thermal, whose crossing excites a +-2.5 m/s phugoid in zdot: climb_rule never circled (-216 m);
# - the start is trimmed for the 25 deg turn at the best-glide air-relative alpha:
#   V = 16.0 / sqrt(cos 25 deg) = 16.75 m/s (16.0 m/s is the straight glide's trim speed, measured),
#   and gamma = +1 deg so that climb_rule's smoothed climb rate starts above its 0 m/s threshold;
# - zi = 3000 m instead of the paper's 1401 m: at 1401 m and 300 m height r2 = 81 m, and the 25 deg
#   circle at 16.75 m/s (radius V^2 / (g tan mu) = 61 m) sits where the updraft is 0.8 m/s
#   (Allen 2006 eq. 16), no more than the banked sink (0.81 m/s): no rule limited to 25 deg could
#   climb. At zi = 3000 m, r2 = 138 m and the updraft on that circle is 1.8 m/s.
id: learner_young_thermal
version: 1
description: Start circling within 100 m of a young thermal; optimal is to keep circling up in it.
seed: 62
backend: pointmass
duration_s: 300
initial: {x_m: 0, y_m: 0, z_m: 300, V_mps: 16.75, gamma_deg: 1.0, heading_deg: 0, mu_deg: 25, random_offset_m: 40}
arena: {radius_m: 550}
timing: {control_dt_s: 0.001, physics_substeps: 1}
atmosphere:
  thermals:
    count: 0
    scripted:
      - {x_m: 0, y_m: 61, w_star_mps: 2.56, zi_m: 3000, t_birth_s: -11, t_off_s: 5, t_life_s: 600, xi: 0.02}
  noise: {horizontal_std_mps: 0.0, vertical_std_mps: 0.1, dt_s: 0.001}
controller:
  type: qlearning
  # The paper's settings (section 6), as in thermal_birth.yaml.
  params:
    epsilon: 0.01
    learning_rate: 0.001
    discount: 0.99
    dmu_deg: 0.003
    dbeta_deg: 0.003
    mu_max_deg: 25
    beta_max_deg: 45
    reading: post_action
  alpha: {mode: air_relative}
logging: {rate_hz: 10, theta_rate_hz: 1, figures: false}
