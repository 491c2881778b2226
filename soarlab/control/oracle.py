"""``oracle``: a NON-CAUSAL upper bound that reads the thermal field. Not a competitor.

It knows what no glider can measure: every thermal's centre, drift, strength ``w*``, depth ``zi``, life
coefficient ``c`` and death time, at every instant. With that it flies to the best reachable thermal
and circles its core at the bank and lift coefficient (so the speed) that maximise the climb rate, from
the polar and the thermal's own profile. It is there to show what the field offers a glider that
centres perfectly; it says nothing about what a controller could learn.

The circle (``best_circle``): for a thermal at height ``z``, over a grid of banks ``mu`` and lift
coefficients ``CL`` (best glide up to ``stall_margin_deg = 4`` below the stall limit ``alpha_max``:
the field's 0.1 m/s vertical noise moves the air-relative alpha by a degree at 9 m/s, and a 3 deg
margin still stalled), the steady helix of the point mass (``steady_turn``: MODELS.md §3 at
beta = 0, as ``soarlab.polar.steady_glide``) gives airspeed ``V``, sink and radius
``r = V^2 cos(gamma) / (g tan(mu))``; the climb is ``thermal_updraft_mps(r, z) - sink``, and the
circle is the grid point of largest climb (the first, on ties). ``thermal_updraft_mps`` is the
thermal's own Allen updraft at distance ``r`` (its life coefficient times ``allen.contribution`` with
no environment sink: that sink is nearly uniform over a circle and does not move the optimum).

The choice (``oracle_score``), re-planned every ``plan_period_s``: for each thermal present, the mean
climb rate over the next ``horizon_s`` if the glider glides there at best glide and then circles at
the optimum for the height it arrives at: ``(climb (H - t_glide) - height lost) / H``. A thermal is
reachable when it arrives above ``floor_m`` and the thermal lives at least ``min_stay_s`` after the
arrival. It flies to the reachable thermal of best score (of all, when none is reachable), and keeps
its current one unless another scores ``switch_margin_mps`` more.

The flying: the circle's centre is the thermal's centre extrapolated along its drift from the last
plan; ``ekf_thermal.circle_bank_target`` steers onto the circle (turning right), which far out points
at the centre, banking at most ``bank_max_deg = 45`` (the top of the circle grid too): with 70 deg
allowed, the turn towards a first thermal dived the point mass to 24 m/s and the phugoid that
followed stalled it. Within ``approach_m`` of the circle the oracle holds the optimum's alpha (through the
alpha policy's mode: with ``air_relative`` the air-relative alpha); outside it the alpha policy's own
alpha (best glide by default). The bank command moves at most ``bank_rate_dps = 20`` deg a second, the
alpha the policy holds at most ``alpha_rate_dps = 1`` deg a second: a step of 4 deg from best glide to
the circle's alpha pulls the point mass into a phugoid that swings its airspeed from 22 to 6 m/s.

What the oracle reads of the field goes through one function each (the seam a second thermal model
plugs into): the thermals present at ``t`` with their centres, drifts, strengths, depths, lives and
deaths (``Oracle.thermal_table`` here, from ``ThermalField.thermals_at``; ``soarlab.fast.kernels``
fills the same table from its lanes), and the updraft at distance ``r`` from a thermal's centre at
height ``z`` (``thermal_updraft_mps``). Everything else is one kernel, ``oracle_act``, on a flat memory
array, called by this class and by the compiled engine alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from soarlab.aircraft.airframes import BeelerAirframe, beeler_airframe_of
from soarlab.aircraft.base import AircraftState, Command
from soarlab.aircraft.point_mass import drag_polar
from soarlab.atmosphere.allen import CEILING_H, contribution, height_terms
from soarlab.atmosphere.field import ThermalField
from soarlab.control.alpha import AlphaPolicy, alpha_command_at
from soarlab.control.base import NoTheta
from soarlab.control.ekf_thermal import circle_bank_target, toward
from soarlab.errors import ParameterError, check_finite, check_positive
from soarlab.numerics import kernel
from soarlab.units import G_MPS2, RAD_PER_DEG, RHO_SEA_LEVEL_KGPM3

TABLE_COLUMNS: Final = ("x_m", "y_m", "vx_mps", "vy_mps", "w_star_mps", "zi_m", "c", "t_birth_s", "t_death_s")
"""One row per thermal present: what the oracle knows of it."""
T_X, T_Y, T_VX, T_VY, T_WSTAR, T_ZI, T_C, T_BIRTH, T_DEATH = range(len(TABLE_COLUMNS))

PARAMETERS: Final = (
    "plan_steps", "horizon_s", "floor_m", "min_stay_s", "switch_margin_mps", "approach_m",
    "max_bank_step_rad", "radial_gain", "course_gain_per_s", "bank_max_rad", "mu_lo_rad", "mu_hi_rad",
    "n_mu", "CL_lo", "CL_hi", "n_CL", "polar_K", "polar_CD0", "polar_CdL", "polar_CLmin", "polar_k",
    "CLalpha_per_rad", "alpha0_rad", "max_alpha_step_rad",
)  # fmt: skip
"""The entries of the parameter array ``oracle_act`` takes, in order."""
(
    O_PLAN_STEPS, O_HORIZON, O_FLOOR, O_MIN_STAY, O_MARGIN, O_APPROACH, O_MAX_STEP, O_RADIAL_GAIN,
    O_COURSE_GAIN, O_BANK_MAX, O_MU_LO, O_MU_HI, O_N_MU, O_CL_LO, O_CL_HI, O_N_CL, O_K, O_CD0, O_CDL,
    O_CLMIN, O_KIND, O_CLALPHA, O_ALPHA0, O_ALPHA_STEP,
) = range(len(PARAMETERS))  # fmt: skip

MEMORY: Final = (
    "has_target", "target_birth_s", "target_death_s", "target_x_m", "target_y_m", "target_vx_mps",
    "target_vy_mps", "t_plan_s", "radius_m", "bank_rad", "alpha_rad", "climb_mps", "score_mps",
    "countdown", "mu_cmd_rad", "circling", "resync", "alpha_0_rad",
)  # fmt: skip
(
    N_HAS, N_BIRTH, N_DEATH, N_X, N_Y, N_VX, N_VY, N_T_PLAN, N_RADIUS, N_BANK, N_ALPHA, N_CLIMB, N_SCORE,
    N_COUNTDOWN, N_MU_CMD, N_CIRCLING, N_RESYNC, N_ALPHA_0,
) = range(len(MEMORY))  # fmt: skip
N_MEMORY: Final = len(MEMORY)

LOG_FIELDS: Final = ("circling", "oracle_climb_mps", "oracle_radius_m", "oracle_bank_rad")
"""The controller's own log columns (then the commands), as ``log_fields`` gives them."""


