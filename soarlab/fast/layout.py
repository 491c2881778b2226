"""The memory layout shared by the compiled kernels (``kernels.py``) and their driver (``engine.py``).

One roll-out is one record of ``PARAMS`` (constants, set once) and one record of ``ROLLOUT`` (everything
that changes while it flies); K roll-outs are arrays of K records. Field names follow the reference
objects they mirror (``BeelerAirframe``, ``ThermalField``, ``QLearningController``, ``ArenaGuard``).
"""

from __future__ import annotations

from typing import Final

import numpy as np

from soarlab.aircraft.base import (
    FLYING_CODE,
    GROUND_CONTACT_CODE,
    LOSS_OF_CONTROL_CODE,
    NON_FINITE_CODE,
    STALL_CODE,
    STATUS_BY_CODE,
    ZERO_SPEED_CODE,
)
from soarlab.atmosphere.registry import MODEL_OPTIONS

# The thermalling baselines keep their parameters and memory as flat arrays, in their kernels' own
# layouts (``ekf_thermal.PARAMETERS``/``MEMORY``, ``oracle.PARAMETERS``/``MEMORY``).
from soarlab.control import ekf_thermal as _ekf
from soarlab.control import oracle as _oracle

_F = np.float64
_I = np.int64

N_FEATURES: Final = 15
MAX_ACTIONS: Final = 9
THETA_SIZE: Final = MAX_ACTIONS * N_FEATURES
"""theta rows hold at least 135 values; readings with one theta of 15 use the first 15. A batch with a
cue learner widens its rows to the largest table (``engine._Batch``)."""

PARAMS: Final = np.dtype(
    [
        # Point mass: soarlab.aircraft.point_mass._coefficients, in its order, then the flight limits.
        ("mass_kg", _F),
        ("wing_area_m2", _F),
        ("CLalpha_per_rad", _F),
        ("alpha0_rad", _F),
        ("CCbeta_per_rad", _F),
        ("CD0", _F),
        ("CdL", _F),
        ("CLmin", _F),
        ("induced_k", _F),
        ("S_over_SV", _F),
        ("alpha_min_rad", _F),
        ("alpha_max_rad", _F),
        ("rho_kgpm3", _F),
        ("isa", _I),
        ("rk4", _I),
        # Timing and logging.
        ("physics_dt_s", _F),
        ("substeps", _I),
        ("n_steps", _I),
        ("log_every", _I),
        ("thermal_every", _I),
        ("theta_every", _I),
        # Thermal field (the thermals themselves are in the lane arrays): the model's code and options
        # (``atmosphere.registry``), the arena's area, the ambient wind and the noise.
        ("thermal_model", _I),
        ("thermal_options", _F, (MODEL_OPTIONS,)),
        ("area_m2", _F),
        ("ambient_north_mps", _F),
        ("ambient_east_mps", _F),
        ("ambient_up_mps", _F),
        ("has_noise", _I),
        ("inv_noise_dt", _F),
        # Q-learner (QLearningConfig, angles in radians, observation gains ln(99) / (2 s)).
        ("epsilon", _F),
        ("learning_rate", _F),
        ("discount", _F),
        ("dmu_rad", _F),
        ("dbeta_rad", _F),
        ("mu_max_rad", _F),
        ("beta_max_rad", _F),
        ("gain_zdot", _F),
        ("gain_gammadot", _F),
        ("gain_mu", _F),
        ("gain_beta", _F),
        ("reward_scale", _F),
        ("reward_baseline_mps", _F),
        ("reading", _I),
        ("n_actions", _I),
        ("trace_factor", _F),
        # Which controller (CONTROLLERS), and the baselines' parameters.
        ("controller", _I),
        ("fixed_bank_rad", _F),
        ("climb_bank_rad", _F),
        ("climb_threshold_mps", _F),
        ("climb_gain", _F),
        ("climb_max_step_rad", _F),
        # The cue learner (CueSarsaConfig and CueSarsaController.parameters; epsilon, learning_rate,
        # discount and reward_baseline_mps are the Q-learner's fields above).
        ("cue_decision_steps", _I),
        ("cue_interval_s", _F),
        ("cue_step_rad", _F),
        ("cue_half_levels", _I),
        ("cue_max_step_rad", _F),
        ("cue_az_width", _F),
        ("cue_az_levels", _I),
        ("cue_dw_width", _F),
        ("cue_dw_levels", _I),
        ("cue_climb_width", _F),
        ("cue_climb_levels", _I),
        ("cue_span_m", _F),
        ("ekf_params", _F, (len(_ekf.PARAMETERS),)),
        ("oracle_params", _F, (len(_oracle.PARAMETERS),)),
        # Alpha policy.
        ("alpha_mode", _I),
        ("alpha_0_rad", _F),
        ("alpha_k_q_s", _F),
        ("alpha_authority_rad", _F),
        # Arena guard.
        ("guard_enabled", _I),
        ("arena_radius_m", _F),
        ("centre_x_m", _F),
        ("centre_y_m", _F),
        ("enter_radius_m", _F),
        ("guard_bank_rad", _F),
        ("heading_tolerance_rad", _F),
        ("max_bank_step_rad", _F),
        # Initial state (chi already wrapped, alpha resolved).
        ("init_x_m", _F),
        ("init_y_m", _F),
        ("init_z_m", _F),
        ("init_V_mps", _F),
        ("init_gamma_rad", _F),
        ("init_chi_rad", _F),
        ("init_alpha_rad", _F),
        ("init_beta_rad", _F),
        ("init_mu_rad", _F),
    ]
)

