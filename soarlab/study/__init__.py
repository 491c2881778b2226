"""The learner research of issue 6: conditions, roll-outs with condition metrics, sweeps and criteria."""
