"""A Reddy-style online tabular SARSA learner on wing-span cues (Reddy et al., PNAS 2016, Nature 2018).

Once every ``decision_s`` (about a second) the controller reads three coarse cues
(``soarlab.control.cues``), each on a few levels:

- ``a_z``, the change of the mean updraft at the centre of gravity between the last two decision
  intervals, per second;
- ``dw``, the updraft difference between the right and the left wing tip at the decision instant;
- the climb cue, the last interval's measured total-energy climb rate minus the reward baseline (the
  reward itself, so ``climb_levels = 1`` turns it off);

and the level of its own bank target (``-bank_max .. bank_max`` in steps of ``bank_step``). That is
the state ``s``. The actions are "bank one step left", "hold", "bank one step right" (clamped to
``+-bank_max``); the commanded bank then moves towards the target at ``bank_rate_dps`` at every control
step, so a change is a physical roll. Alpha comes from the alpha policy (air-relative best glide).

The reward of the interval just ended is the energy reward of Notter et al.:
``r = (E_k - E_{k-1}) / T - reward_baseline_mps`` with ``E = z + V^2 / (2 g)`` from the states at the two
decision instants, and the baseline the airframe's best-glide sink rate (negative, so that wings-level
best glide in still air earns about zero and any circle in still air costs). SARSA
(``Q(s, a) += learning_rate (r + discount Q(s', a') - Q(s, a))``) with ``a'`` chosen epsilon-greedily
from ``Q(s', .)`` (uniform random with probability ``epsilon``, else greedy, ties broken uniformly),
the uniforms drawn in blocks from the exploration Generator as the paper's learner draws them.

The table is ``theta`` (shape ``(n_states, 3)``): it persists across ``reset`` (online learning carries
over) and is saved and loaded with ``save_theta``/``load_theta`` (a warm start, ``controller.warm_start``).
The wing-tip cue needs the air at the tips: ``bind_air(field, cue_rng)`` gives the controller the wind
field it samples (the one the aircraft flies in) and the cue-noise Generator; ``build_controller`` binds
them (``sim.build`` passes the flight's). ``pause`` drops the pending transition; on return the bank
level is taken from the state's bank and the interval means restart.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from soarlab.aircraft.airframes import beeler_airframe_of
from soarlab.aircraft.base import AircraftState, Command, point_wind
from soarlab.control.alpha import AlphaPolicy
from soarlab.control.cues import (
    CueNoise,
    check_bank_levels,
    cue_level,
    decision_steps,
    updraft_acceleration_mps2,
    wing_tips_m,
)
from soarlab.control.features import first_max, greedy_action, tie_count
from soarlab.errors import (
    ParameterError,
    SoarlabError,
    check_finite,
    check_non_negative,
    check_positive,
    check_range,
)
from soarlab.numerics import kernel
from soarlab.units import RAD_PER_DEG

TABLE_FORMAT: Final = "soarlab.cue_sarsa_table"
TABLE_FORMAT_VERSION: Final = 1
N_ACTIONS: Final = 3
_UNIFORM_BLOCK: Final = 4096
_INT_FIELDS: Final = ("az_levels", "dw_levels", "climb_levels")


@dataclass(frozen=True, slots=True)
class CueSarsaConfig:
    """The learner's parameters (the registry's parameter names); angles in degrees.

    ``reward_baseline_mps`` and ``span_m`` default (NaN) to the airframe's best-glide sink (negative)
    and span; the registry fills them. ``*_noise_*`` is each cue's sensor-noise standard deviation.
    """

    decision_s: float = 1.0
    bank_step_deg: float = 15.0
    bank_max_deg: float = 45.0
    bank_rate_dps: float = 30.0
    az_levels: int = 3
    az_width_mps2: float = 0.1
    dw_levels: int = 3
    dw_width_mps: float = 0.04
    climb_levels: int = 3
    climb_width_mps: float = 0.2
    epsilon: float = 0.05
    learning_rate: float = 0.1
    discount: float = 0.9
    reward_baseline_mps: float = math.nan
    span_m: float = math.nan
    az_noise_mps2: float = 0.0
    dw_noise_mps: float = 0.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if name in _INT_FIELDS:
                if (
                    isinstance(value, bool)
                    or not isinstance(value, int | np.integer)
                    or value < 1
                    or value % 2 == 0
                ):
                    raise ParameterError(f"{name}: expected an odd integer >= 1, got {value!r}")
                object.__setattr__(self, name, int(value))
            elif name in ("reward_baseline_mps", "span_m") and isinstance(value, float) and math.isnan(value):
                continue
            else:
                object.__setattr__(self, name, check_finite(name, value))
        check_positive("decision_s", self.decision_s)
        check_range("bank_max_deg", self.bank_max_deg, 0.0, 80.0, low_open=True)
        check_range("bank_step_deg", self.bank_step_deg, 0.0, self.bank_max_deg, low_open=True)
        check_bank_levels(self.bank_max_deg, self.bank_step_deg)
        check_positive("bank_rate_dps", self.bank_rate_dps)
        for name in ("az_width_mps2", "dw_width_mps", "climb_width_mps", "learning_rate"):
            check_positive(name, getattr(self, name))
        check_range("epsilon", self.epsilon, 0.0, 1.0)
        if not 0.0 <= self.discount < 1.0:
            raise ParameterError(f"discount: must be in [0, 1), got {self.discount!r}")
        check_non_negative("az_noise_mps2", self.az_noise_mps2)
        check_non_negative("dw_noise_mps", self.dw_noise_mps)
        if not math.isnan(self.span_m):
            check_positive("span_m", self.span_m)

    @property
    def bank_half_levels(self) -> int:
        return round(self.bank_max_deg / self.bank_step_deg)

    @property
    def table_shape(self) -> tuple[int, int]:
        n_bank = 2 * self.bank_half_levels + 1
        return self.az_levels * self.dw_levels * self.climb_levels * n_bank, N_ACTIONS

    def layout(self) -> dict[str, float]:
        """What a saved table must agree on to be reused."""
        keys = ("bank_step_deg", "bank_max_deg", "az_levels", "az_width_mps2", "dw_levels", "dw_width_mps",
                "climb_levels", "climb_width_mps", "decision_s", "reward_baseline_mps")  # fmt: skip
        return {key: getattr(self, key) for key in keys}


@kernel(inline=True)
def cue_state(
    az_mps2: float, dw_mps: float, climb_mps: float, bank_level: int, az_width: float, az_levels: int,
    dw_width: float, dw_levels: int, climb_width: float, climb_levels: int, bank_half_levels: int,
) -> int:  # fmt: skip
    """The table row of one reading: the three cue levels and the bank level, row-major in that order."""
    i = cue_level(az_mps2, az_width, az_levels)
    i = i * dw_levels + cue_level(dw_mps, dw_width, dw_levels)
    i = i * climb_levels + cue_level(climb_mps, climb_width, climb_levels)
    return i * (2 * bank_half_levels + 1) + bank_level + bank_half_levels


@kernel(inline=True)
def sarsa_update(
    q_sa: float, reward: float, discount: float, q_next: float, learning_rate: float
) -> tuple[float, float]:
    """``(new Q(s, a), TD error)``: ``delta = r + discount Q(s', a') - Q(s, a)``, ``Q += lr delta``."""
    delta = reward + discount * q_next - q_sa
    return q_sa + learning_rate * delta, delta


@kernel(inline=True)
def bank_level_of(mu_rad: float, step_rad: float, half_levels: int) -> int:
    """The bank level nearest ``mu_rad`` (rounded half away from zero), clamped to ``+-half_levels``."""
    k = math.floor(abs(mu_rad) / step_rad + 0.5)
    if k > half_levels:
        k = half_levels
    return int(k) if mu_rad >= 0.0 else -int(k)


@kernel(inline=True)
def bank_toward(mu_cmd_rad: float, target_rad: float, max_step_rad: float) -> float:
    """The commanded bank moved towards ``target_rad`` by at most ``max_step_rad``."""
    change = target_rad - mu_cmd_rad
    step = max_step_rad if change > max_step_rad else -max_step_rad if change < -max_step_rad else change
    return mu_cmd_rad + step


class CueSarsaController:
    """The cue learner on the ``Controller`` seam (module docstring). ``control_dt_s`` is the period
    ``act`` is called at; ``decision_s`` must be a whole number of it."""

    def __init__(
        self,
        config: CueSarsaConfig,
        *,
        alpha_policy: AlphaPolicy,
        rng: np.random.Generator,
        control_dt_s: float,
        table: np.ndarray | None = None,
    ) -> None:
        if not isinstance(rng, np.random.Generator):
            raise ParameterError(f"rng: expected a numpy Generator, got {type(rng).__name__}")
        if math.isnan(config.span_m) or math.isnan(config.reward_baseline_mps):
            raise ParameterError("span_m, reward_baseline_mps: must be given (or taken from the airframe)")
        dt = check_positive("control_dt_s", control_dt_s)
        self._decision_steps = decision_steps(config.decision_s, dt)
        self.config = config
        self._alpha_policy = alpha_policy
        self._rng = rng
        self._interval_s = self._decision_steps * dt
        self._step_rad = config.bank_step_deg * RAD_PER_DEG
        self._half = config.bank_half_levels
        self._max_step_rad = config.bank_rate_dps * RAD_PER_DEG * dt
        self._table = np.zeros(config.table_shape)
        if table is not None:
            self._set_table(table)
        self._uniforms: list[float] = []
        self._u_next = 0
        self._noise = CueNoise(None)
        self._tip_wind: Any = None
        self._count = 0
        self._sum_up = 0.0
        self._mean_prev = math.nan
        self._pending = False
        self._resync = False
        self._s_prev = 0
        self._a_prev = 1
        self._E_prev_m = 0.0
        self._level = 0
        self._mu_cmd = 0.0
        self._alpha_cmd = math.nan
        self._clear_log()

    # -- the air the tips sense --------------------------------------------------------------------------

    def bind_air(self, field: Any, cue_rng: np.random.Generator | None) -> None:
        """Sample the wing-tip updraft in ``field`` (what the aircraft flies in), with the cue noise drawn
        from ``cue_rng`` (``seeding.generator(seed, "cue_noise")``; None only without noise)."""
        if not callable(getattr(field, "wind_at", None)):
            raise ParameterError(f"field: expected a wind field with wind_at(position_m, t_s), got {field!r}")
        noisy = self.config.az_noise_mps2 > 0.0 or self.config.dw_noise_mps > 0.0
        if noisy and cue_rng is None:
            raise ParameterError(
                "cue_rng: cue noise > 0 needs a Generator (seeding.generator(seed, 'cue_noise'))"
            )
        self._tip_wind = point_wind(field)
        self._noise = CueNoise(cue_rng)

    # -- the Controller seam ---------------------------------------------------------------------------

    def reset(self, state: AircraftState) -> Command:
        self._pending = False
        self._start(state)
        self._decide(state, math.nan)
        return self._command(state)

    def act(self, state: AircraftState) -> Command:
        if self._resync:
            self._start(state)
            self._decide(state, math.nan)
            return self._command(state)
        self._count += 1
        self._sum_up += state.wind_up_mps
        if self._count >= self._decision_steps:
            mean = self._sum_up / self._count
            az = updraft_acceleration_mps2(mean, self._mean_prev, self._interval_s)
            self._mean_prev = mean
            self._count = 0
            self._sum_up = 0.0
            self._decide(state, az)
        else:
            self._updated = False
        self._mu_cmd = bank_toward(self._mu_cmd, self._level * self._step_rad, self._max_step_rad)
        return self._command(state)

    def pause(self) -> None:
        self._pending = False
        self._resync = True

    def log_fields(self) -> dict[str, float]:
        return {
            "reward_mps": self._reward,
            "td_error": self._td_error,
            "updated": float(self._updated),
            "cue_az_mps2": self._az,
            "cue_dw_mps": self._dw,
            "cue_state": float(self._s_prev),
            "bank_level": float(self._level),
            "action": float(self._action),
            "exploratory": float(self._exploratory),
            "mu_cmd_rad": self._mu_cmd,
            "beta_cmd_rad": 0.0,
            "alpha_cmd_rad": self._alpha_cmd,
        }

    # -- the table ----------------------------------------------------------------------------------------

    @property
    def theta(self) -> np.ndarray:
        """A copy of the Q table, shape ``(n_states, 3)``."""
        return self._table.copy()

    @property
    def alpha_policy(self) -> AlphaPolicy:
        return self._alpha_policy

    @property
    def decision_steps(self) -> int:
        return self._decision_steps

    def save_theta(self, path: str | Path) -> None:
        save_table(path, self._table, self.config)

    @property
    def parameters(self) -> tuple[int, float, float, int, float]:
        """``(decision_steps, interval_s, bank_step_rad, bank_half_levels, max_bank_step_rad)``: the
        derived constants the kernels take besides the config."""
        return self._decision_steps, self._interval_s, self._step_rad, self._half, self._max_step_rad

    def load_theta(self, path: str | Path) -> None:
        """Replace the table by a saved one of the same layout; drops the pending update."""
        where = f"warm start {str(path)!r}"
        try:
            document = json.loads(Path(path).read_text())
        except (OSError, json.JSONDecodeError) as error:
            raise ParameterError(f"{where}: cannot read a table file ({error})") from None
        if not isinstance(document, dict) or document.get("format") != TABLE_FORMAT:
            raise ParameterError(f"{where}: not a {TABLE_FORMAT} file")
        if document.get("version") != TABLE_FORMAT_VERSION:
            raise ParameterError(
                f"{where}: version {document.get('version')!r}, expected {TABLE_FORMAT_VERSION}"
            )
        if document.get("layout") != self.config.layout():
            raise ParameterError(f"{where}: layout {document.get('layout')}, expected {self.config.layout()}")
        try:
            table = np.asarray(document.get("table"), dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"{where}: table is not a numeric array") from None
        self._set_table(table, where)
        self._pending = False

    def _set_table(self, table: np.ndarray, where: str = "table") -> None:
        array = np.asarray(table, dtype=float)
        if array.shape != self.config.table_shape:
            raise ParameterError(f"{where}: shape {array.shape}, expected {self.config.table_shape}")
        if not np.all(np.isfinite(array)):
            raise ParameterError(f"{where}: holds NaN or inf")
        self._table = array.copy()

    # -- internals ---------------------------------------------------------------------------------------

    def _start(self, state: AircraftState) -> None:
        """Resume from the aircraft's bank, with fresh interval means."""
        self._resync = False
        self._mu_cmd = state.mu_rad
        self._level = bank_level_of(state.mu_rad, self._step_rad, self._half)
        self._count = 0
        self._sum_up = 0.0
        self._mean_prev = math.nan

    def _tip_difference(self, state: AircraftState) -> float:
        if self._tip_wind is None:
            raise ParameterError(
                "cue_sarsa: no wind field bound for the wing-tip cue "
                "(build_controller(..., field=...) binds it, as sim.build does)"
            )
        xr, yr, zr, xl, yl, zl = wing_tips_m(
            state.x_m, state.y_m, state.z_m, state.chi_rad, state.gamma_rad, state.beta_rad, state.mu_rad,
            self.config.span_m,
        )  # fmt: skip
        right = self._tip_wind(xr, yr, zr, state.t_s)[2]
        left = self._tip_wind(xl, yl, zl, state.t_s)[2]
        return right - left

    def _decide(self, state: AircraftState, az: float) -> None:
        """Read the cues, learn from the interval just ended (if any), choose and apply the next action."""
        config = self.config
        dw = self._tip_difference(state)
        if config.az_noise_mps2 > 0.0:
            az = az + config.az_noise_mps2 * self._noise.normal()
        if config.dw_noise_mps > 0.0:
            dw = dw + config.dw_noise_mps * self._noise.normal()
        reward = math.nan
        if self._pending:
            reward = (state.energy_height_m - self._E_prev_m) / self._interval_s - config.reward_baseline_mps
        s = cue_state(
            az, dw, reward, self._level, config.az_width_mps2, config.az_levels, config.dw_width_mps,
            config.dw_levels, config.climb_width_mps, config.climb_levels, self._half,
        )  # fmt: skip
        q = self._table[s]
        if self._uniform() < config.epsilon:
            action = int(self._uniform() * N_ACTIONS)
            self._exploratory = True
        else:
            q_max = first_max(q, N_ACTIONS)
            count = tie_count(q, N_ACTIONS, q_max)
            if count == 0:
                raise SoarlabError(f"cue_sarsa: non-finite Q-values {q.tolist()} in state {s}")
            action = greedy_action(q, N_ACTIONS, q_max, 0 if count == 1 else int(self._uniform() * count))
            self._exploratory = False
        if self._pending:
            table = self._table
            table[self._s_prev, self._a_prev], delta = sarsa_update(
                table[self._s_prev, self._a_prev],
                reward,
                config.discount,
                table[s, action],
                config.learning_rate,
            )
            self._td_error = delta
            self._updated = True
        else:
            self._td_error = math.nan
            self._updated = False
        self._reward = reward
        self._az = az
        self._dw = dw
        self._action = action
        level = self._level + action - 1
        self._level = self._half if level > self._half else -self._half if level < -self._half else level
        self._s_prev = s
        self._a_prev = action
        self._E_prev_m = state.energy_height_m
        self._pending = True

    def _command(self, state: AircraftState) -> Command:
        self._alpha_cmd = self._alpha_policy.alpha_rad(state)
        return Command(alpha_rad=self._alpha_cmd, beta_rad=0.0, mu_rad=self._mu_cmd)

    def _uniform(self) -> float:
        i = self._u_next
        if i >= len(self._uniforms):
            self._uniforms = self._rng.random(_UNIFORM_BLOCK).tolist()
            i = 0
        self._u_next = i + 1
        return self._uniforms[i]

    def _clear_log(self) -> None:
        self._reward = math.nan
        self._td_error = math.nan
        self._updated = False
        self._az = math.nan
        self._dw = math.nan
        self._action = -1
        self._exploratory = False


