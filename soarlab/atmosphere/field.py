"""Many thermals in a circular arena: drift, life cycle, respawn, noise and a uniform ambient wind
(MODELS.md §1-2). ``ThermalField`` implements ``soarlab.aircraft.base.WindField``.

The vertical wind at a point is the blend of the field's thermal model (``atmosphere.registry``) over
the thermals present at ``t``, each with its own strength, depth, drifted centre and life coefficient
``c_k``, plus the ambient 'up' and the noise. Allen's model (the default, the paper's) is the blend of
MODELS.md §1,

    w = we + sum_k c_k w2_k (1 - we / w_peak_k),

and the Gaussian bell is ``-S + sum_k c_k W_k exp(-(r_k / R)^2)`` (``atmosphere.bell``). The paper's
still air ("no thermal but a noisy downdraft") is ``n_thermals=0`` with a negative ambient 'up' and
vertical noise.

Thermals. ``n_thermals`` random slots each hold one thermal at every instant: a thermal is present from
its birth ``t_birth_s`` (latency first, ``c = 0``) to its death ``t_birth + t_off + t_life``, when the
slot's next generation is born. Its centre is ``x0 + vx (t - t_birth)``: ``x0_m``, ``y0_m`` are where
it is born (drawn uniformly over the arena disc). Scripted thermals have fixed parameters, live once and
are not replaced. In Allen's model every present thermal, latent or not, occupies its ``pi r2bar^2``
in the denominator of the environment sink (eq. 21), wherever its centre has drifted.

Determinism. ``wind_at`` is a pure function of ``(position, t)`` and the two SeedSequences given at
construction, whatever order queries come in (RK4 stages, plots at arbitrary times):

- Generation ``g`` of slot ``i`` draws its parameters from its own generator, seeded by
  ``SeedSequence(thermal_seed.entropy, spawn_key=(*thermal_seed.spawn_key, i, g))``; its birth time is
  the death time of generation ``g - 1``. The chain of generations is extended lazily to the latest time
  asked and cached, which changes no value: each generation depends only on its own key and its birth.
- The noise is piecewise constant over ``noise_dt_s``. Interval ``k = floor(t / noise_dt_s + 1e-6)``
  (the 1e-6 makes ``t = k * noise_dt_s`` land in interval ``k`` despite rounding) reads row
  ``k mod 4096`` of block ``k // 4096``, a standard-normal (4096, 3) array drawn from
  ``SeedSequence(noise_seed.entropy, spawn_key=(*noise_seed.spawn_key, k // 4096))`` and cached. The
  noise is the same at every position at one instant (the aircraft is a point).
- The set of present thermals only changes at births and deaths, so it is cached, with the time window
  over which it holds and its thermals as lanes (``atmosphere.lanes``). A point, or many, is one
  compiled call, ``window_vertical``: the same lane kernels and model blend as the compiled engine, so
  one point, many points and the engine agree to the bit.

Time starts at 0: ``t_s < 0`` is an error.

Stationary start. Each slot's generation 0 is the thermal a stationary renewal process would show at
``t = 0``: its parameters are drawn with probability proportional to its cycle length
``L = t_off + t_life`` (length-biased, by rejection against the longest possible cycle) and its age at
``t = 0`` is uniform in ``[0, L)``, so its birth lies in the past. The phase of life of each slot, and
the fraction of slots in latency, then has the same distribution at ``t = 0`` as at any later time.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from soarlab.atmosphere.allen import max_mean_radius_m
from soarlab.atmosphere.lanes import (
    A_LIFE,
    DRAWN,
    LANE_COLUMNS,
    N_ACTING,
    T_DEATH,
    lane_row,
    lane_rows,
    life_all,
    refresh_lanes,
)
from soarlab.atmosphere.registry import ThermalModel, thermal_model, vertical_lanes
from soarlab.errors import ParameterError, check_finite, check_non_negative, check_positive, check_range
from soarlab.numerics import kernel
from soarlab.numerics.pcg64 import entropy_words, seeded_state, uniform
from soarlab.seeding import seed_sequence

if TYPE_CHECKING:
    from soarlab.scenario.schema import AtmosphereConfig

PAPER_ARENA_RADIUS_M: Final = 550.0
"""The paper's arena is 1100 m wide (MODELS.md §2)."""
NOISE_BLOCK: Final = 4096
_WINDOW_CACHE: Final = 4
_INTERVAL_EPS: Final = 1e-6