STATE_FIELDS: Final = (
    "t_s", "x_m", "y_m", "z_m", "V_mps", "gamma_rad", "chi_rad", "alpha_rad", "beta_rad", "mu_rad",
    "zdot_mps", "gammadot_radps", "energy_height_m", "energy_rate_mps", "airspeed_mps", "wind_north_mps",
    "wind_east_mps", "wind_up_mps", "alpha_air_rad", "beta_air_rad",
)  # fmt: skip
"""``AircraftState``'s fields without ``status``: the first log columns (``soarlab.sim.STATE_COLUMNS``)."""

ROLLOUT: Final = np.dtype(
    [(name, _F) for name in STATE_FIELDS]
    + [
        ("status", _I),
        # The point mass's cached derivative at the current state and the angles it was taken with.
        ("k_valid", _I),
        ("k_alpha_rad", _F),
        ("k_beta_rad", _F),
        ("k_mu_rad", _F),
        ("k0", _F),
        ("k1", _F),
        ("k2", _F),
        ("k3", _F),
        ("k4", _F),
        ("k5", _F),
        # The command the next physics step holds.
        ("cmd_alpha_rad", _F),
        ("cmd_beta_rad", _F),
        ("cmd_mu_rad", _F),
        # Loop bookkeeping.
        ("step", _I),
        ("started", _I),
        ("done", _I),
        ("error", _I),
        # Q-learner.
        ("mu_cmd_rad", _F),
        ("beta_cmd_rad", _F),
        ("alpha_cmd_rad", _F),
        ("q_prev", _F),
        ("E_prev_m", _F),
        ("t_prev_s", _F),
        ("reward_mps", _F),
        ("measured_energy_rate_mps", _F),
        ("td_error", _F),
        ("pending", _I),
        ("resync", _I),
        ("a_prev", _I),
        ("exploratory", _I),
        ("action", _I),
        ("updated", _I),
        ("trace", _F, (THETA_SIZE,)),
        # Climb rule.
        ("climb_smoothed_mps", _F),
        ("circling", _I),
        # The cue learner (its commanded bank is mu_cmd_rad; pending, resync, a_prev, E_prev_m, the
        # log's reward, TD error and action are the Q-learner's fields above).
        ("cue_count", _I),
        ("cue_sum_up", _F),
        ("cue_mean_prev", _F),
        ("cue_state", _I),
        ("cue_level", _I),
        ("cue_az", _F),
        ("cue_dw", _F),
        # The thermalling baselines' memory.
        ("ekf_memory", _F, (_ekf.N_MEMORY,)),
        ("oracle_memory", _F, (_oracle.N_MEMORY,)),
        # Arena guard.
        ("guard_active", _I),
        ("turn_sign", _I),
        ("guard_mu_cmd_rad", _F),
        ("arena_distance_m", _F),
        # Exploration uniforms: next index and fill of the roll-out's row of the uniform buffer.
        ("u_next", _I),
        ("u_len", _I),
        # Thermal lanes: the next birth or death (0 before the first look), whether any is present,
        # the instant of the life coefficients in the field's scratch array.
        ("field_next_t_s", _F),
        ("field_present", _I),
        ("field_t_s", _F),
    ]
)

