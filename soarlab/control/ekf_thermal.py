"""``ekf_thermal``: a thermalling controller after ArduPilot's ArduSoar (Tabor, Guilliard, Kolobov 2018).

It cruises wings level at the alpha policy's alpha (best glide by default) until the netto variometer
(``soarlab.control.variometer``) says the air rises, then circles around the centre of a Gaussian
updraft ``w = W exp(-r^2 / R^2)`` that an extended Kalman filter estimates from the netto readings and
the glider's position, and leaves when the estimate says the thermal no longer pays.

The filter (``ekf_update``, ArduPilot's ``ExtendedKalmanFilter::update``): state ``[W, R, x, y]``
(strength, radius, centre north and east), identity dynamics plus the thermal's drift, process noise
``Q = diag(q1^2, q2^2, q2^2, q2^2)``, one scalar measurement (netto) with variance ``r^2``; predict
``x += drift``, ``P += Q``; Jacobian ``H = dh/dX`` of ``h = W exp(-d^2/R^2)``; gain
``K = P H' / (H P H' + r^2)``; ``X += K (z - h)``; ``R >= R_floor``; ``P -= K (P H')'``, symmetrised.

Each choice, its ArduPilot starting value (ArduPlane's ``SOAR_*`` parameters and ``AP_Soaring``'s
constants), and where this differs:

- Filter noise: ``q1 = 0.001`` m/s (``SOAR_Q1``), ``q2 = 0.03`` m (``SOAR_Q2``), ``r = 0.45`` m/s
  (``SOAR_R``); initial covariance ``diag(0.0049, 400, 400, 400)`` (``INITIAL_STRENGTH_COVARIANCE``,
  ``INITIAL_RADIUS_COVARIANCE``, ``INITIAL_POSITION_COVARIANCE``). Same values.
- Update rate: ArduPlane runs the soaring update at 50 Hz (its scheduler); here every
  ``ekf_period_s = 0.02`` s, so ArduPilot's per-update noise values keep their meaning at the 1 kHz
  control rate.
- Initial state: ``W`` = the trigger value (the filtered netto, as ArduPilot's ``get_trigger_value``),
  ``R = 80`` m (``INITIAL_THERMAL_RADIUS``), centre 5 m ahead (``SOAR_DIST_AHEAD``). Same.
- Radius floor: 40 m in ArduPilot's update. Here ``radius_floor_m = 10`` m, Allen's own floor of the
  outer radius: a 1.5 m model glider circles at 30-60 m, and the thermals here have cores of 15-40 m,
  so a 40 m floor would forbid the very estimates it has to make. This is the one deliberate change.
- Drift: ArduPilot shifts the centre by the wind estimate times ``dt`` times ``climb / W``; here by the
  measured horizontal wind times ``dt``. The field's thermals drift at their own speeds, which no
  on-board sensor sees; the position noise ``q2`` has to absorb that (a drift of 0.5 m/s is 0.01 m per
  50 Hz update, within ``q2``).
- Entry: after at least ``min_cruise_s = 10`` s of cruise (``SOAR_MIN_CRSE_S``), when the trigger
  value minus the expected sink in a thermalling turn exceeds ``vspeed = 0.7`` m/s (``SOAR_VSPEED``).
  The trigger value is netto smoothed exponentially with a 0.67 s time constant: ArduPilot's older
  ``TE_FILT = 0.03`` per 50 Hz update. The expected thermalling sink is the polar's at the current
  airspeed and the thermalling bank (``Variometer::_expected_thermalling_sink``). Same.
- Exit: after at least ``min_thermal_s = 20`` s (``SOAR_MIN_THML_S``), when the "thermalability"
  ``W exp(-(r_loiter / R)^2) - expected sink`` falls below ``mccready_mps``, or the smoothed climb is
  negative (``ALT_LOST``). The climb smoothing is ArduPilot's low-pass at ``1 / (3 tau)`` Hz, ``tau``
  the time of one circle, which is the time constant ``3 r_loiter / V``. Two differences, both chosen
  on development seeds of ``learner_young_thermal`` (not the seeds reported in docs/baselines.md):
  ``mccready_mps = 0`` where ArduPilot's McCready stub returns ``SOAR_VSPEED = 0.7`` m/s: a 1.5 m
  glider gets at most about 1 m/s from these thermals (the oracle's own mean climb while circling is
  0.6-0.8 m/s), so leaving below 0.7 m/s left thermals the upper bound keeps circling; and no exit
  when below the entry height (``height_margin_m = inf``; ArduPilot's is 0): the point mass's lightly
  damped phugoid swings the height by several metres at each bank change, so after 20 s the check
  fired on the phugoid, not on the thermal (with it the young-thermal median was -119 m, without it
  +180 m, over 10 development roll-outs).
- Circle: bank 30 deg (``SOAR_THML_BANK``), radius ``V^2 / (g tan(bank))`` at the current airspeed
  (``get_thermalling_radius``), around the EKF centre low-passed with the same ``3 r_loiter / V``
  time constant (ArduPilot's ``_position_x_filter``), always turning right. ArduPilot flies the loiter
  with its L1 controller; here a course law (``circle_bank_target``) does: the course is the circle's
  tangent turned ``atan(k_r (d - r) / r)`` towards the centre, the turn rate is the circle's own plus
  ``k_chi`` times the course error, and the bank is the coordinated-turn bank of that rate, at most
  ``bank_max_deg = 50``.
- Speed: ArduPilot holds an airspeed (``SOAR_THML_ARSPD = 0``: the cruise airspeed) through TECS;
  here the alpha policy holds best-glide alpha throughout (so the airspeed in a bank rises as
  ``1 / sqrt(cos mu)``), and the cruise between thermals is wings level at best glide (ArduPilot
  cruises its mission at the cruise airspeed, or speed-to-fly with ``SOAR_CRSE_ARSPD = -1``).
- Roll rate: the bank command moves at most ``bank_rate_dps = 20`` deg/s (ArduPilot's roll limits
  are the airframe's tuning, not a soaring parameter).

Six options are not ArduPilot's and are off by default (the defaults fly ArduPilot's configuration
above, bit for bit as before they existed):

- ``thermal_stall_margin_deg`` (default None: the policy's alpha): in the circle, hold the alpha this
  far below the airframe's stall limit, moved at most ``alpha_rate_dps`` (1 deg/s, the oracle's rate);
  back to the policy's alpha in cruise. The counterpart of setting ArduPilot's ``SOAR_THML_ARSPD``
  to a thermalling airspeed: at best glide the 30 deg circle is about 52 m across the thermal, where
  these thermals barely lift (docs/baselines.md).
- ``cruise = "search"`` (default ``"straight"``): after each start or hand-back of the arena guard
  (which hands back heading for the arena's centre), hold a course turned right by
  ``asin(frac(k GOLDEN_FRACTION))`` on leg ``k``, banking at most the thermalling bank: a leg from the
  edge towards the centre so turned passes ``frac(...)`` radii from the centre, and these distances
  spread evenly over [0, 1), as the distances of lines that cover a disc evenly do. Straight legs all
  pass through the centre.
- ``climb_exit_mps`` (default 0, ArduPilot's): the smoothed climb below which it leaves; ``-inf``
  switches that exit off.
- ``cruise = "ring"``: in cruise, fly a circle of ``ring_radius_m`` (default ``PAPER_RING_RADIUS_M``,
  389 m: the circle that encloses half of the paper's arena, where the thermals are born uniformly)
  round the arena's centre (the origin), turning right, by the circle law of the thermalling circle
  (``circle_bank_target``) at most the thermalling bank; after a thermal it steers back onto the ring.
  It never meets the arena guard and never crosses the centre. ArduPilot has no counterpart: it flies
  its mission between thermals.
- ``cruise = "spiral"``: in cruise, fly an Archimedean spiral round the arena's centre (the origin),
  turning right, by the ring's circle law: its squared radius moves by ``spiral_spacing_m / pi`` per
  metre flown (``_spiral_radius_m``), so that it sweeps the same area per metre at every radius, out
  to ``spiral_outer_m`` and back in to ``spiral_inner_m`` (defaults: tracks 80 m apart, about these
  thermals' outer radius at the start height, between 40 m and 40 m inside the paper's arena); a
  start, a hand-back of the guard or a thermal's exit puts it at the glider's own radius. Uniform
  coverage, where the ring sweeps one band.
- ``cruise_speed = "min_sink"`` (default ``"policy"``: the alpha policy's alpha, best glide): cruise at
  the alpha of the polar's minimum sink (``min_sink_alpha_rad``), moved at ``alpha_rate_dps``; the
  counterpart of ArduPilot's ``SOAR_CRSE_ARSPD`` set to the minimum-sink airspeed, for time aloft
  rather than distance.

Altitude limits (``SOAR_ALT_MAX``/``MIN``/``CUTOFF``) and the motor have no counterpart here (gliders
without motors, no altitude ceiling but the thermal's own). When the arena guard flies (``pause``), the
controller restarts in cruise on its return.

Everything a step does is one kernel, ``ekf_thermal_act``, on a flat memory array (``MEMORY``) and a
flat parameter array (``PARAMETERS``): this class and the compiled engine (``soarlab.fast``) call the
same kernel on the same arrays, so both fly the same bits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from soarlab.aircraft.base import AircraftState, Command
from soarlab.aircraft.kinematics import wrap_angle_rad
from soarlab.control.alpha import AlphaPolicy, alpha_command_at
from soarlab.control.base import NoTheta
from soarlab.control.variometer import PolarCoefficients, netto_mps, polar_sink_mps
from soarlab.errors import ParameterError, check_finite, check_positive
from soarlab.numerics import kernel
from soarlab.units import G_MPS2, RAD_PER_DEG

CRUISE, THERMAL = 0, 1
"""Modes (``MEMORY``'s ``mode``)."""
CRUISES: Final = ("straight", "search", "ring", "spiral")
"""``cruise``: wings level on the course the glider has, search legs, a ring round the arena's centre, or
a spiral out and in round it (module docstring)."""
CRUISE_SPEEDS: Final = ("policy", "min_sink")
"""``cruise_speed``: the alpha policy's alpha (best glide), or the polar's minimum-sink alpha."""

PARAMETERS: Final = (
    "control_dt_s", "ekf_steps", "vspeed_mps", "q_strength_var", "q_position_var", "r_var",
    "p_strength_var", "p_radius_var", "p_position_var", "initial_radius_m", "radius_floor_m",
    "distance_ahead_m", "min_thermal_s", "min_cruise_s", "thermal_bank_rad", "max_bank_step_rad",
    "trigger_gain", "polar_K", "polar_CD0", "polar_CdL", "polar_CLmin", "polar_k", "radial_gain",
    "course_gain_per_s", "bank_max_rad", "mccready_mps", "height_margin_m", "thermal_alpha_rad",
    "max_alpha_step_rad", "search", "climb_exit_mps", "cruise_alpha_rad", "ring_radius_m",
    "spiral_rate_m2_per_m", "spiral_inner_m2", "spiral_outer_m2",
)  # fmt: skip
"""The entries of the parameter array ``ekf_thermal_act`` takes, in order."""
(
    E_DT, E_EKF_STEPS, E_VSPEED, E_Q_W, E_Q_XY, E_R, E_P_W, E_P_R, E_P_XY, E_R_INIT, E_R_FLOOR, E_AHEAD,
    E_MIN_THERMAL, E_MIN_CRUISE, E_BANK, E_MAX_STEP, E_TRIGGER_GAIN, E_K, E_CD0, E_CDL, E_CLMIN, E_KIND,
    E_RADIAL_GAIN, E_COURSE_GAIN, E_BANK_MAX, E_MCCREADY, E_HEIGHT_MARGIN, E_THERMAL_ALPHA, E_ALPHA_STEP,
    E_SEARCH, E_CLIMB_EXIT, E_CRUISE_ALPHA, E_RING, E_SPIRAL_RATE, E_SPIRAL_IN2, E_SPIRAL_OUT2,
) = range(len(PARAMETERS))  # fmt: skip

MEMORY: Final = (
    "mode", "t_mode_start_s", "trigger_mps", "netto_mps", "climb_mps", "z_start_m", "centre_x_m",
    "centre_y_m", "mu_cmd_rad", "countdown", "resync", "thermalability_mps",
    "W", "R", "X", "Y", *(f"P{i}{j}" for i in range(4) for j in range(4)), "alpha_0_rad",
    "leg", "course_rad", "steering", "spiral_r2_m2", "spiral_sign",
)  # fmt: skip
"""The entries of the memory array: mode and timers, the filters, the bank command, then the EKF's
state ``[W, R, x, y]`` and its covariance, row by row, then the alpha the alpha policy is to hold,
the search legs flown, the search course and whether it is held, and the spiral's squared radius and
whether it grows (+1) or shrinks (-1)."""
(
    M_MODE, M_T_START, M_TRIGGER, M_NETTO, M_CLIMB, M_Z_START, M_CX, M_CY, M_MU_CMD, M_COUNTDOWN, M_RESYNC,
    M_THERMALABILITY,
) = range(12)  # fmt: skip
M_X: Final = 12
M_P: Final = 16
M_ALPHA_0: Final = 32
M_LEG, M_COURSE, M_STEERING, M_SPIRAL_R2, M_SPIRAL_SIGN = 33, 34, 35, 36, 37
GOLDEN_FRACTION: Final = 0.5 * (math.sqrt(5.0) - 1.0)
"""The search legs' offsets: ``sin(offset)`` of leg ``k`` is ``frac(k GOLDEN_FRACTION)``."""
N_MEMORY: Final = len(MEMORY)

PAPER_RING_RADIUS_M: Final = 550.0 / math.sqrt(2.0)
"""The search ring's default radius: the circle round the paper's arena centre (radius 550 m) that
encloses half its area, the median distance from the centre of the thermals, which are born uniformly
over the disc."""
PAPER_ARENA_RADIUS_M: Final = 550.0
"""The paper's arena radius, which bounds the default spiral."""


def min_sink_alpha_rad(airframe: Any) -> float:
    """The alpha of the wings-level minimum sink on the glider's own polar (``polar_sink_mps``, the
    netto variometer's): the airspeed of least sink by golden-section search between the stall limit's
    airspeed and twice it (sink is unimodal in airspeed), then ``CL = K / V^2`` and the airframe's
    ``alpha_for_CL``. Capped at the stall limit."""
    polar = PolarCoefficients.of(airframe).as_tuple()
    v_low = math.sqrt(polar[0] / airframe.lift_coefficient(airframe.alpha_max_rad))
    a, b = v_low, 2.0 * v_low
    c, d = b - GOLDEN_FRACTION * (b - a), a + GOLDEN_FRACTION * (b - a)
    while b - a > 1e-9:
        if polar_sink_mps(c, 0.0, *polar) < polar_sink_mps(d, 0.0, *polar):
            b, d = d, c
            c = b - GOLDEN_FRACTION * (b - a)
        else:
            a, c = c, d
            d = a + GOLDEN_FRACTION * (b - a)
    V = 0.5 * (a + b)
    return min(airframe.alpha_for_CL(polar[0] / (V * V)), airframe.alpha_max_rad)


LOG_FIELDS: Final = ("netto_mps", "circling", "ekf_strength_mps", "ekf_radius_m", "ekf_x_m", "ekf_y_m")
"""The controller's own log columns (then the commands), as ``log_fields`` gives them."""


@dataclass(frozen=True, slots=True)
class EkfThermalConfig:
    """The controller's parameters; the module docstring gives each one's ArduPilot value."""

    vspeed_mps: float = 0.7
    mccready_mps: float = 0.0
    height_margin_m: float = math.inf
    q1_mps: float = 0.001
    q2_m: float = 0.03
    r_mps: float = 0.45
    initial_strength_var: float = 0.0049
    initial_radius_var: float = 400.0
    initial_position_var: float = 400.0
    initial_radius_m: float = 80.0
    radius_floor_m: float = 10.0
    distance_ahead_m: float = 5.0
    min_thermal_s: float = 20.0
    min_cruise_s: float = 10.0
    thermal_bank_deg: float = 30.0
    bank_max_deg: float = 50.0
    bank_rate_dps: float = 20.0
    ekf_period_s: float = 0.02
    trigger_tau_s: float = 0.02 / 0.03
    radial_gain: float = 1.0
    course_gain_per_s: float = 0.5
    thermal_stall_margin_deg: float | None = None
    alpha_rate_dps: float = 1.0
    cruise: str = "straight"
    climb_exit_mps: float = 0.0
    cruise_speed: str = "policy"
    ring_radius_m: float = PAPER_RING_RADIUS_M
    spiral_spacing_m: float = 80.0
    spiral_inner_m: float = 40.0
    spiral_outer_m: float = PAPER_ARENA_RADIUS_M - 40.0

    def __post_init__(self) -> None:
        check_finite("vspeed_mps", self.vspeed_mps)
        check_finite("mccready_mps", self.mccready_mps)
        exit_ok = isinstance(self.climb_exit_mps, int | float) and not math.isnan(self.climb_exit_mps)
        if not exit_ok or self.climb_exit_mps == math.inf:  # -inf: no climb exit
            raise ParameterError(f"climb_exit_mps: must be a number or -inf, got {self.climb_exit_mps!r}")
        for name in (
            "q1_mps", "q2_m", "r_mps", "initial_strength_var", "initial_radius_var", "initial_position_var",
            "initial_radius_m", "radius_floor_m", "bank_rate_dps", "ekf_period_s", "trigger_tau_s",
            "radial_gain", "course_gain_per_s", "alpha_rate_dps",
        ):  # fmt: skip
            check_positive(name, getattr(self, name))
        if self.cruise not in CRUISES:
            raise ParameterError(f"cruise: expected one of {', '.join(CRUISES)}, got {self.cruise!r}")
        if self.cruise_speed not in CRUISE_SPEEDS:
            raise ParameterError(
                f"cruise_speed: expected one of {', '.join(CRUISE_SPEEDS)}, got {self.cruise_speed!r}"
            )
        check_positive("ring_radius_m", self.ring_radius_m)
        for name in ("spiral_spacing_m", "spiral_inner_m", "spiral_outer_m"):
            check_positive(name, getattr(self, name))
        if not self.spiral_inner_m < self.spiral_outer_m:
            raise ParameterError(
                f"spiral_inner_m: must be below spiral_outer_m ({self.spiral_outer_m}), "
                f"got {self.spiral_inner_m!r}"
            )
        if self.thermal_stall_margin_deg is not None:
            check_positive("thermal_stall_margin_deg", self.thermal_stall_margin_deg)
        for name in ("distance_ahead_m", "min_thermal_s", "min_cruise_s"):
            if not check_finite(name, getattr(self, name)) >= 0.0:
                raise ParameterError(f"{name}: must be >= 0, got {getattr(self, name)!r}")
        if not self.height_margin_m >= 0.0:  # inf allowed: no height check
            raise ParameterError(f"height_margin_m: must be >= 0 (inf: none), got {self.height_margin_m!r}")
        for name in ("thermal_bank_deg", "bank_max_deg"):
            if not 0.0 < check_finite(name, getattr(self, name)) < 80.0:
                raise ParameterError(f"{name}: must be in (0, 80) deg, got {getattr(self, name)!r}")
        if self.thermal_bank_deg > self.bank_max_deg:
            raise ParameterError(
                f"thermal_bank_deg: must be <= bank_max_deg ({self.bank_max_deg}), "
                f"got {self.thermal_bank_deg!r}"
            )

    def parameters(
        self,
        control_dt_s: float,
        polar: PolarCoefficients,
        alpha_max_rad: float = math.nan,
        min_sink_alpha_rad: float = math.nan,
    ) -> np.ndarray:
        """The parameter array ``ekf_thermal_act`` takes (``PARAMETERS``); ``alpha_max_rad``, the
        airframe's stall limit, is needed only with ``thermal_stall_margin_deg``, and
        ``min_sink_alpha_rad`` (``min_sink_alpha_rad(airframe)``) only with ``cruise_speed: min_sink``."""
        dt = check_positive("control_dt_s", control_dt_s)
        cruise_alpha = math.nan
        if self.cruise_speed == "min_sink":
            cruise_alpha = check_finite("min_sink_alpha_rad", min_sink_alpha_rad)
        thermal_alpha = math.nan
        if self.thermal_stall_margin_deg is not None:
            thermal_alpha = (
                check_finite("alpha_max_rad", alpha_max_rad) - self.thermal_stall_margin_deg * RAD_PER_DEG
            )
        steps = max(1, round(self.ekf_period_s / dt))
        values = {
            "control_dt_s": dt,
            "ekf_steps": float(steps),
            "vspeed_mps": self.vspeed_mps,
            "q_strength_var": self.q1_mps**2,
            "q_position_var": self.q2_m**2,
            "r_var": self.r_mps**2,
            "p_strength_var": self.initial_strength_var,
            "p_radius_var": self.initial_radius_var,
            "p_position_var": self.initial_position_var,
            "initial_radius_m": self.initial_radius_m,
            "radius_floor_m": self.radius_floor_m,
            "distance_ahead_m": self.distance_ahead_m,
            "min_thermal_s": self.min_thermal_s,
            "min_cruise_s": self.min_cruise_s,
            "thermal_bank_rad": self.thermal_bank_deg * RAD_PER_DEG,
            "max_bank_step_rad": self.bank_rate_dps * RAD_PER_DEG * dt,
            "trigger_gain": 1.0 - math.exp(-dt / self.trigger_tau_s),
            "polar_K": polar.K_m2ps2,
            "polar_CD0": polar.CD0,
            "polar_CdL": polar.CdL,
            "polar_CLmin": polar.CLmin,
            "polar_k": polar.induced_k,
            "radial_gain": self.radial_gain,
            "course_gain_per_s": self.course_gain_per_s,
            "bank_max_rad": self.bank_max_deg * RAD_PER_DEG,
            "mccready_mps": self.mccready_mps,
            "height_margin_m": self.height_margin_m,
            "thermal_alpha_rad": thermal_alpha,
            "max_alpha_step_rad": self.alpha_rate_dps * RAD_PER_DEG * dt,
            "search": float(self.cruise == "search"),
            "climb_exit_mps": self.climb_exit_mps,
            "cruise_alpha_rad": cruise_alpha,
            "ring_radius_m": self.ring_radius_m if self.cruise == "ring" else math.nan,
            "spiral_rate_m2_per_m": self.spiral_spacing_m / math.pi if self.cruise == "spiral" else math.nan,
            "spiral_inner_m2": self.spiral_inner_m**2,
            "spiral_outer_m2": self.spiral_outer_m**2,
        }
        return np.array([values[name] for name in PARAMETERS], dtype=np.float64)


class EkfThermal(NoTheta):
    """The ArduSoar-style controller (module docstring) on the controller seam."""

    def __init__(
        self, config: EkfThermalConfig, *, alpha_policy: AlphaPolicy, control_dt_s: float, airframe: Any
    ) -> None:
        self.config = config
        self._alpha_policy = alpha_policy
        self.parameters = config.parameters(
            control_dt_s,
            PolarCoefficients.of(airframe),
            PolarCoefficients.airframe_of(airframe).alpha_max_rad,
            min_sink_alpha_rad(PolarCoefficients.airframe_of(airframe))
            if config.cruise_speed == "min_sink"
            else math.nan,
        )
        """``PARAMETERS``, as the compiled engine takes them too."""
        self.memory = np.zeros(N_MEMORY)
        self._alpha_cmd = math.nan

    @property
    def alpha_policy(self) -> AlphaPolicy:
        return self._alpha_policy

    def reset(self, state: AircraftState) -> Command:
        self.memory[:] = 0.0
        self.memory[M_RESYNC] = 1.0
        return self.act(state)

    def act(self, state: AircraftState) -> Command:
        policy = self._alpha_policy
        mu, alpha_0 = ekf_thermal_act(
            self.memory, self.parameters, state.t_s, state.x_m, state.y_m, state.z_m, state.chi_rad,
            state.airspeed_mps, state.mu_rad, state.energy_rate_mps, state.zdot_mps, state.wind_north_mps,
            state.wind_east_mps, policy.alpha_0_rad,
        )  # fmt: skip
        self._alpha_cmd = alpha_command_at(policy.mode, alpha_0, policy.k_q_s, policy.authority_rad, state)
        return Command(alpha_rad=self._alpha_cmd, beta_rad=0.0, mu_rad=mu)

    def pause(self) -> None:
        """The guard flies: restart in cruise on return."""
        self.memory[M_RESYNC] = 1.0

    def log_fields(self) -> dict[str, float]:
        m = self.memory
        return {
            "netto_mps": float(m[M_NETTO]),
            "circling": float(m[M_MODE]),
            "ekf_strength_mps": float(m[M_X]),
            "ekf_radius_m": float(m[M_X + 1]),
            "ekf_x_m": float(m[M_X + 2]),
            "ekf_y_m": float(m[M_X + 3]),
            "mu_cmd_rad": float(m[M_MU_CMD]),
            "beta_cmd_rad": 0.0,
            "alpha_cmd_rad": self._alpha_cmd,
        }


# ---------------------------------------------------------------------------------------------------
# Kernels.


@kernel(inline=True)
def ekf_update(
    X: np.ndarray, P: np.ndarray, z: float, px: float, py: float, drift_x: float, drift_y: float,
    q_w: float, q_xy: float, r_var: float, radius_floor_m: float,
) -> float:  # fmt: skip
    """One step of the Gaussian-updraft EKF on ``X = [W, R, x, y]`` and ``P`` (16 values, row by row),
    in place (module docstring): the measurement ``z`` (netto, m/s) taken at ``(px, py)``, the
    centre's drift since the last step ``(drift_x, drift_y)``, process variances ``q_w`` (strength) and
    ``q_xy`` (radius and position), measurement variance ``r_var``. Returns the predicted measurement."""
    X[2] += drift_x
    X[3] += drift_y
    P[0] += q_w
    P[5] += q_xy
    P[10] += q_xy
    P[15] += q_xy
    dx = X[2] - px
    dy = X[3] - py
    d2 = dx * dx + dy * dy
    R2 = X[1] * X[1]
    expon = math.exp(-d2 / R2)
    w = X[0] * expon
    h0 = expon
    h1 = 2.0 * X[0] * (d2 / (R2 * X[1])) * expon
    h2 = -2.0 * (X[0] * dx / R2) * expon
    h3 = -2.0 * (X[0] * dy / R2) * expon
    p12_0 = P[0] * h0 + P[1] * h1 + P[2] * h2 + P[3] * h3
    p12_1 = P[4] * h0 + P[5] * h1 + P[6] * h2 + P[7] * h3
    p12_2 = P[8] * h0 + P[9] * h1 + P[10] * h2 + P[11] * h3
    p12_3 = P[12] * h0 + P[13] * h1 + P[14] * h2 + P[15] * h3
    s = h0 * p12_0 + h1 * p12_1 + h2 * p12_2 + h3 * p12_3 + r_var
    innovation = z - w
    k0, k1, k2, k3 = p12_0 / s, p12_1 / s, p12_2 / s, p12_3 / s
    X[0] += k0 * innovation
    X[1] += k1 * innovation
    X[2] += k2 * innovation
    X[3] += k3 * innovation
    if not X[1] > radius_floor_m:
        X[1] = radius_floor_m
    for i in range(4):
        ki = k0 if i == 0 else k1 if i == 1 else k2 if i == 2 else k3
        P[4 * i] -= ki * p12_0
        P[4 * i + 1] -= ki * p12_1
        P[4 * i + 2] -= ki * p12_2
        P[4 * i + 3] -= ki * p12_3
    for i in range(4):
        for j in range(i + 1, 4):
            mean = 0.5 * (P[4 * i + j] + P[4 * j + i])
            P[4 * i + j] = mean
            P[4 * j + i] = mean
    return w


@kernel(inline=True)
def ekf_reset(
    X: np.ndarray, P: np.ndarray, strength: float, radius_m: float, x_m: float, y_m: float,
    p_w: float, p_r: float, p_xy: float,
) -> None:  # fmt: skip
    """The filter's start: ``X = [strength, radius, x, y]``, ``P = diag(p_w, p_r, p_xy, p_xy)``."""
    X[0] = strength
    X[1] = radius_m
    X[2] = x_m
    X[3] = y_m
    for i in range(16):
        P[i] = 0.0
    P[0] = p_w
    P[5] = p_r
    P[10] = p_xy
    P[15] = p_xy


@kernel(inline=True)
def circle_bank_target(
    x_m: float, y_m: float, chi_rad: float, speed_mps: float, centre_x_m: float, centre_y_m: float,
    radius_m: float, turn_sign: float, radial_gain: float, course_gain_per_s: float, bank_max_rad: float,
) -> float:  # fmt: skip
    """The bank that steers onto a circle of ``radius_m`` around a centre, turning right
    (``turn_sign = 1``) or left (-1); x north, y east, ``chi`` the course.

    The course wanted is the circle's tangent at the glider's bearing from the centre, turned
    ``atan(radial_gain (d - r) / r)`` towards the centre (away from it inside the circle: far out it
    points at the centre); the turn rate is the circle's own, ``V r / max(d, r)^2`` (``V / r`` on it,
    fading far out), plus ``course_gain`` times the course error; the bank is the coordinated turn's,
    ``atan(V chidot / g)``, within ``+-bank_max_rad``."""
    dx = x_m - centre_x_m
    dy = y_m - centre_y_m
    d = math.sqrt(dx * dx + dy * dy)
    bearing = math.atan2(dy, dx)
    correction = math.atan(radial_gain * (d - radius_m) / radius_m)
    course = bearing + turn_sign * (0.5 * math.pi + correction)
    error = wrap_angle_rad(course - chi_rad)
    reach = d if d > radius_m else radius_m
    rate = turn_sign * speed_mps * radius_m / (reach * reach) + course_gain_per_s * error
    bank = math.atan(speed_mps * rate / G_MPS2)
    return bank_max_rad if bank > bank_max_rad else -bank_max_rad if bank < -bank_max_rad else bank


@kernel(inline=True)
def toward(value: float, target: float, max_step: float) -> float:
    """``value`` moved towards ``target`` by at most ``max_step``."""
    change = target - value
    return value + (max_step if change > max_step else -max_step if change < -max_step else change)


@kernel(inline=True)
def loiter_radius_m(airspeed_mps: float, bank_rad: float) -> float:
    """ArduPilot's thermalling radius ``V^2 / (g tan(bank))``."""
    return airspeed_mps * airspeed_mps / (G_MPS2 * math.tan(bank_rad))


@kernel(inline=True)
def _spiral_from_here(m: np.ndarray, prm: np.ndarray, x_m: float, y_m: float) -> None:
    """Put the spiral's radius where the glider is (within the spiral's bounds), on a start, a hand-back
    of the guard or a thermal's exit; a first start spirals outwards."""
    r2 = x_m * x_m + y_m * y_m
    inner2, outer2 = prm[E_SPIRAL_IN2], prm[E_SPIRAL_OUT2]
    m[M_SPIRAL_R2] = inner2 if r2 < inner2 else outer2 if r2 > outer2 else r2
    if m[M_SPIRAL_SIGN] == 0.0:
        m[M_SPIRAL_SIGN] = 1.0


@kernel(inline=True)
def _spiral_radius_m(m: np.ndarray, prm: np.ndarray, flown_m: float) -> float:
    """The spiral's radius after ``flown_m`` more metres along it: the squared radius moves by
    ``spacing / pi`` per metre flown (on an Archimedean spiral of ``spacing`` per turn, ``dr/ds =
    spacing / (2 pi r)``, so ``d(r^2)/ds = spacing / pi``: it sweeps the same area per metre at every
    radius), outwards to the outer bound, then inwards to the inner bound, and so on."""
    r2 = m[M_SPIRAL_R2] + m[M_SPIRAL_SIGN] * prm[E_SPIRAL_RATE] * flown_m
    if r2 >= prm[E_SPIRAL_OUT2]:
        r2 = prm[E_SPIRAL_OUT2]
        m[M_SPIRAL_SIGN] = -1.0
    elif r2 <= prm[E_SPIRAL_IN2]:
        r2 = prm[E_SPIRAL_IN2]
        m[M_SPIRAL_SIGN] = 1.0
    m[M_SPIRAL_R2] = r2
    return math.sqrt(r2)


@kernel
def ekf_thermal_act(
    m: np.ndarray, prm: np.ndarray, t_s: float, x_m: float, y_m: float, z_m: float, chi_rad: float,
    airspeed_mps: float, mu_rad: float, energy_rate_mps: float, zdot_mps: float, wind_north_mps: float,
    wind_east_mps: float, alpha_glide_rad: float,
) -> tuple[float, float]:  # fmt: skip
    """One control period of ``ekf_thermal`` (module docstring) on its memory ``m`` (``MEMORY``) with
    parameters ``prm`` (``PARAMETERS``): returns the bank command and the alpha the alpha policy is to
    hold: ``alpha_glide_rad`` (the policy's own), or in the circle the thermalling alpha when one is set
    (``thermal_alpha_rad`` not NaN), moved at most ``max_alpha_step_rad`` a period."""
    K, CD0, CdL, CLmin, k = prm[E_K], prm[E_CD0], prm[E_CDL], prm[E_CLMIN], prm[E_KIND]
    netto = netto_mps(energy_rate_mps, airspeed_mps, mu_rad, K, CD0, CdL, CLmin, k)
    m[M_NETTO] = netto
    if m[M_RESYNC] != 0.0:  # a start, or the guard handed back: cruise from the state now
        m[M_RESYNC] = 0.0
        m[M_MODE] = CRUISE
        m[M_T_START] = t_s
        m[M_TRIGGER] = netto
        m[M_MU_CMD] = mu_rad
        m[M_ALPHA_0] = alpha_glide_rad
        _spiral_from_here(m, prm, x_m, y_m)
        if prm[E_SEARCH] != 0.0:  # a new search leg, offset from the course now (the centre's bearing)
            u = m[M_LEG] * GOLDEN_FRACTION
            m[M_COURSE] = wrap_angle_rad(chi_rad + math.asin(u - math.floor(u)))
            m[M_LEG] += 1.0
            m[M_STEERING] = 1.0
    else:
        m[M_TRIGGER] += prm[E_TRIGGER_GAIN] * (netto - m[M_TRIGGER])
    bank = prm[E_BANK]
    expected_sink = polar_sink_mps(airspeed_mps, bank, K, CD0, CdL, CLmin, k)
    radius = loiter_radius_m(airspeed_mps, bank)
    X = m[M_X : M_X + 4]
    P = m[M_P : M_P + 16]
    target = 0.0
    if m[M_MODE] == CRUISE:
        if t_s - m[M_T_START] >= prm[E_MIN_CRUISE] and m[M_TRIGGER] - expected_sink > prm[E_VSPEED]:
            ahead = prm[E_AHEAD]
            ekf_reset(
                X, P, m[M_TRIGGER], prm[E_R_INIT], x_m + ahead * math.cos(chi_rad),
                y_m + ahead * math.sin(chi_rad), prm[E_P_W], prm[E_P_R], prm[E_P_XY],
            )  # fmt: skip
            m[M_MODE] = THERMAL
            m[M_T_START] = t_s
            m[M_Z_START] = z_m
            m[M_CLIMB] = 0.0
            m[M_CX] = X[2]
            m[M_CY] = X[3]
            m[M_COUNTDOWN] = 0.0
            m[M_THERMALABILITY] = X[0] * math.exp(-((radius / X[1]) ** 2)) - expected_sink
            m[M_STEERING] = 0.0
        elif m[M_STEERING] != 0.0:  # hold the search leg's course, banking at most the thermalling bank
            rate = prm[E_COURSE_GAIN] * wrap_angle_rad(m[M_COURSE] - chi_rad)
            target = math.atan(airspeed_mps * rate / G_MPS2)
            target = bank if target > bank else -bank if target < -bank else target
        elif not math.isnan(prm[E_RING]):  # the search ring round the arena's centre, turning right
            target = circle_bank_target(
                x_m, y_m, chi_rad, airspeed_mps, 0.0, 0.0, prm[E_RING], 1.0, prm[E_RADIAL_GAIN],
                prm[E_COURSE_GAIN], bank,
            )  # fmt: skip
        elif not math.isnan(prm[E_SPIRAL_RATE]):  # the spiral round the arena's centre, turning right
            target = circle_bank_target(
                x_m, y_m, chi_rad, airspeed_mps, 0.0, 0.0, _spiral_radius_m(m, prm, airspeed_mps * prm[E_DT]),
                1.0, prm[E_RADIAL_GAIN], prm[E_COURSE_GAIN], bank,
            )  # fmt: skip
    if m[M_MODE] == THERMAL:
        dt = prm[E_DT]
        tau = 3.0 * radius / airspeed_mps  # ArduPilot's 1 / (3 tau_circle) Hz low-pass, as a time constant
        m[M_CLIMB] += (1.0 - math.exp(-dt / tau)) * (zdot_mps - m[M_CLIMB])
        m[M_COUNTDOWN] -= 1.0
        if m[M_COUNTDOWN] <= 0.0:
            m[M_COUNTDOWN] = prm[E_EKF_STEPS]
            period = prm[E_EKF_STEPS] * dt
            ekf_update(
                X, P, netto, x_m, y_m, wind_north_mps * period, wind_east_mps * period, prm[E_Q_W],
                prm[E_Q_XY], prm[E_R], prm[E_R_FLOOR],
            )  # fmt: skip
            m[M_THERMALABILITY] = X[0] * math.exp(-((radius / X[1]) ** 2)) - expected_sink
            gain = 1.0 - math.exp(-period / tau)
            m[M_CX] += gain * (X[2] - m[M_CX])
            m[M_CY] += gain * (X[3] - m[M_CY])
        if t_s - m[M_T_START] >= prm[E_MIN_THERMAL] and (
            m[M_THERMALABILITY] < prm[E_MCCREADY]
            or z_m < m[M_Z_START] - prm[E_HEIGHT_MARGIN]
            or m[M_CLIMB] < prm[E_CLIMB_EXIT]
        ):
            m[M_MODE] = CRUISE
            m[M_T_START] = t_s
            _spiral_from_here(m, prm, x_m, y_m)
        else:
            target = circle_bank_target(
                x_m, y_m, chi_rad, airspeed_mps, m[M_CX], m[M_CY], radius, 1.0, prm[E_RADIAL_GAIN],
                prm[E_COURSE_GAIN], prm[E_BANK_MAX],
            )  # fmt: skip
    m[M_MU_CMD] = toward(m[M_MU_CMD], target, prm[E_MAX_STEP])
    alpha = alpha_glide_rad
    if m[M_MODE] == THERMAL and not math.isnan(prm[E_THERMAL_ALPHA]):
        alpha = prm[E_THERMAL_ALPHA]
    elif m[M_MODE] == CRUISE and not math.isnan(prm[E_CRUISE_ALPHA]):
        alpha = prm[E_CRUISE_ALPHA]
    m[M_ALPHA_0] = toward(m[M_ALPHA_0], alpha, prm[E_ALPHA_STEP])
    return m[M_MU_CMD], m[M_ALPHA_0]