@dataclass(frozen=True, slots=True)
class OracleConfig:
    """The oracle's parameters (module docstring)."""

    plan_period_s: float = 1.0
    horizon_s: float = 120.0
    floor_m: float = 30.0
    min_stay_s: float = 60.0
    switch_margin_mps: float = 0.3
    approach_m: float = 30.0
    bank_rate_dps: float = 20.0
    alpha_rate_dps: float = 1.0
    radial_gain: float = 1.0
    course_gain_per_s: float = 0.5
    bank_min_deg: float = 10.0
    bank_max_deg: float = 45.0
    n_bank: int = 26
    n_CL: int = 21
    stall_margin_deg: float = 4.0

    def __post_init__(self) -> None:
        for name in (
            "plan_period_s", "horizon_s", "approach_m", "bank_rate_dps", "radial_gain", "course_gain_per_s",
            "stall_margin_deg", "alpha_rate_dps",
        ):  # fmt: skip
            check_positive(name, getattr(self, name))
        for name in ("floor_m", "min_stay_s", "switch_margin_mps"):
            if not check_finite(name, getattr(self, name)) >= 0.0:
                raise ParameterError(f"{name}: must be >= 0, got {getattr(self, name)!r}")
        if not 0.0 < check_finite("bank_min_deg", self.bank_min_deg) < self.bank_max_deg < 80.0:
            raise ParameterError(
                f"bank_min_deg, bank_max_deg: expected 0 < min < max < 80 deg, got {self.bank_min_deg!r}, "
                f"{self.bank_max_deg!r}"
            )
        for name in ("n_bank", "n_CL"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 2:
                raise ParameterError(f"{name}: expected an integer >= 2, got {value!r}")

    def parameters(self, control_dt_s: float, airframe: Any) -> np.ndarray:
        """The parameter array ``oracle_act`` takes (``PARAMETERS``), with the airframe's polar."""
        dt = check_positive("control_dt_s", control_dt_s)
        af = beeler_airframe_of(airframe)
        if not isinstance(af, BeelerAirframe):
            raise ParameterError(
                f"airframe: the oracle needs a Beeler polar (a BeelerAirframe or a JSBSim twin of one), got "
                f"{getattr(airframe, 'name', airframe)!r}"
            )
        values = {
            "plan_steps": float(max(1, round(self.plan_period_s / dt))),
            "horizon_s": self.horizon_s,
            "floor_m": self.floor_m,
            "min_stay_s": self.min_stay_s,
            "switch_margin_mps": self.switch_margin_mps,
            "approach_m": self.approach_m,
            "max_bank_step_rad": self.bank_rate_dps * RAD_PER_DEG * dt,
            "radial_gain": self.radial_gain,
            "course_gain_per_s": self.course_gain_per_s,
            "bank_max_rad": self.bank_max_deg * RAD_PER_DEG,
            "mu_lo_rad": self.bank_min_deg * RAD_PER_DEG,
            "mu_hi_rad": self.bank_max_deg * RAD_PER_DEG,
            "n_mu": float(self.n_bank),
            "CL_lo": af.best_glide_CL(),
            "CL_hi": af.lift_coefficient(af.alpha_max_rad - self.stall_margin_deg * RAD_PER_DEG),
            "n_CL": float(self.n_CL),
            "polar_K": 2.0 * af.mass_kg * G_MPS2 / (RHO_SEA_LEVEL_KGPM3 * af.wing_area_m2),
            "polar_CD0": af.CD0,
            "polar_CdL": af.CdL,
            "polar_CLmin": af.CLmin,
            "polar_k": af.induced_k,
            "CLalpha_per_rad": af.CLalpha_per_rad,
            "alpha0_rad": af.alpha0_rad,
            "max_alpha_step_rad": self.alpha_rate_dps * RAD_PER_DEG * dt,
        }
        return np.array([values[name] for name in PARAMETERS], dtype=np.float64)


class Oracle(NoTheta):
    """The field-reading upper bound (module docstring). It needs the field: ``bind_field(field)``
    (``build_controller(..., field=...)`` does it) before ``reset``."""

    def __init__(
        self, config: OracleConfig, *, alpha_policy: AlphaPolicy, control_dt_s: float, airframe: Any,
        field: Any = None,
    ) -> None:  # fmt: skip
        self.config = config
        self._alpha_policy = alpha_policy
        self.parameters = config.parameters(control_dt_s, airframe)
        """``PARAMETERS``, as the compiled engine takes them too."""
        self.memory = np.zeros(N_MEMORY)
        self.field = None
        if field is not None:
            self.bind_field(field)
        self._alpha_cmd = math.nan

    def bind_field(self, field: Any) -> None:
        """The thermal field the oracle reads (the one the aircraft flies in). Its circles are planned
        on Allen's profile (``thermal_updraft_mps``), so a field of another thermal model is refused."""
        model = field.model.name if isinstance(field, ThermalField) else "allen"
        if model != "allen":
            raise ParameterError(
                f"atmosphere.model.type: the oracle plans its circles on Allen's profile, so it flies "
                f"only in allen thermals, got {model!r}"
            )
        self.field = field

    @property
    def alpha_policy(self) -> AlphaPolicy:
        return self._alpha_policy

    def thermal_table(self, t_s: float) -> np.ndarray:
        """The thermals present at ``t_s``, one row each (``TABLE_COLUMNS``), from
        ``ThermalField.thermals_at``: the one place the oracle reads the field's thermals."""
        if self.field is None:
            raise ParameterError(
                "oracle: no thermal field bound; build it with build_controller(..., field=field) or call "
                "bind_field(field) before reset"
            )
        snap = self.field.thermals_at(t_s)
        table = np.empty((len(snap), len(TABLE_COLUMNS)))
        table[:, T_X] = snap.x_m
        table[:, T_Y] = snap.y_m
        table[:, T_VX] = [th.vx_mps for th in snap.thermals]
        table[:, T_VY] = [th.vy_mps for th in snap.thermals]
        table[:, T_WSTAR] = snap.w_star_mps
        table[:, T_ZI] = snap.zi_m
        table[:, T_C] = snap.c
        table[:, T_BIRTH] = [th.t_birth_s for th in snap.thermals]
        table[:, T_DEATH] = [th.t_death_s for th in snap.thermals]
        return table

    def reset(self, state: AircraftState) -> Command:
        self.memory[:] = 0.0
        self.memory[N_RESYNC] = 1.0
        return self.act(state)

    def act(self, state: AircraftState) -> Command:
        m = self.memory
        plan = oracle_due(m)
        table = self.thermal_table(state.t_s) if plan else _NO_TABLE
        mu, alpha_0 = oracle_act(
            m, self.parameters, table, table.shape[0], plan, state.t_s, state.x_m, state.y_m, state.z_m,
            state.chi_rad, state.airspeed_mps, state.mu_rad, self._alpha_policy.alpha_0_rad,
        )  # fmt: skip
        policy = self._alpha_policy
        self._alpha_cmd = alpha_command_at(policy.mode, alpha_0, policy.k_q_s, policy.authority_rad, state)
        return Command(alpha_rad=self._alpha_cmd, beta_rad=0.0, mu_rad=mu)

    def pause(self) -> None:
        """The guard flies: re-plan from the state on return."""
        self.memory[N_RESYNC] = 1.0

    def log_fields(self) -> dict[str, float]:
        m = self.memory
        return {
            "circling": float(m[N_CIRCLING]),
            "oracle_climb_mps": float(m[N_CLIMB]),
            "oracle_radius_m": float(m[N_RADIUS]),
            "oracle_bank_rad": float(m[N_BANK]),
            "mu_cmd_rad": float(m[N_MU_CMD]),
            "beta_cmd_rad": 0.0,
            "alpha_cmd_rad": self._alpha_cmd,
        }


_NO_TABLE = np.empty((0, len(TABLE_COLUMNS)))


# ---------------------------------------------------------------------------------------------------
# Kernels.


@kernel(inline=True)
def thermal_updraft_mps(r_m: float, z_m: float, w_star_mps: float, zi_m: float, c: float) -> float:
    """The updraft of one thermal at distance ``r_m`` from its centre at height ``z_m``: its life
    coefficient ``c`` times Allen's ``contribution`` without environment sink (0 at or below ground and
    above the ceiling ``0.9 zi``)."""
    h = z_m / zi_m
    if not 0.0 < h <= CEILING_H:
        return 0.0
    w_bar, r2bar, swd = height_terms(h, w_star_mps, zi_m)
    return c * contribution(r_m, w_bar, r2bar, swd, 0.0)


@kernel(inline=True)
def steady_turn(
    CL: float, mu_rad: float, K_m2ps2: float, CD0: float, CdL: float, CLmin: float, induced_k: float
) -> tuple[float, float, float]:
    """``(V, sink, radius)`` of the point mass's steady helix at ``CL`` and bank ``mu`` (beta = 0):
    ``gamma = -atan2(CD, CL cos mu)``, ``V^2 = K cos(gamma) / (CL cos mu)``, ``sink = -V sin(gamma)``,
    ``radius = V^2 cos(gamma) / (g tan mu)`` (``soarlab.polar.steady_glide``; ``K = 2 m g / (rho S)``),
    with ``CD`` the point mass's ``drag_polar`` at ``CC = 0``."""
    cos_mu = math.cos(mu_rad)
    CD = drag_polar(CL, 0.0, CD0, CdL, CLmin, induced_k, 0.0)
    gamma = -math.atan2(CD, CL * cos_mu)
    cos_g = math.cos(gamma)
    V = math.sqrt(K_m2ps2 * cos_g / (CL * cos_mu))
    tan_mu = math.tan(mu_rad)
    radius = math.inf if tan_mu == 0.0 else V * V * cos_g / (G_MPS2 * abs(tan_mu))
    return V, -V * math.sin(gamma), radius


@kernel(inline=True)
def best_circle(
    z_m: float, w_star_mps: float, zi_m: float, c: float, prm: np.ndarray
) -> tuple[float, float, float, float]:
    """``(climb, CL, bank, radius)`` of the best circle in a thermal at height ``z_m``: the grid point
    (``prm``'s banks and lift coefficients, both ends included) of largest
    ``thermal_updraft_mps(radius) - sink``, the first on ties."""
    K, CD0, CdL, CLmin, k = prm[O_K], prm[O_CD0], prm[O_CDL], prm[O_CLMIN], prm[O_KIND]
    n_mu, n_CL = int(prm[O_N_MU]), int(prm[O_N_CL])
    best, best_CL, best_mu, best_r = -math.inf, prm[O_CL_LO], prm[O_MU_LO], math.nan
    for i in range(n_mu):
        mu = prm[O_MU_LO] + (prm[O_MU_HI] - prm[O_MU_LO]) * i / (n_mu - 1)
        for j in range(n_CL):
            CL = prm[O_CL_LO] + (prm[O_CL_HI] - prm[O_CL_LO]) * j / (n_CL - 1)
            _, sink, radius = steady_turn(CL, mu, K, CD0, CdL, CLmin, k)
            climb = thermal_updraft_mps(radius, z_m, w_star_mps, zi_m, c) - sink
            if climb > best:
                best, best_CL, best_mu, best_r = climb, CL, mu, radius
    return best, best_CL, best_mu, best_r


@kernel(inline=True)
def oracle_score(
    row: np.ndarray, t_s: float, x_m: float, y_m: float, z_m: float, prm: np.ndarray, current: bool
) -> tuple[float, bool, float, float, float, float]:
    """``(score, reachable, climb, CL, bank, radius)`` of one thermal (a ``TABLE_COLUMNS`` row): the mean
    climb over the horizon of gliding there at best glide and circling at the best circle of the height
    it arrives at (module docstring). ``current``: the thermal being flown to or circled."""
    K, CD0, CdL, CLmin, k = prm[O_K], prm[O_CD0], prm[O_CDL], prm[O_CLMIN], prm[O_KIND]
    V_glide, sink_glide, _ = steady_turn(prm[O_CL_LO], 0.0, K, CD0, CdL, CLmin, k)
    dx = row[T_X] - x_m
    dy = row[T_Y] - y_m
    d = math.sqrt(dx * dx + dy * dy)
    climb, CL, mu, radius = best_circle(z_m, row[T_WSTAR], row[T_ZI], row[T_C], prm)
    glide = d - radius if d > radius else 0.0
    t_glide = glide / V_glide
    loss = t_glide * sink_glide
    if loss > 0.0:  # the circle of the height it arrives at
        climb, CL, mu, radius = best_circle(z_m - loss, row[T_WSTAR], row[T_ZI], row[T_C], prm)
    horizon = prm[O_HORIZON]
    stay = horizon - t_glide if horizon > t_glide else 0.0
    score = (climb * stay - loss) / horizon
    if current:
        score += prm[O_MARGIN]
    reachable = z_m - loss > prm[O_FLOOR] and row[T_DEATH] - t_s - t_glide >= prm[O_MIN_STAY]
    return score, reachable, climb, CL, mu, radius


@kernel(inline=True)
def oracle_due(m: np.ndarray) -> bool:
    """Whether this control period re-plans (and so needs the thermal table): after a start or a
    resync, and every ``plan_steps`` periods."""
    return m[N_RESYNC] != 0.0 or m[N_COUNTDOWN] <= 1.0


@kernel
def oracle_act(
    m: np.ndarray, prm: np.ndarray, table: np.ndarray, n: int, plan: bool, t_s: float, x_m: float, y_m: float,
    z_m: float, chi_rad: float, airspeed_mps: float, mu_rad: float, alpha_glide_rad: float,
) -> tuple[float, float]:  # fmt: skip
    """One control period of the oracle on its memory ``m`` (``MEMORY``), parameters ``prm``
    (``PARAMETERS``) and, when ``plan``, the ``n`` rows of ``table`` (``TABLE_COLUMNS``): returns the
    bank command and the alpha the alpha policy is to hold (``alpha_glide_rad`` outside the circle).
    ``plan`` is ``oracle_due(m)``, taken before the call."""
    if m[N_RESYNC] != 0.0:
        m[N_RESYNC] = 0.0
        m[N_HAS] = 0.0
        m[N_MU_CMD] = mu_rad
        m[N_ALPHA_0] = alpha_glide_rad
        m[N_COUNTDOWN] = 1.0
    m[N_COUNTDOWN] -= 1.0
    if plan:
        m[N_COUNTDOWN] = prm[O_PLAN_STEPS]
        best = -1
        best_score = -math.inf
        best_reachable = False
        for i in range(n):
            row = table[i]
            current = m[N_HAS] != 0.0 and row[T_BIRTH] == m[N_BIRTH] and row[T_DEATH] == m[N_DEATH]
            score, reachable, climb, CL, mu, radius = oracle_score(row, t_s, x_m, y_m, z_m, prm, current)
            if (reachable and not best_reachable) or (reachable == best_reachable and score > best_score):
                best, best_score, best_reachable = i, score, reachable
                m[N_CLIMB], m[N_BANK], m[N_RADIUS] = climb, mu, radius
                m[N_ALPHA] = CL / prm[O_CLALPHA] + prm[O_ALPHA0]
        if best < 0:
            m[N_HAS] = 0.0
        else:
            row = table[best]
            m[N_HAS] = 1.0
            m[N_BIRTH], m[N_DEATH] = row[T_BIRTH], row[T_DEATH]
            m[N_X], m[N_Y], m[N_VX], m[N_VY] = row[T_X], row[T_Y], row[T_VX], row[T_VY]
            m[N_T_PLAN] = t_s
            m[N_SCORE] = best_score
    target = 0.0
    alpha = alpha_glide_rad
    m[N_CIRCLING] = 0.0
    if m[N_HAS] != 0.0:
        age = t_s - m[N_T_PLAN]
        cx = m[N_X] + m[N_VX] * age
        cy = m[N_Y] + m[N_VY] * age
        dx = x_m - cx
        dy = y_m - cy
        radius = m[N_RADIUS]
        target = circle_bank_target(
            x_m, y_m, chi_rad, airspeed_mps, cx, cy, radius, 1.0, prm[O_RADIAL_GAIN], prm[O_COURSE_GAIN],
            prm[O_BANK_MAX],
        )  # fmt: skip
        if math.sqrt(dx * dx + dy * dy) < radius + prm[O_APPROACH]:
            alpha = m[N_ALPHA]
            m[N_CIRCLING] = 1.0
    m[N_MU_CMD] = toward(m[N_MU_CMD], target, prm[O_MAX_STEP])
    m[N_ALPHA_0] = toward(m[N_ALPHA_0], alpha, prm[O_ALPHA_STEP])
    return m[N_MU_CMD], m[N_ALPHA_0]