@dataclass(frozen=True, kw_only=True, slots=True)
class Thermal:
    """One thermal of MODELS.md §2: born at ``t_birth_s`` at ``(x0_m, y0_m)``, drifting at
    ``(vx_mps, vy_mps)`` (x north, y east), latent for ``t_off_s``, then alive for ``t_life_s`` with
    life shape ``xi`` in (0, 1], and Allen's ``w_star_mps``, ``zi_m`` throughout."""

    x0_m: float
    y0_m: float
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    w_star_mps: float = 2.56
    zi_m: float = 1401.0
    t_birth_s: float = 0.0
    t_off_s: float = 0.0
    t_life_s: float = 600.0
    xi: float = 0.5

    def __post_init__(self) -> None:
        checks = {
            "x0_m": check_finite,
            "y0_m": check_finite,
            "vx_mps": check_finite,
            "vy_mps": check_finite,
            "t_birth_s": check_finite,
            "w_star_mps": check_positive,
            "zi_m": check_positive,
            "t_off_s": check_non_negative,
            "t_life_s": check_positive,
        }
        for name, check in checks.items():
            object.__setattr__(self, name, check(f"thermal.{name}", getattr(self, name)))
        object.__setattr__(self, "xi", check_range("thermal.xi", self.xi, 0.0, 1.0, low_open=True))

    @property
    def t_start_s(self) -> float:
        """End of latency: the thermal starts to grow."""
        return self.t_birth_s + self.t_off_s

    @property
    def t_death_s(self) -> float:
        return self.t_birth_s + self.t_off_s + self.t_life_s

    def centre_m(self, t_s: float) -> tuple[float, float]:
        """The drifted centre ``(x, y)`` at ``t_s`` (MODELS.md §2, time counted from birth)."""
        age = t_s - self.t_birth_s
        return self.x0_m + self.vx_mps * age, self.y0_m + self.vy_mps * age


@dataclass(frozen=True, kw_only=True)
class ThermalRanges:
    """``(low, high)`` ranges a random thermal's parameters are drawn from, uniformly. The defaults
    match the scenario schema's; they are soarlab's choice around Allen's check case, not the paper's."""

    w_star_mps: tuple[float, float] = (2.56, 2.56)
    zi_m: tuple[float, float] = (1401.0, 1401.0)
    vx_mps: tuple[float, float] = (0.0, 0.0)
    vy_mps: tuple[float, float] = (0.0, 0.0)
    t_off_s: tuple[float, float] = (0.0, 30.0)
    t_life_s: tuple[float, float] = (300.0, 600.0)
    xi: tuple[float, float] = (0.2, 0.8)

    def __post_init__(self) -> None:
        for f in fields(self):
            pair = getattr(self, f.name)
            if isinstance(pair, str) or not isinstance(pair, Sequence) or len(pair) != 2:
                raise ParameterError(f"ranges.{f.name}: expected a (low, high) pair, got {pair!r}")
            low, high = (self._check_end(f"ranges.{f.name}", value) for value in pair)
            if low > high:
                raise ParameterError(f"ranges.{f.name}: expected low <= high, got ({low!r}, {high!r})")
            object.__setattr__(self, f.name, (low, high))

    @staticmethod
    def _check_end(name: str, value: object) -> float:
        field_name = name.removeprefix("ranges.")
        if field_name in ("w_star_mps", "zi_m", "t_life_s"):
            return check_positive(name, value)
        if field_name == "t_off_s":
            return check_non_negative(name, value)
        if field_name == "xi":
            return check_range(name, value, 0.0, 1.0, low_open=True)
        return check_finite(name, value)


@dataclass(frozen=True)
class ThermalSnapshot:
    """The thermals present at ``t_s`` (latent ones included, with ``c = 0``), one array entry each.

    ``thermal_id`` is unique over the field's history: scripted thermal ``j`` is ``j``; generation ``g``
    of random slot ``i`` is ``n_scripted + g * n_thermals + i``. ``slot`` is -1 for scripted thermals.
    ``r2_m`` is the outer radius (eq. 12, with the floor) at the height asked, 0 above the thermal's
    ceiling, NaN when no height was given.
    """

    t_s: float
    thermal_id: NDArray[np.int64]
    slot: NDArray[np.int64]
    x_m: NDArray[np.float64]
    y_m: NDArray[np.float64]
    w_star_mps: NDArray[np.float64]
    zi_m: NDArray[np.float64]
    c: NDArray[np.float64]
    r2_m: NDArray[np.float64]
    thermals: tuple[Thermal, ...]

    def __len__(self) -> int:
        return len(self.thermals)