def save_table(path: str | Path, table: np.ndarray, config: CueSarsaConfig) -> None:
    """Write a Q table as JSON with the layout it was learned on (floats round-trip exactly)."""
    document = {
        "format": TABLE_FORMAT,
        "version": TABLE_FORMAT_VERSION,
        "layout": config.layout(),
        "shape": list(np.shape(table)),
        "table": np.asarray(table, dtype=float).tolist(),
    }
    from soarlab.runs import atomic_write_bytes

    atomic_write_bytes(Path(path), (json.dumps(document, indent=1) + "\n").encode("utf-8"))


def best_glide_sink_mps(airframe: Any) -> float | None:
    """The still-air sink rate of a wings-level glide at the best-glide CL (positive), from a
    ``BeelerAirframe`` (small-angle steady glide: ``V = sqrt(2 W / (rho S CL))``, sink ``V CD / CL``);
    None for an airframe without the polar."""
    if not all(
        hasattr(airframe, name) for name in ("best_glide_CL", "drag_coefficient", "steady_airspeed_mps")
    ):
        return None
    CL = airframe.best_glide_CL()
    return airframe.steady_airspeed_mps(CL) * airframe.drag_coefficient(CL, 0.0) / CL


def config_with_airframe(params: dict[str, Any], airframe: Any) -> CueSarsaConfig:
    """``CueSarsaConfig(**params)`` with the span and the best-glide baseline from ``airframe`` when not
    given (a JSBSim twin's from the Beeler airframe it copies)."""
    config = CueSarsaConfig(**params)
    polar = beeler_airframe_of(airframe)
    updates: dict[str, float] = {}
    if math.isnan(config.span_m):
        span = getattr(polar, "span_m", None)
        if span is None:
            raise ParameterError("span_m: required for an airframe without a span")
        updates["span_m"] = float(span)
    if math.isnan(config.reward_baseline_mps):
        sink = best_glide_sink_mps(polar)
        if sink is None:
            raise ParameterError("reward_baseline_mps: required for an airframe without a glide polar")
        updates["reward_baseline_mps"] = -sink
    return CueSarsaConfig(**{**asdict(config), **updates}) if updates else config