STATUS: Final = STATUS_BY_CODE
"""Status code -> FlightStatus (the kernels use the codes)."""
FLYING, GROUND_CONTACT, STALL, ZERO_SPEED, NON_FINITE, LOSS_OF_CONTROL = (
    FLYING_CODE, GROUND_CONTACT_CODE, STALL_CODE, ZERO_SPEED_CODE, NON_FINITE_CODE, LOSS_OF_CONTROL_CODE,
)  # fmt: skip

ERRORS: Final = (
    "",
    "Q-learning: non-finite Q-values (diverged theta or bad state)",
    "command: expected finite alpha_rad, beta_rad, mu_rad",
    "fast engine: exploration uniforms exhausted within a chunk (internal error)",
    "fast engine: noise interval outside the chunk's noise rows (internal error)",
    "pointmass: non-finite wind or rates at the initial state; check the wind field at the start position",
)
"""Error code -> message; codes 1, 2 and 5 are the reference's own errors (it raises them)."""
NO_ERROR, ERR_Q_NONFINITE, ERR_COMMAND, ERR_UNIFORMS, ERR_NOISE, ERR_INITIAL = range(6)


CONTROLLERS: Final = (
    "qlearning", "straight", "fixed_bank", "climb_rule", "qlambda", "cue_sarsa", "ekf_thermal", "oracle",
)  # fmt: skip
"""The controllers the engine flies, by code (``PARAMS.controller``)."""
QLEARNING, STRAIGHT, FIXED_BANK, CLIMB_RULE, QLAMBDA, CUE_SARSA, EKF_THERMAL, ORACLE = range(len(CONTROLLERS))
_GUARD_COLUMNS = ("mu_cmd_rad", "beta_cmd_rad", "alpha_cmd_rad", "guard_active", "arena_distance_m")
CONTROLLER_COLUMNS: Final = {
    "qlearning": (
        "reward_mps", "measured_energy_rate_mps", "td_error", "updated", "theta_norm", "exploratory",
        "action", *_GUARD_COLUMNS,
    ),
    "straight": _GUARD_COLUMNS,
    "fixed_bank": _GUARD_COLUMNS,
    "climb_rule": ("climb_smoothed_mps", "circling", *_GUARD_COLUMNS),
    "qlambda": (
        "reward_mps", "measured_energy_rate_mps", "td_error", "updated", "theta_norm", "exploratory",
        "action", *_GUARD_COLUMNS,
    ),
    "cue_sarsa": (
        "reward_mps", "td_error", "updated", "cue_az_mps2", "cue_dw_mps", "cue_state", "bank_level",
        "action", "exploratory", *_GUARD_COLUMNS,
    ),
    "ekf_thermal": (*_ekf.LOG_FIELDS, *_GUARD_COLUMNS),
    "oracle": (*_oracle.LOG_FIELDS, *_GUARD_COLUMNS),
}  # fmt: skip
"""``ArenaGuard(controller).log_fields()`` keys, in order, for each controller."""


def trajectory_columns(controller: str) -> tuple[str, ...]:
    """The trajectory log's columns of a roll-out flown by ``controller``."""
    return (*STATE_FIELDS, "cmd_alpha_rad", "cmd_beta_rad", "cmd_mu_rad", *CONTROLLER_COLUMNS[controller])


TRAJECTORY_COLUMNS: Final = trajectory_columns("qlearning")
"""The Q-learner's, the widest."""
N_COLUMNS: Final = max(len(trajectory_columns(name)) for name in CONTROLLERS)
