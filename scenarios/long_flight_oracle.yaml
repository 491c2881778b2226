# The paper's long flight (long_flight.yaml) flown by the oracle: the upper bound that shows the setting
# can be soared. NOTHING OF THE SETTING IS CHANGED: thermals, arena, start, timing, noise and seed are
# long_flight.yaml's, byte for byte; only the controller is the oracle (soarlab/control/oracle.py).
#
# Why no change: the question was whether long_flight can be soared at all, since no controller gained
# height in it. The oracle answers it. It reads the field (centres, drifts, strengths, lives), glides to
# the best reachable thermal and circles it at the bank and lift coefficient of the best climb, from
# the polar and Allen's profile. Over 20 roll-outs of long_flight's own seed (docs/baselines.md) its
# median gained 634 m on the point mass (19 of 20 flew all 1200 s) and 604 m on the JSBSim twin (17 of
# 20). The thermals are strong enough (its circles climb at 0.6-0.7 m/s on average) and near enough (4
# in the 1100 m arena; a 20:1 glide reaches any of them from 300 m). What a causal controller lacks
# there is finding and centring, not lift.
#
# The oracle is non-causal: it is an upper bound, not a competitor. It needs the field: the fast engine
# reads it from its lanes (soarlab.fast.fly, as experiments/baselines_table.py flies it); the reference
# loop gets it through build_controller(..., field=) or Oracle.bind_field. The command line builds every
# flight through soarlab.sim.build, which does not yet hand the controller its field, so until it does
# `soarlab validate/run/batch` refuse this file with "oracle: no thermal field bound".
id: long_flight_oracle
version: 1
description: The long_flight setting flown by the oracle (reads the field; an upper bound, not a competitor).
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
  type: oracle
  # Alpha as in long_flight: held relative to the air; the oracle moves the held value to its circle's.
  alpha: {mode: air_relative}
logging: {rate_hz: 20}