class _Window:
    """The thermals present over ``[t_lo, t_hi)`` as lanes (``soarlab.atmosphere.lanes``), one
    generation each, and their constants as arrays for batch queries (see module docstring)."""

    __slots__ = ("gen", "ids", "inv_zi", "lanes", "n", "slots", "t_hi", "t_lo", "thermals", "vx", "vy",
                 "w_star", "xa", "ya", "zi")  # fmt: skip

    def __init__(self, t_lo: float, t_hi: float, thermals: list[Thermal], ids: list[int], slots: list[int]):
        self.t_lo, self.t_hi = t_lo, t_hi
        self.thermals = tuple(thermals)
        self.n = len(thermals)
        self.ids = np.array(ids, dtype=np.int64)
        self.slots = np.array(slots, dtype=np.int64)
        rows = lane_rows(thermals)
        self.lanes = np.ascontiguousarray(rows.reshape(self.n, 1, rows.shape[1]))
        self.gen = np.zeros(self.n, dtype=np.int64)
        self.xa, self.ya, self.vx, self.vy, self.w_star, self.zi, self.inv_zi = (
            rows[:, k].copy() for k in range(7)
        )

    def life(self, t: float) -> NDArray[np.float64]:
        """Each thermal's life coefficient at ``t``, by the lane kernels the blend uses."""
        acting = np.empty((N_ACTING, self.n))
        refresh_lanes(self.lanes, self.gen, t, acting)
        life_all(self.lanes, self.gen, t, acting)
        return acting[A_LIFE].copy()


class ThermalField:
    """N random thermal slots plus scripted thermals in a disc arena, queried as a wind field.

    See the module docstring for the model, the determinism design and the stationary start. Noise std
    is per component: ``noise_std_horizontal_mps`` for north and east, ``noise_std_vertical_mps`` for up.
    ``ambient_wind_mps`` is a uniform (north, east, up) wind added everywhere.
    """

    def __init__(
        self,
        n_thermals: int = 0,
        *,
        thermal_seed: np.random.SeedSequence,
        noise_seed: np.random.SeedSequence,
        ranges: ThermalRanges | None = None,
        scripted: Sequence[Thermal] = (),
        arena_radius_m: float = PAPER_ARENA_RADIUS_M,
        noise_std_horizontal_mps: float = 0.0,
        noise_std_vertical_mps: float = 0.0,
        noise_dt_s: float = 0.001,
        ambient_wind_mps: Sequence[float] = (0.0, 0.0, 0.0),
        model: str = "allen",
        model_options: dict[str, Any] | None = None,
    ) -> None:
        if isinstance(n_thermals, bool) or not isinstance(n_thermals, int | np.integer) or n_thermals < 0:
            raise ParameterError(f"n_thermals: expected an integer >= 0, got {n_thermals!r}")
        for name, seed in (("thermal_seed", thermal_seed), ("noise_seed", noise_seed)):
            if not isinstance(seed, np.random.SeedSequence):
                raise ParameterError(f"{name}: expected a numpy.random.SeedSequence, got {seed!r}")
        self.n_thermals = int(n_thermals)
        self.ranges = ThermalRanges() if ranges is None else ranges
        if not isinstance(self.ranges, ThermalRanges):
            raise ParameterError(f"ranges: expected a ThermalRanges, got {ranges!r}")
        self.scripted = tuple(scripted)
        for j, thermal in enumerate(self.scripted):
            if not isinstance(thermal, Thermal):
                raise ParameterError(f"scripted[{j}]: expected a Thermal, got {thermal!r}")
        self.arena_radius_m = check_positive("arena_radius_m", arena_radius_m)
        self.area_m2 = math.pi * self.arena_radius_m**2
        horizontal = check_non_negative("noise_std_horizontal_mps", noise_std_horizontal_mps)
        vertical = check_non_negative("noise_std_vertical_mps", noise_std_vertical_mps)
        self._noise_std = np.array([horizontal, horizontal, vertical])
        self.noise_dt_s = check_positive("noise_dt_s", noise_dt_s)
        if len(ambient_wind_mps) != 3:
            raise ParameterError(f"ambient_wind_mps: expected (north, east, up), got {ambient_wind_mps!r}")
        self.ambient_wind_mps = tuple(
            check_finite(f"ambient_wind_mps[{i}]", value) for i, value in enumerate(ambient_wind_mps)
        )
        self._ambient = np.array(self.ambient_wind_mps)
        self.model: ThermalModel = thermal_model(model)
        self.model_options = self.model.build_options(dict(model_options or {}))
        self.model_option_values = self.model.option_values(self.model_options)
        if self.model.mass_balance:
            self._check_fits_in_arena()

        self._thermal_seed = thermal_seed
        self._thermal_entropy = entropy_words(thermal_seed, name="thermal_seed")
        self._range_table = np.array([getattr(self.ranges, name) for name in RANGE_NAMES], dtype=float)
        self._noise_seed = noise_seed
        self._has_noise = bool(np.any(self._noise_std > 0.0))
        self._inv_noise_dt = 1.0 / self.noise_dt_s
        self._noise_blocks: dict[int, NDArray[np.float64]] = {}
        # Each slot's chain of generations, drawn when first asked for (the compiled engine asks
        # ``slot_lanes`` instead and never needs them).
        self._chains: list[list[Thermal]] = [[] for _ in range(self.n_thermals)]
        self._deaths: list[list[float]] = [[] for _ in range(self.n_thermals)]
        self._windows: list[_Window] = []

    # --- construction helpers --------------------------------------------------------------------------

    @classmethod
    def from_seed(cls, seed: int, n_thermals: int = 0, **options: Any) -> ThermalField:
        """The field of scenario seed ``seed``: its "thermals" and "noise" streams (soarlab.seeding)."""
        return cls(
            n_thermals,
            thermal_seed=seed_sequence(seed, "thermals"),
            noise_seed=seed_sequence(seed, "noise"),
            **options,
        )

    @classmethod
    def from_config(
        cls,
        config: AtmosphereConfig,
        *,
        arena_radius_m: float,
        thermal_seed: np.random.SeedSequence,
        noise_seed: np.random.SeedSequence,
    ) -> ThermalField:
        """The field of a validated scenario's ``atmosphere`` section (soarlab.scenario.schema)."""
        thermals = config.thermals
        ranges = ThermalRanges(
            **{f.name: tuple(getattr(thermals.ranges, f.name)) for f in fields(ThermalRanges)}
        )
        scripted = tuple(
            Thermal(
                x0_m=s.x_m,
                y0_m=s.y_m,
                vx_mps=s.vx_mps,
                vy_mps=s.vy_mps,
                w_star_mps=s.w_star_mps,
                zi_m=s.zi_m,
                t_birth_s=s.t_birth_s,
                t_off_s=s.t_off_s,
                t_life_s=s.t_life_s,
                xi=s.xi,
            )
            for s in thermals.scripted
        )
        wind = config.wind_mps
        model = config.model
        return cls(
            thermals.count,
            thermal_seed=thermal_seed,
            noise_seed=noise_seed,
            ranges=ranges,
            scripted=scripted,
            arena_radius_m=arena_radius_m,
            noise_std_horizontal_mps=config.noise.horizontal_std_mps,
            noise_std_vertical_mps=config.noise.vertical_std_mps,
            noise_dt_s=config.noise.dt_s,
            ambient_wind_mps=(wind.north_mps, wind.east_mps, wind.up_mps),
            model=model.type,
            model_options=model.options,
        )

    def _check_fits_in_arena(self) -> None:
        """Allen's sink denominator ``A - sum pi r2bar^2`` must stay positive at every height and time.

        ``r2bar`` is largest at ``h = 0.9`` (see ``max_mean_radius_m``), so the worst case is every
        random slot at the top of ``ranges.zi_m`` plus the most scripted thermals present at once.
        """
        per_slot = math.pi * float(max_mean_radius_m(self.ranges.zi_m[1])) ** 2
        scripted_area = [math.pi * float(max_mean_radius_m(th.zi_m)) ** 2 for th in self.scripted]
        worst_scripted = 0.0
        for th in self.scripted:
            at_birth = sum(
                area
                for other, area in zip(self.scripted, scripted_area, strict=True)
                if other.t_birth_s <= th.t_birth_s < other.t_death_s
            )
            worst_scripted = max(worst_scripted, at_birth)
        covered = self.n_thermals * per_slot + worst_scripted
        if covered >= self.area_m2:
            raise ParameterError(
                f"n_thermals: {self.n_thermals} random thermals (zi_m up to {self.ranges.zi_m[1]:g}, "
                f"pi r2bar^2 up to {per_slot:.0f} m^2 each at 0.9 zi) plus {worst_scripted:.0f} m^2 of "
                f"scripted thermals cover {covered:.0f} m^2, which reaches the arena area "
                f"A = pi {self.arena_radius_m:g}^2 = {self.area_m2:.0f} m^2; expected less than A "
                "(use fewer thermals, a lower zi_m or a larger arena)"
            )

    def _draw(self, slot: int, generation: int, t_birth_s: float) -> Thermal:
        """Generation ``generation`` of ``slot``, from its own seed (``draw_generation``)."""
        drawn = np.empty(len(DRAWN))
        draw_generation(
            self._thermal_entropy, slot, generation, t_birth_s, self._range_table, self.arena_radius_m, drawn
        )
        return Thermal(**dict(zip(DRAWN, drawn.tolist(), strict=True)))

    def slot_lanes(self, t_end_s: float, thermal_entropy: NDArray | None = None) -> NDArray[np.float64]:
        """Every generation of every random slot born by ``t_end_s``, as lanes: an array (slots,
        generations + 1, ``lanes.LANE_COLUMNS``), ``+inf`` after a slot's last generation (never born,
        it ends the lane for ``lanes.refresh_lanes``). Drawn in compiled code, without ``Thermal``
        objects: the same numbers as the field's own chains (``draw_generation``). With
        ``thermal_entropy``, another thermal seed's entropy words (``seeding.entropy_words``), the
        slots of the same field drawn from that seed instead of its own."""
        entropy = (
            self._thermal_entropy
            if thermal_entropy is None
            else _checked_words("thermal_entropy", thermal_entropy)
        )
        capacity = 8
        while True:
            table = np.full((self.n_thermals, capacity, len(LANE_COLUMNS)), np.inf)
            generations = draw_slot_lanes(
                entropy, self.n_thermals, float(t_end_s), self._range_table, self.arena_radius_m, table
            )
            if generations >= 0:
                return table[:, : generations + 1]
            capacity *= 2

    # --- the present thermals ----------------------------------------------------------------------------

    def _generation_at(self, slot: int, t: float) -> tuple[int, Thermal]:
        chain, deaths = self._chains[slot], self._deaths[slot]
        if not chain:
            chain.append(self._draw(slot, 0, 0.0))
            deaths.append(chain[0].t_death_s)
        while deaths[-1] <= t:
            newborn = self._draw(slot, len(chain), deaths[-1])
            chain.append(newborn)
            deaths.append(newborn.t_death_s)
        generation = bisect.bisect_right(deaths, t)
        return generation, chain[generation]

    def _window_at(self, t: float) -> _Window:
        for window in self._windows:
            if window.t_lo <= t < window.t_hi:
                return window
        t_lo, t_hi = -math.inf, math.inf
        present: list[Thermal] = []
        ids: list[int] = []
        slots: list[int] = []
        for j, thermal in enumerate(self.scripted):
            if t < thermal.t_birth_s:
                t_hi = min(t_hi, thermal.t_birth_s)
            elif t >= thermal.t_death_s:
                t_lo = max(t_lo, thermal.t_death_s)
            else:
                present.append(thermal)
                ids.append(j)
                slots.append(-1)
                t_lo, t_hi = max(t_lo, thermal.t_birth_s), min(t_hi, thermal.t_death_s)
        for i in range(self.n_thermals):
            generation, thermal = self._generation_at(i, t)
            present.append(thermal)
            ids.append(len(self.scripted) + generation * self.n_thermals + i)
            slots.append(i)
            t_lo, t_hi = max(t_lo, thermal.t_birth_s), min(t_hi, thermal.t_death_s)
        window = _Window(t_lo, t_hi, present, ids, slots)
        self._windows = [window, *self._windows[: _WINDOW_CACHE - 1]]
        return window

    def thermals_at(self, t_s: float, z_m: float | None = None) -> ThermalSnapshot:
        """The thermals present at ``t_s`` with their drifted centres and life coefficients."""
        t = _check_time(t_s)
        window = self._window_at(t)
        if z_m is None:
            r2 = np.full(window.n, np.nan)
        else:
            r2 = self.model.outer_radius_m(window.zi, check_finite("z_m", z_m), self.model_options)
        return ThermalSnapshot(
            t_s=t,
            thermal_id=window.ids.copy(),
            slot=window.slots.copy(),
            x_m=window.xa + window.vx * t,
            y_m=window.ya + window.vy * t,
            w_star_mps=window.w_star.copy(),
            zi_m=window.zi.copy(),
            c=window.life(t),
            r2_m=r2,
            thermals=window.thermals,
        )

    def thermal_records(self, t_s: float, z_m: float | None = None) -> list[tuple[float, ...]]:
        """Log rows ``(t_s, thermal_id, x_m, y_m, w_star_mps, zi_m, c, r2_m)`` of :meth:`thermals_at`."""
        snap = self.thermals_at(t_s, z_m)
        return [
            (
                snap.t_s,
                float(snap.thermal_id[k]),
                *(float(a[k]) for a in (snap.x_m, snap.y_m, snap.w_star_mps, snap.zi_m, snap.c, snap.r2_m)),
            )
            for k in range(len(snap))
        ]

    # --- queries -----------------------------------------------------------------------------------------

    def wind_at(self, position_m: ArrayLike, t_s: float, *, noise: bool = True) -> NDArray[np.float64]:
        """The wind (north, east, up) in m/s at earth-frame positions of shape (..., 3) (x north, y east,
        z up): ambient wind, thermals with the environment sink, and (if ``noise``) the noise."""
        t = _check_time(t_s)
        points = _points(position_m)
        base = self._ambient + self.noise_mps(t) if noise and self._has_noise else self._ambient
        if points.shape == (3,):
            x, y, z = points.tolist()
            return np.array(self._wind_at_point(x, y, z, t, base))
        flat = points.reshape(-1, 3)
        wind = np.empty_like(flat)
        wind[:] = base
        wind[:, 2] += self._vertical(flat, t)
        return wind.reshape(points.shape)

    def wind_at_point(self, x_m: float, y_m: float, z_m: float, t_s: float) -> tuple[float, float, float]:
        """:meth:`wind_at` at one point, in plain floats (what a backend asks at every step)."""
        t = _check_time(t_s)
        base = self._ambient + self.noise_mps(t) if self._has_noise else self._ambient
        return self._wind_at_point(float(x_m), float(y_m), float(z_m), t, base)

    def _wind_at_point(
        self, x: float, y: float, z: float, t: float, base: NDArray[np.float64]
    ) -> tuple[float, float, float]:
        north, east, up = base.tolist()
        window = self._window_at(t)
        if window.n:
            up += self._point_vertical(window, x, y, z, t)
        return north, east, up

    def updraft_at(self, position_m: ArrayLike, t_s: float, *, noise: bool = True) -> NDArray[np.float64]:
        """The 'up' component of :meth:`wind_at`, shape ``position_m.shape[:-1]``."""
        t = _check_time(t_s)
        points = _points(position_m)
        up = self._vertical(points.reshape(-1, 3), t) + self._ambient[2]
        if noise and self._has_noise:
            up += self.noise_mps(t)[2]
        return up.reshape(points.shape[:-1])

    def environment_sink_mps(self, z_m: ArrayLike, t_s: float) -> NDArray[np.float64]:
        """The environment sink ``we`` (eq. 21) of the thermals present at ``t_s``, at heights ``z_m``
        (any shape); it is the same everywhere in the arena at one height."""
        t = _check_time(t_s)
        z = np.asarray(z_m, dtype=float)
        window = self._window_at(t)
        if window.n == 0:
            return np.zeros(z.shape)
        h = np.ascontiguousarray(np.maximum(z.reshape(-1, 1) * window.inv_zi, 0.0))
        sink = self.model.environment_sink_mps(
            h, window.w_star, window.zi, window.life(t), self.area_m2, self.model_options
        )
        return sink.reshape(z.shape)

    def noise_mps(self, t_s: float) -> NDArray[np.float64]:
        """The noise (north, east, up) added at ``t_s`` (constant over each ``noise_dt_s`` interval)."""
        k = math.floor(_check_time(t_s) * self._inv_noise_dt + _INTERVAL_EPS)
        block, row = divmod(k, NOISE_BLOCK)
        values = self._noise_blocks.get(block)
        if values is None:
            values = self.noise_block(block).upto(NOISE_BLOCK)
            if len(self._noise_blocks) >= _WINDOW_CACHE:
                self._noise_blocks.pop(next(iter(self._noise_blocks)))
            self._noise_blocks[block] = values
        return values[row]

    def noise_block(self, block: int, noise_seed: np.random.SeedSequence | None = None) -> NoiseBlock:
        """Noise intervals ``block * NOISE_BLOCK ..`` as rows (north, east, up), drawn as far as asked
        (``NoiseBlock``). With ``noise_seed``, the same field's noise drawn from that seed instead of
        its own."""
        return NoiseBlock(self._noise_seed if noise_seed is None else noise_seed, block, self._noise_std)

    def _vertical(self, points: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        """Thermals and sink, the model's blend, at points of shape (M, 3)."""
        window = self._window_at(t)
        if window.n == 0:
            return np.zeros(len(points))
        out = np.empty(len(points))
        window_vertical_many(
            window.lanes, window.gen, np.ascontiguousarray(points), t, self.area_m2, self.model.code,
            self.model_option_values, out,
        )  # fmt: skip
        return out

    def _point_vertical(self, window: _Window, x: float, y: float, z: float, t: float) -> float:
        """:meth:`_vertical` at one point (the loop's case), by the kernel ``window_vertical``."""
        return window_vertical(
            window.lanes, window.gen, x, y, z, t, self.area_m2, self.model.code, self.model_option_values
        )


def _checked_words(name: str, words: object) -> NDArray[np.uint64]:
    """``words`` if it is a seed's entropy words (``seeding.entropy_words``: 1-D, uint64, each below
    2^32), else a ParameterError naming ``name``."""
    if not (isinstance(words, np.ndarray) and words.dtype == np.uint64 and words.ndim == 1 and len(words)):
        raise ParameterError(
            f"{name}: expected a seed's entropy words (seeding.entropy_words: 1-D uint64), got {words!r:.80}"
        )
    if np.any(words >= np.uint64(2**32)):
        raise ParameterError(f"{name}: expected 32-bit words (each below 2^32), got {words!r:.80}")
    return words


class NoiseBlock:
    """Noise block ``block`` of a field whose noise seed is ``noise_seed``, drawn as far as asked:
    ``NOISE_BLOCK`` rows of standard normals (north, east, up) times the per-component ``std_mps``, from
    the generator of ``SeedSequence(noise_seed.entropy, spawn_key=(*noise_seed.spawn_key, block))``
    (module docstring). numpy's ``standard_normal`` fills its output in order, so the first rows of a
    block are the same whether the block is drawn whole or a piece at a time: a short flight draws only
    the rows it reaches."""

    __slots__ = ("_rng", "_std", "drawn", "values")

    def __init__(self, noise_seed: np.random.SeedSequence, block: int, std_mps: NDArray) -> None:
        sequence = np.random.SeedSequence(
            noise_seed.entropy, spawn_key=(*noise_seed.spawn_key, block), pool_size=noise_seed.pool_size
        )
        self._rng = np.random.Generator(np.random.PCG64(sequence))
        self._std = std_mps
        self.values = np.empty((NOISE_BLOCK, 3))
        self.drawn = 0

    def upto(self, rows: int) -> NDArray[np.float64]:
        """The block's array, its first ``rows`` rows drawn (the rest may not be yet)."""
        if rows > self.drawn:
            piece = self._rng.standard_normal((rows - self.drawn, 3))
            piece *= self._std
            self.values[self.drawn : rows] = piece
            self.drawn = rows
        return self.values


RANGE_NAMES: Final = DRAWN[2:-1]
"""``ThermalRanges``' fields in the order a generation draws them (the rows of a range table): the
drawn parameters between the birth place and the birth time."""


@kernel(inline=True)
def _draw_parameters(state: NDArray, ranges: NDArray, arena_radius_m: float, drawn: NDArray) -> None:
    """One set of parameters into ``drawn[:9]`` (``lanes.DRAWN`` order): the birth place uniform over
    the arena disc (radius ``R sqrt(u)``, angle ``2 pi u``), then each of ``RANGE_NAMES`` uniform in its
    range, in that order."""
    radius = arena_radius_m * math.sqrt(uniform(state, 0.0, 1.0))
    angle = 2.0 * math.pi * uniform(state, 0.0, 1.0)
    drawn[0] = radius * math.cos(angle)
    drawn[1] = radius * math.sin(angle)
    for k in range(ranges.shape[0]):
        drawn[2 + k] = uniform(state, ranges[k, 0], ranges[k, 1])


@kernel
def draw_generation(
    entropy: NDArray, slot: int, generation: int, t_birth_s: float, ranges: NDArray, arena_radius_m: float,
    drawn: NDArray,
) -> None:  # fmt: skip
    """Generation ``generation`` of random slot ``slot`` into ``drawn`` (``lanes.DRAWN``), from the
    generator of ``SeedSequence(thermal_seed.entropy, spawn_key=(*thermal_seed.spawn_key, slot,
    generation))`` (``numerics.pcg64``; ``entropy`` holds the thermal seed's words).

    A later generation is born at ``t_birth_s`` (its predecessor's death). Generation 0 is the stationary
    start (module docstring): parameters drawn until ``u L_max < L`` accepts their cycle ``L = t_off +
    t_life`` (``L_max`` the longest the ranges allow), then born ``u L`` before ``t = 0``."""
    n = entropy.shape[0]
    key = np.empty(n + 2, dtype=np.uint64)
    key[:n] = entropy
    key[n] = np.uint64(slot)
    key[n + 1] = np.uint64(generation)
    state = np.empty(8, dtype=np.uint64)
    seeded_state(key, n + 2, state)
    if generation > 0:
        _draw_parameters(state, ranges, arena_radius_m, drawn)
        drawn[9] = t_birth_s
        return
    longest = ranges[4, 1] + ranges[5, 1]
    while True:
        _draw_parameters(state, ranges, arena_radius_m, drawn)
        cycle = drawn[6] + drawn[7]
        if uniform(state, 0.0, 1.0) * longest < cycle:
            drawn[9] = -uniform(state, 0.0, 1.0) * cycle
            return


@kernel
def draw_slot_lanes(
    entropy: NDArray, n_slots: int, t_end_s: float, ranges: NDArray, arena_radius_m: float, table: NDArray
) -> int:
    """``ThermalField.slot_lanes`` into ``table`` (slots x capacity x ``LANE_COLUMNS``, filled with
    ``+inf``): each slot's generation 0, then the next one while the last one dies by ``t_end_s``.
    Returns the most generations of a slot, or -1 when one does not fit (a lane keeps its last row
    ``+inf``)."""
    drawn = np.empty(10)
    most = 0
    for slot in range(n_slots):
        generation = 0
        t_birth = 0.0
        while True:
            if generation >= table.shape[1] - 1:
                return -1
            draw_generation(entropy, slot, generation, t_birth, ranges, arena_radius_m, drawn)
            lane_row(drawn, table[slot, generation])
            t_birth = table[slot, generation, T_DEATH]
            generation += 1
            if not t_birth <= t_end_s:
                break
        most = max(most, generation)
    return most


@kernel
def window_vertical(
    lanes: NDArray, gen: NDArray, x: float, y: float, z: float, t: float, area_m2: float, model: int,
    options: NDArray,
) -> float:  # fmt: skip
    """The vertical wind of thermal model ``model`` at one point over a window's thermals, ``lanes`` of
    one generation each: the lanes' state at ``t`` (``lanes.refresh_lanes``, ``lanes.life_all``), then
    the model's blend (``registry.vertical_lanes``), as the compiled engine does it."""
    n = lanes.shape[0]
    acting = np.empty((N_ACTING, n))
    refresh_lanes(lanes, gen, t, acting)
    life_all(lanes, gen, t, acting)
    return vertical_lanes(model, acting, n, x, y, z, area_m2, options)


@kernel
def window_vertical_many(
    lanes: NDArray, gen: NDArray, points: NDArray, t: float, area_m2: float, model: int, options: NDArray,
    out: NDArray,
) -> None:  # fmt: skip
    """``window_vertical`` at each row ``(x, y, z)`` of ``points``, into ``out``."""
    for i in range(points.shape[0]):
        out[i] = window_vertical(
            lanes, gen, points[i, 0], points[i, 1], points[i, 2], t, area_m2, model, options
        )


def _check_time(t_s: float) -> float:
    t = float(t_s)
    if not 0.0 <= t < math.inf:
        raise ParameterError(f"t_s: expected a finite time >= 0 s (the field starts at 0), got {t_s!r}")
    return t


def _points(position_m: ArrayLike) -> NDArray[np.float64]:
    points = np.asarray(position_m, dtype=float)
    if points.ndim == 0 or points.shape[-1] != 3:
        raise ParameterError(
            f"position_m: expected shape (..., 3) (north, east, up), got shape {points.shape}"
        )
    return points
