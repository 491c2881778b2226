"""The JSBSim 6-DOF backend behind ``soarlab.aircraft.base.Aircraft``.

This is the only module that knows JSBSim's property names, feet and knots (conversions come from
``soarlab.units``). Each airframe is a folder ``aircraft/<name>/`` holding ``soarlab.yaml`` (the
inner-loop gains and flight limits) and, for models of this repository, ``<name>.xml``; a
``source: bundled`` airframe flies the model of that name shipped with JSBSim.

Frames. Local x is north and y east, from JSBSim's signed ``position/from-start-neu-*`` offsets plus
the initial (x, y); z is the height above the ground (JSBSim's terrain at sea level, so z = 0 is
ground contact and ISA's height is z). The start point sits at ``latitude_deg`` (default 45, where
JSBSim's gravity less the centrifugal term is within 0.05 % of the point mass's 9.81 m/s^2). The
density is the point mass's: constant (1.225 kg/m^3 unless ``rho_kgpm3``) or ISA (``isa=True``).

Angles. ``AircraftState.alpha_rad``, ``beta_rad``, ``mu_rad`` are, as in the point mass and
``base.py``, the airframe's orientation relative to the *inertial* velocity (computed from JSBSim's
Euler angles and ground velocity). The inner loops instead track the command with the *air-relative*
angles JSBSim's aerodynamics sees (``aero/alpha-rad``, ``aero/beta-rad`` and the bank about the
air-relative velocity): that is what a real autopilot measures. So that one Command means the same
on both backends, it is shifted by the measured difference between the two sets of angles (zero in
still air, so the steady polar is the point mass's); ``command_frame="air"`` skips the shift and
the loops then hold air-relative angles, as a statically stable airframe does. The state's
``alpha_air_rad``/``beta_air_rad`` and ``log_fields()`` give the air-relative angles and the
tracking errors (shifted command minus air-relative angle).

Wind. Before every JSBSim step the field's wind at the aircraft's position and time is written to
``atmosphere/wind-{north,east,down}-fps`` (an updraft is a negative wind-down).

Speed. A JSBSim step costs about 4 us, and the full step (wind, loops, state) is to keep half the
bare ``run()`` rate. So the arithmetic around the call is compiled (``kernels``: the
loops and the read-out, tested bit for bit against readable oracles), the
properties are read through cached nodes, and the state is a NamedTuple built in one go; what is left
in Python is the property reads and writes and the wind query. ``python -m
soarlab.aircraft.jsbsim.twin_check --speed`` measures it.

Flight end: z <= 0 or a contact point touching (GROUND_CONTACT), air-relative alpha outside the
airframe's range (STALL), |mu| above 80 deg or |gamma| above 89 deg (LOSS_OF_CONTROL), airspeed below
1 m/s (ZERO_SPEED), any non-finite value (NON_FINITE). Further steps then raise.
"""

from __future__ import annotations

import importlib
import math
import re
import xml.etree.ElementTree as ElementTree
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np
import yaml

from soarlab._numba import entry_point
from soarlab.aircraft.airframes import get_airframe
from soarlab.aircraft.autopilot import InnerLoopParams, LoopGains
from soarlab.aircraft.base import (
    AircraftState,
    Command,
    FlightStatus,
    InitialState,
    WindField,
    point_wind,
)
from soarlab.aircraft.jsbsim.kernels import (
    AIR,
    COMMAND,
    GAMMA_LIMIT_RAD,
    INTEGRAL,
    KEEP,
    MIN_AIRSPEED_MPS,
    MU_LIMIT_RAD,
    SET,
    SHIFT,
    STATUS_NAMES,
    SURFACES,
    TARGET,
    loop_surfaces,
    new_work,
    read_out,
    sense,
)
from soarlab.control.cues import gradient_roll_rate_radps, wing_tips_m
from soarlab.errors import BackendError, ParameterError, check_finite, check_positive, check_range
from soarlab.numerics import distance_m
from soarlab.units import (
    FT_PER_M,
    M_PER_FT,
    RAD_PER_DEG,
    RHO_KGPM3_PER_SLUG_FT3,
    RHO_SEA_LEVEL_KGPM3,
)

REPO_AIRCRAFT_DIR = Path(__file__).resolve().parents[3] / "aircraft"
PARAMETER_FILE = "soarlab.yaml"

_FLYING = FlightStatus.FLYING
_STATUSES = tuple(FlightStatus[name] for name in STATUS_NAMES)
"""FlightStatus by ``kernels`` status code."""
"""The hot path compares with this: looking a member up on its Enum class costs about 0.2 us in Python
3.11 (three times a step, 3 % of it)."""
_new_tuple = tuple.__new__
"""Builds the AircraftState from a complete tuple of its fields without NamedTuple's Python-level
``__new__`` (a quarter of the state's cost)."""
CONTACT_CHECK_M = 30.0
"""Below this height (larger than any airframe) JSBSim's ground reactions run and the contact points'
weight-on-wheels flags are read; above it they cannot touch and the model is switched off (it costs
about a quarter of a JSBSim step)."""
GROUND_REACTIONS = "simulation/models/FGGroundReactions/enabled"
UNUSED_MODELS = {
    "FGInput": None,
    "FGOutput": None,
    "FGPropulsion": "propulsion/engine",
    "FGExternalReactions": "external_reactions/",
    "FGBuoyantForces": "buoyant_forces/",
}
"""JSBSim models switched off: always (soarlab does no JSBSim I/O), or when no property of the model
starts with the given prefix (no engine, no external force, no gas cell)."""
CONTACT_WOW = re.compile(r"^(gear|contact)/unit(\[\d+\])?/WOW$")
"""Weight-on-wheels of each contact point: gear/ for BOGEY contacts, contact/ for STRUCTURE ones."""

# Every JSBSim property this module touches, checked against the model's catalog at start-up:
# writing a misspelled name would silently create a new, unused property.
LOOP_READS = (
    "position/from-start-neu-n-ft",
    "position/from-start-neu-e-ft",
    "position/h-agl-ft",
    "aero/alpha-rad",
    "aero/beta-rad",
    "attitude/phi-rad",
    "attitude/theta-rad",
    "aero/alphadot-rad_sec",
    "aero/betadot-rad_sec",
    "velocities/phidot-rad_sec",
    "velocities/vt-fps",
    "atmosphere/rho-slugs_ft3",
)
"""Read after every JSBSim step, in this order: what the inner loops and the flight-end checks need."""
STATE_READS = (
    "velocities/v-north-fps",
    "velocities/v-east-fps",
    "velocities/v-down-fps",
    "velocities/u-fps",
    "velocities/v-fps",
    "velocities/w-fps",
    "accelerations/udot-ft_sec2",
    "accelerations/vdot-ft_sec2",
    "accelerations/wdot-ft_sec2",
    "velocities/p-rad_sec",
    "velocities/q-rad_sec",
    "velocities/r-rad_sec",
)
"""Read once per ``step``, in this order, for the AircraftState."""
READ = (*LOOP_READS, *STATE_READS)
WRITE = {
    "wind_north": "atmosphere/wind-north-fps",
    "wind_east": "atmosphere/wind-east-fps",
    "wind_down": "atmosphere/wind-down-fps",
    "elevator": "fcs/elevator-cmd-norm",
    "aileron": "fcs/aileron-cmd-norm",
    "rudder": "fcs/rudder-cmd-norm",
    "sea_level_pressure": "atmosphere/P-sl-psf",
    "ground_reactions": GROUND_REACTIONS,
    "ic_terrain": "ic/terrain-elevation-ft",
    "ic_lat": "ic/lat-geod-deg",
    "ic_lon": "ic/long-gc-deg",
    "ic_agl": "ic/h-agl-ft",
    "ic_phi": "ic/phi-rad",
    "ic_theta": "ic/theta-rad",
    "ic_psi": "ic/psi-true-rad",
    "ic_vn": "ic/vn-fps",
    "ic_ve": "ic/ve-fps",
    "ic_vd": "ic/vd-fps",
    "ic_p": "ic/p-rad_sec",
    "ic_q": "ic/q-rad_sec",
    "ic_r": "ic/r-rad_sec",
}


# --------------------------------------------------------------------------------------------------
# Frames: pure functions, unit-tested on their own.


def wind_axis_bank_rad(phi: float, theta: float, alpha: float, beta: float) -> float:
    """Bank of the wind axes about the velocity that defines (alpha, beta), from body Euler angles.

    The down components of the wind axes' y and z are ``sin(mu) cos(gamma)`` and ``cos(mu) cos(gamma)``;
    they follow from the body axes' down components ``(-sin theta, sin phi cos theta, cos phi cos theta)``
    through the body-to-wind rotation of MODELS.md §3's convention.
    """
    sa, ca = math.sin(alpha), math.cos(alpha)
    sb, cb = math.sin(beta), math.cos(beta)
    st, ct = math.sin(theta), math.cos(theta)
    sp_ct, cp_ct = math.sin(phi) * ct, math.cos(phi) * ct
    return math.atan2(ca * sb * st + cb * sp_ct - sa * sb * cp_ct, sa * st + ca * cp_ct)


def flight_angles_rad(phi: float, theta: float, u: float, v: float, w: float) -> tuple[float, float, float]:
    """``(alpha, beta, mu)`` of a velocity with body components ``(u, v, w)`` (MODELS.md §3)."""
    alpha = math.atan2(w, u)
    beta = math.atan2(v, distance_m(u, w))
    return alpha, beta, wind_axis_bank_rad(phi, theta, alpha, beta)


def euler_from_flight_angles_rad(
    chi: float, gamma: float, mu: float, alpha: float, beta: float
) -> tuple[float, float, float]:
    """Body Euler angles ``(phi, theta, psi)`` of an airframe at ``(alpha, beta, mu)`` relative to a
    velocity of course ``chi`` and flight-path angle ``gamma`` (the point mass's rotation sequence)."""

    def rot(axis: int, angle: float) -> np.ndarray:
        c, s = math.cos(angle), math.sin(angle)
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        m = np.eye(3)
        m[i, i] = m[j, j] = c
        m[i, j], m[j, i] = s, -s
        return m

    # NED-to-wind, then wind-to-body (-beta about z, alpha about y); rows are the axes in NED.
    ned_to_wind = rot(0, mu) @ rot(1, gamma) @ rot(2, chi)
    ned_to_body = rot(1, alpha) @ rot(2, -beta) @ ned_to_wind
    x_b, y_b, z_b = ned_to_body
    theta = -math.asin(max(-1.0, min(1.0, x_b[2])))
    return math.atan2(y_b[2], z_b[2]), theta, math.atan2(x_b[1], x_b[0])


# --------------------------------------------------------------------------------------------------
# Airframe parameter files.


@dataclass(frozen=True)
class JSBSimAirframe:
    """One ``aircraft/<name>/soarlab.yaml``, validated. ``model_dir`` is None for a bundled model."""

    name: str
    model: str
    model_dir: Path | None
    parameter_file: Path
    dt_s: float
    alpha_min_rad: float
    alpha_max_rad: float
    best_glide_rad: float
    loops: InnerLoopParams
    twin_of: str | None = None

    def best_glide_alpha_rad(self) -> float:
        """The best-glide angle of attack (a method, as ``BeelerAirframe``'s)."""
        return self.best_glide_rad

    @property
    def model_file(self) -> Path:
        if self.model_dir is None:
            return _jsbsim_root() / "aircraft" / self.model / f"{self.model}.xml"
        return self.model_dir / self.model / f"{self.model}.xml"


_TOP_KEYS = {
    "model",
    "source",
    "twin_of",
    "dt_s",
    "alpha_range_deg",
    "best_glide_alpha_deg",
    "loops",
    "notes",
}
_LOOP_KEYS = {
    "reference_airspeed_mps",
    "schedule_limits",
    "elevator_trim",
    "aileron_to_rudder",
    "alpha",
    "beta",
    "mu",
    "airspeed",
}
_GAIN_KEYS = {"kp", "ki", "kd", "output_limit", "integrator_limit", "integrate_within"}


def _check_keys(where: str, mapping: Any, allowed: set[str], required: Iterable[str] = ()) -> dict:
    if not isinstance(mapping, dict):
        raise BackendError(f"{where}: expected a mapping, got {mapping!r}")
    sep = ": " if where.endswith(PARAMETER_FILE) else "."
    unknown = sorted(set(mapping) - allowed)
    if unknown:
        raise BackendError(f"{where}{sep}{unknown[0]}: unknown key; expected some of {sorted(allowed)}")
    missing = [key for key in required if key not in mapping]
    if missing:
        raise BackendError(f"{where}{sep}{missing[0]}: required key missing")
    return mapping


def _gains(where: str, mapping: Any) -> LoopGains:
    _check_keys(where, mapping, _GAIN_KEYS, ("kp",))
    try:
        return LoopGains(**{key: float(value) for key, value in mapping.items()})
    except (ParameterError, TypeError, ValueError) as error:
        raise BackendError(f"{where}: {error}") from None


def load_airframe(name: str, aircraft_dir: Path | str | None = None) -> JSBSimAirframe:
    """Read and validate ``<aircraft_dir>/<name>/soarlab.yaml`` (default: this repository's
    ``aircraft/``). Raises BackendError naming the file for anything missing or wrong."""
    root = REPO_AIRCRAFT_DIR if aircraft_dir is None else Path(aircraft_dir)
    path = root / name / PARAMETER_FILE
    if not path.is_file():
        known = sorted(p.parent.name for p in root.glob(f"*/{PARAMETER_FILE}"))
        raise BackendError(f"jsbsim airframe {name!r}: no parameter file {path}; known airframes: {known}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise BackendError(f"{path}: not valid YAML: {error}") from None
    where = str(path)
    _check_keys(where, data, _TOP_KEYS, ("model", "source", "dt_s", "loops"))
    source = data["source"]
    if source not in ("repo", "bundled"):
        raise BackendError(f"{where}: source: expected 'repo' or 'bundled', got {source!r}")
    twin_of = data.get("twin_of")
    try:
        if twin_of is not None:
            if "alpha_range_deg" in data or "best_glide_alpha_deg" in data:
                raise BackendError(
                    f"{where}: twin_of takes the alpha range and best glide from the point-mass airframe; "
                    "do not also give alpha_range_deg or best_glide_alpha_deg"
                )
            twin = get_airframe(twin_of)
            alpha_min, alpha_max = twin.alpha_min_rad, twin.alpha_max_rad
            best_glide = twin.best_glide_alpha_rad()
        else:
            _check_keys(where, data, _TOP_KEYS, ("alpha_range_deg", "best_glide_alpha_deg"))
            low, high = (check_finite(f"{where}: alpha_range_deg", a) for a in data["alpha_range_deg"])
            if not low < high:
                raise BackendError(
                    f"{where}: alpha_range_deg: expected [low, high], got {data['alpha_range_deg']!r}"
                )
            alpha_min, alpha_max = low * RAD_PER_DEG, high * RAD_PER_DEG
            best_glide = check_range(
                f"{where}: best_glide_alpha_deg", data["best_glide_alpha_deg"], low, high
            )
            best_glide *= RAD_PER_DEG
        loops = _check_keys(f"{where}: loops", data["loops"], _LOOP_KEYS, ("alpha", "beta", "mu", "airspeed"))
        trim = _check_keys(
            f"{where}: loops.elevator_trim", loops.get("elevator_trim", {}), {"offset", "per_rad"}
        )
        params = InnerLoopParams(
            alpha=_gains(f"{where}: loops.alpha", loops["alpha"]),
            beta=_gains(f"{where}: loops.beta", loops["beta"]),
            mu=_gains(f"{where}: loops.mu", loops["mu"]),
            airspeed=_gains(f"{where}: loops.airspeed", loops["airspeed"]),
            elevator_trim_offset=float(trim.get("offset", 0.0)),
            elevator_trim_per_rad=float(trim.get("per_rad", 0.0)),
            aileron_to_rudder=float(loops.get("aileron_to_rudder", 0.0)),
            reference_airspeed_mps=float(loops.get("reference_airspeed_mps", 15.0)),
            schedule_limits=tuple(float(s) for s in loops.get("schedule_limits", (0.25, 4.0))),
        )
        dt_s = check_positive(f"{where}: dt_s", data["dt_s"])
    except (ParameterError, TypeError, ValueError) as error:
        raise BackendError(f"{where}: {error}") from None
    return JSBSimAirframe(
        name=name,
        model=str(data["model"]),
        model_dir=root if source == "repo" else None,
        parameter_file=path,
        dt_s=dt_s,
        alpha_min_rad=alpha_min,
        alpha_max_rad=alpha_max,
        best_glide_rad=best_glide,
        loops=params,
        twin_of=twin_of,
    )


# --------------------------------------------------------------------------------------------------
# JSBSim itself.


def _import_jsbsim() -> Any:
    try:
        return importlib.import_module("jsbsim")
    except ImportError as error:
        raise BackendError(
            f"jsbsim backend: the jsbsim package cannot be imported ({error}); install it with "
            "'pip install jsbsim==1.3.3' or use the pointmass backend"
        ) from None


def _jsbsim_root() -> Path:
    return Path(_import_jsbsim().get_default_root_dir())


_recorder_class: Any = None
_active_recorder: Any = None
"""JSBSim's logger is global (per thread) and held by JSBSim only as a pointer: this keeps it alive."""


def _install_logger(jsbsim: Any) -> deque[str]:
    """Install a fresh JSBSim logger that prints nothing and keeps the last warnings and errors, to be
    shown only if a load fails (JSBSim's console chatter would otherwise flood every run)."""
    global _recorder_class, _active_recorder
    if _recorder_class is None:
        warn, stdout = int(jsbsim.LogLevel.WARN), int(jsbsim.LogLevel.STDOUT)

        class Recorder(jsbsim.FGLogger):
            def __init__(self) -> None:
                super().__init__()
                self.lines: deque[str] = deque(maxlen=40)
                self.level = 0

            def set_level(self, level: Any) -> None:
                self.level = int(level)

            def message(self, text: str) -> None:
                if warn <= self.level != stdout and text.strip():
                    self.lines.append(text.strip())

        _recorder_class = Recorder
    _active_recorder = _recorder_class()
    jsbsim.set_logger(_active_recorder)
    return _active_recorder.lines


def catalog_access(catalog: Iterable[str]) -> dict[str, str]:
    """``{name: access}`` from JSBSim's catalog entries such as ``'aero/alpha-rad (R)'``."""
    access: dict[str, str] = {}
    for entry in catalog:
        name, _, suffix = entry.strip().rpartition(" (")
        if not name:
            name, suffix = entry.strip(), ""
        access[name] = suffix.rstrip(")")
    return access


def check_properties(catalog: Iterable[str], reads: Iterable[str], writes: Iterable[str], where: str) -> None:
    """Raise BackendError unless every read property is in the catalog and readable, and every
    written one is in it and writable (JSBSim silently creates a misspelled property on write)."""
    access = catalog_access(catalog)
    problems = []
    for names, mode, verb in ((reads, "R", "read"), (writes, "W", "written")):
        for name in names:
            if name not in access:
                problems.append(f"{name!r} ({verb}; not in the catalog)")
            elif mode not in access[name]:
                problems.append(f"{name!r} ({verb}; catalog access is {access[name]!r})")
    if problems:
        raise BackendError(f"{where}: unusable JSBSim properties: {', '.join(problems)}")


def _check_model_file(path: Path) -> None:
    if not path.is_file():
        raise BackendError(f"jsbsim model file missing: {path}")
    try:
        ElementTree.parse(path)
    except ElementTree.ParseError as error:
        raise BackendError(f"jsbsim model file {path}: not well-formed XML ({error})") from None


def _new_fdm(airframe: JSBSimAirframe, dt_s: float, *, lean: bool = True) -> tuple[Any, Any]:
    """A loaded FGFDMExec and its property manager; JSBSim's own messages only if loading fails.
    ``lean`` switches off the JSBSim models soarlab does not need (``UNUSED_MODELS``)."""
    jsbsim = _import_jsbsim()
    path = airframe.model_file
    _check_model_file(path)
    messages = _install_logger(jsbsim)
    fdm = jsbsim.FGFDMExec(str(_jsbsim_root()))
    fdm.set_debug_level(0)
    fdm.set_dt(dt_s)
    try:
        if airframe.model_dir is None:
            loaded = fdm.load_model(airframe.model)
        else:
            directory = str(airframe.model_dir)
            loaded = fdm.load_model_with_paths(airframe.model, directory, directory, directory)
    except Exception as error:  # JSBSim raises its own BaseError subclasses
        raise BackendError(
            f"jsbsim could not load {path}: {error}; JSBSim said: {' | '.join(messages)}"
        ) from None
    if not loaded:
        raise BackendError(f"jsbsim could not load {path}; JSBSim said: {' | '.join(messages) or 'nothing'}")
    catalog = fdm.get_property_catalog()
    check_properties(catalog, READ, WRITE.values(), str(path))
    for model, prefix in UNUSED_MODELS.items() if lean else ():
        if prefix is None or not any(entry.startswith(prefix) for entry in catalog):
            fdm[f"simulation/models/{model}/enabled"] = 0.0
    return fdm, fdm.get_property_manager()


def bare_fdm(airframe: str, dt_s: float, z_m: float = 2000.0, V_mps: float = 16.0) -> Any:
    """A plain FGFDMExec of the airframe's model, every JSBSim model on, flying wings level at
    ``z_m``, ``V_mps`` from run_ic: the reference for benchmarks of the backend's overhead."""
    fdm, _ = _new_fdm(load_airframe(airframe), dt_s, lean=False)
    fdm[WRITE["ic_agl"]] = z_m * FT_PER_M
    fdm[WRITE["ic_vn"]] = V_mps * FT_PER_M
    if not fdm.run_ic():
        raise BackendError(f"jsbsim: run_ic failed for {airframe}")
    return fdm


# --------------------------------------------------------------------------------------------------
# The backend.


class LoopHandles(NamedTuple):
    """What a compiled loop needs to fly a ``JSBSimGlider`` in its place (``soarlab.fast.jsbsim_loop``):
    the glider's settings, its housekeeping as ``reset`` left it, JSBSim's property accessors, and the
    two calls that hand the flight back. JSBSim's units: density in slug/ft^3, pressure in psf."""

    substeps: Callable[[float], int]
    """JSBSim steps in a span of ``dt_s`` seconds (an error unless a whole number)."""
    inertial: bool
    """Commands are angles to the inertial velocity (``command_frame="inertial"``), else air-relative."""
    origin_m: tuple[float, float]
    """(north, east) of JSBSim's position zero."""
    rho_slugft3: float
    rho_target_slugft3: float | None
    """The density held by rescaling the sea-level pressure (None: JSBSim's ISA density)."""
    sea_level_pressure_psf: float
    pressure_scale: float
    ground_reactions_on: bool
    work: np.ndarray
    """The inner loops' work array (``kernels.new_work``)."""
    loop_getters: tuple[Callable[[], float], ...]
    """Getters of ``LOOP_READS``, in that order."""
    state_getters: tuple[Callable[[], float], ...]
    """Getters of ``STATE_READS``, in that order."""
    set_wind: tuple[Callable[[float], None], ...]
    """Setters of the wind north, east and down (ft/s)."""
    set_surfaces: tuple[Callable[[float], None], ...]
    """Setters of the elevator, aileron and rudder commands (normalized)."""
    nodes: Mapping[str, Any]
    """The property nodes of ``WRITE``, by its keys."""
    contacts: tuple[Callable[[], float], ...]
    """Getters of every contact point's weight-on-wheels flag."""
    housekeeping: Callable[[float, float], tuple[float, bool]]
    """After a JSBSim step, given the height (ft) and density: hold the density, switch the ground
    reactions; the height in m and whether a contact point touches."""
    share_work: Callable[[np.ndarray], None]
    """Make an array (the loop's copy of ``work``) the glider's work array from now on."""
    finish: Callable[[float | None, bool | None], None]
    """After the loop: take over its pressure scale and ground-reaction switch (None: the glider's own
    ``housekeeping`` kept them) and forget the state, so that ``step`` asks for ``reset`` first."""
    gradient: tuple[Any, float] | None
    """With ``roll_gradient``: the gradient roll rate's property node (``twin.GRADIENT_ROLL_RATE``) and
    the span (m) whose tips it is taken between; None without it."""


class JSBSimGlider:
    """A JSBSim glider flown by inner loops that take the point mass's command (module docstring).

    ``dt_s`` is JSBSim's fixed integration step (default: the airframe's); ``step(command, dt)``
    needs ``dt`` to be a whole multiple of it and runs the loops and the wind injection at every
    JSBSim step. ``airspeed_hold_mps`` makes the elevator hold that airspeed instead of the
    commanded alpha (which is then only its feed-forward). ``command_frame="inertial"`` (default) reads a
    Command as the point mass does, as angles to the inertial velocity; ``"air"`` hands it to the loops
    as air-relative angles unchanged.

    ``roll_gradient=True`` (the twin only) lets a spanwise updraft gradient roll the glider: after each
    step the updraft difference between the wing tips (``soarlab.control.cues``) is written as the
    equivalent air roll rate the twin's external rolling moment takes (``twin.GRADIENT_ROLL_RATE``),
    held over the next step. Off by default, when JSBSim's external reactions stay switched off.

    Density, as in the point mass (MODELS.md §3): ``rho_kgpm3`` (default 1.225 kg/m^3) at every height,
    or JSBSim's standard atmosphere with ``isa=True``. JSBSim has no density override, so the constant
    density is held by rescaling its sea-level pressure whenever the density at the aircraft drifts by
    more than 1e-6 (temperature, hence the speed of sound, stays ISA's).
    """

    def __init__(
        self,
        airframe: JSBSimAirframe,
        wind: WindField,
        *,
        dt_s: float | None = None,
        latitude_deg: float = 45.0,
        longitude_deg: float = 0.0,
        airspeed_hold_mps: float | None = None,
        rho_kgpm3: float | None = None,
        isa: bool = False,
        command_frame: str = "inertial",
        roll_gradient: bool = False,
    ) -> None:
        if not isinstance(airframe, JSBSimAirframe):
            raise ParameterError(f"airframe: expected a JSBSimAirframe, got {type(airframe).__name__}")
        if not callable(getattr(wind, "wind_at", None)):
            raise ParameterError(f"wind: expected a WindField with wind_at(position_m, t_s), got {wind!r}")
        self.airframe = airframe
        self.wind = wind
        self.dt_s = airframe.dt_s if dt_s is None else check_range("dt_s", dt_s, 1e-4, 1.0 / 30.0)
        self.latitude_deg = check_range("latitude_deg", latitude_deg, -89.0, 89.0)
        self.longitude_deg = check_range("longitude_deg", longitude_deg, -180.0, 180.0)
        if not isinstance(isa, bool):
            raise ParameterError(f"isa: expected true or false, got {isa!r}")
        if isa and rho_kgpm3 is not None:
            raise ParameterError(
                f"rho_kgpm3: a fixed density ({rho_kgpm3!r}) cannot be combined with isa=True"
            )
        if command_frame not in COMMAND_FRAMES:
            raise ParameterError(f"command_frame: expected one of {COMMAND_FRAMES}, got {command_frame!r}")
        self.command_frame = command_frame
        self._inertial = command_frame == "inertial"
        self.isa = isa
        self.rho_kgpm3 = RHO_SEA_LEVEL_KGPM3 if rho_kgpm3 is None else check_positive("rho_kgpm3", rho_kgpm3)
        self._rho_target = None if isa else self.rho_kgpm3 / RHO_KGPM3_PER_SLUG_FT3
        self._airspeed_target = None
        self.fdm, manager = _new_fdm(airframe, self.dt_s)
        self._loop_getters = tuple(manager.get_node(name).get_double_value for name in LOOP_READS)
        self._state_getters = tuple(manager.get_node(name).get_double_value for name in STATE_READS)
        self._w = {key: manager.get_node(name) for key, name in WRITE.items()}
        self._density = self._loop_getters[LOOP_READS.index("atmosphere/rho-slugs_ft3")]
        self._set_sea_level_pressure = self._w["sea_level_pressure"].set_double_value
        self._sea_level_pressure = self._w["sea_level_pressure"].get_double_value()
        self._pressure_scale = 1.0
        self._set_ground_reactions = self._w["ground_reactions"].set_double_value
        self._ground_reactions_on = True
        self._contacts = tuple(
            manager.get_node(name).get_double_value
            for name in catalog_access(self.fdm.get_property_catalog())
            if CONTACT_WOW.match(name)
        )
        self._set_wind = tuple(
            self._w[key].set_double_value for key in ("wind_north", "wind_east", "wind_down")
        )
        self._set_surfaces = tuple(self._w[key].set_double_value for key in ("elevator", "aileron", "rudder"))
        self._alpha_range = (airframe.alpha_min_rad, airframe.alpha_max_rad)
        self._work = new_work(airframe.loops, None, self.dt_s, self._alpha_range)
        self.hold_airspeed(airspeed_hold_mps)
        self._wind_at_point = point_wind(wind)
        floats = (0.0,) * 24
        self._loop_surfaces = entry_point(loop_surfaces, self._work, SHIFT, *floats[:6])
        self._sense_kernel = entry_point(sense, self._work, False, *floats[:9])
        self._read_out = entry_point(read_out, self._work, False, *floats)
        self._origin = (0.0, 0.0)
        self._steps = 0
        self._substeps_of: tuple[float, int] = (-1.0, 0)
        self._state: AircraftState | None = None
        self._wind = (0.0, 0.0, 0.0)
        self._gradient = self._roll_gradient(roll_gradient, manager)

    def _roll_gradient(self, enabled: bool, manager: Any) -> Any:
        """The property node of the model's gradient roll rate (``twin.GRADIENT_ROLL_RATE``) and the span,
        when ``roll_gradient``; else None, and JSBSim's external reactions stay off (as without the
        option)."""
        if not isinstance(enabled, bool):
            raise ParameterError(f"roll_gradient: expected true or false, got {enabled!r}")
        if not enabled:
            self.fdm["simulation/models/FGExternalReactions/enabled"] = 0.0
            return None
        from soarlab.aircraft.jsbsim.twin import GRADIENT_ROLL_RATE

        span = get_airframe(self.airframe.twin_of).span_m if self.airframe.twin_of else None
        if span is None or GRADIENT_ROLL_RATE not in catalog_access(self.fdm.get_property_catalog()):
            raise ParameterError(
                f"roll_gradient: airframe {self.airframe.name!r} is not a twin with the gradient's rolling "
                f"moment ({GRADIENT_ROLL_RATE}; python -m soarlab.aircraft.jsbsim.twin writes it)"
            )
        self.fdm["simulation/models/FGExternalReactions/enabled"] = 1.0
        return manager.get_node(GRADIENT_ROLL_RATE), float(span)

    def _feed_gradient(self, state: AircraftState) -> None:
        """Write the air roll rate of the updraft difference between the wing tips at ``state``
        (``cues.wing_tips_m``, ``cues.gradient_roll_rate_radps``), held over the next step."""
        node, span = self._gradient
        xr, yr, zr, xl, yl, zl = wing_tips_m(
            state.x_m,
            state.y_m,
            state.z_m,
            state.chi_rad,
            state.gamma_rad,
            state.beta_rad,
            state.mu_rad,
            span,
        )
        wind = self._wind_at_point
        node.set_double_value(
            gradient_roll_rate_radps(wind(xr, yr, zr, state.t_s)[2], wind(xl, yl, zl, state.t_s)[2], span)
        )

    # -- interface -------------------------------------------------------------------------------

    def reset(self, initial: InitialState) -> AircraftState:
        """Start a flight at ``initial`` (angles relative to the inertial velocity, as in base.py)."""
        if not isinstance(initial, InitialState):
            raise ParameterError(f"initial: expected an InitialState, got {initial!r}")
        alpha = self.airframe.best_glide_alpha_rad() if initial.alpha_rad is None else initial.alpha_rad
        chi, gamma = initial.heading_rad, initial.gamma_rad
        phi, theta, psi = euler_from_flight_angles_rad(chi, gamma, initial.mu_rad, alpha, initial.beta_rad)
        V_ft = initial.V_mps * FT_PER_M
        w = self._w
        # Position first, then attitude, then the velocity (JSBSim keeps the body velocity fixed when an
        # Euler angle is set after it). JSBSim updates its IC position and attitude one coordinate at a
        # time from the previous values, so each first goes to a fixed start: the result then depends on
        # ``initial`` alone, to the bit.
        for key, value in (
            ("ic_terrain", 0.0),
            ("ic_lat", 0.0),
            ("ic_lon", 0.0),
            ("ic_agl", initial.z_m * FT_PER_M),
            ("ic_lat", self.latitude_deg),
            ("ic_lon", self.longitude_deg),
            ("ic_agl", initial.z_m * FT_PER_M),
            ("ic_phi", 0.0),
            ("ic_theta", 0.0),
            ("ic_psi", 0.0),
            ("ic_phi", phi),
            ("ic_theta", theta),
            ("ic_psi", psi),
            ("ic_vn", V_ft * math.cos(gamma) * math.cos(chi)),
            ("ic_ve", V_ft * math.cos(gamma) * math.sin(chi)),
            ("ic_vd", -V_ft * math.sin(gamma)),
        ):
            w[key].set_double_value(value)
        for key in ("ic_p", "ic_q", "ic_r"):
            w[key].set_double_value(0.0)
        # On for run_ic, so that no contact force of an earlier flight's landing survives into this one,
        # and the atmosphere as built, so that a flight does not depend on the one before.
        self._switch_ground_reactions(0.0)
        self._pressure_scale = 1.0
        self._set_sea_level_pressure(self._sea_level_pressure)
        # Every model back to its initial state (integrator histories included), then run_ic: a flight
        # never depends on the one before.
        self.fdm.reset_to_initial_conditions(2)
        if not self.fdm.run_ic():
            raise BackendError(f"jsbsim: run_ic failed for {self.airframe.model_file} at {initial!r}")
        self._origin = (initial.x_m, initial.y_m)
        self._steps = 0
        # The loops from their parameters (an airspeed hold set on ``loops`` since takes effect here),
        # integrals zero, tracking the initial attitude from the trim elevator.
        work = self._work = new_work(self.airframe.loops, self._airspeed_target, self.dt_s, self._alpha_range)
        loops = self.airframe.loops
        work[COMMAND : COMMAND + 3] = (alpha, initial.beta_rad, initial.mu_rad)
        work[SURFACES] = loops.elevator_trim_offset + loops.elevator_trim_per_rad * alpha
        w["elevator"].set_double_value(work[SURFACES])
        w["aileron"].set_double_value(0.0)
        w["rudder"].set_double_value(0.0)
        # run_ic zeroes the wind: inject the start point's, then let JSBSim recompute its forces there
        # without advancing time.
        self._inject_wind(initial.x_m, initial.y_m, initial.z_m, 0.0)
        if self._rho_target is not None:
            self._hold_density(self._density())
        # JSBSim's alpha-dot uses the accelerations of the step before, left over from the previous
        # flight after run_ic: a few steps without time let it converge to this state's own.
        self.fdm.suspend_integration()
        for _ in range(3):
            self.fdm.run()
        self.fdm.resume_integration()
        self._switch_ground_reactions(initial.z_m)
        # No airspeed rate at the start: the previous airspeed is this one.
        work[AIR + 6] = self._loop_getters[LOOP_READS.index("velocities/vt-fps")]() * M_PER_FT
        self._state = None
        state = self._read_state()
        if state.status is FlightStatus.NON_FINITE:
            raise BackendError(f"jsbsim: non-finite state right after run_ic at {initial!r}")
        return state

    def step(self, command: Command, dt_s: float) -> AircraftState:
        """Advance ``dt_s`` (a whole number of JSBSim steps) with the loops tracking ``command``."""
        state = self._state
        if state is None:
            raise BackendError("jsbsim: step() called before reset()")
        if state.status is not _FLYING:
            raise BackendError(
                f"jsbsim: the flight ended at t = {state.t_s:.6g} s ({state.status.value}); call reset()"
            )
        last_dt, n = self._substeps_of
        if dt_s != last_dt:
            n = self._substeps(dt_s)
        alpha_c, beta_c, mu_c = command.alpha_rad, command.beta_rad, command.mu_rad
        if not math.isfinite(alpha_c + beta_c + mu_c):
            raise ParameterError(f"command: expected finite alpha_rad, beta_rad, mu_rad, got {command!r}")
        # A Command means what it means on the point mass: angles to the inertial velocity (MODELS.md
        # §3). The loops track the air-relative angles, so the command is shifted by the measured
        # difference between the two, which only wind makes non-zero (``loop_surfaces``).
        mode = SHIFT if self._inertial else SET
        work = self._work
        set_elevator, set_aileron, set_rudder = self._set_surfaces
        run, surfaces = self.fdm.run, self._loop_surfaces
        for i in range(n):
            if i:
                if self._sense():  # the flight ended
                    break
                mode = KEEP
            elevator, aileron, rudder = surfaces(
                work, mode, alpha_c, beta_c, mu_c, state.alpha_rad, state.beta_rad, state.mu_rad
            )
            set_elevator(elevator)
            set_aileron(aileron)
            set_rudder(rudder)
            if not run():
                raise BackendError("jsbsim: FGFDMExec.run() reported the simulation terminated")
            self._steps += 1
        return self._read_state()

    @property
    def airspeed_target_mps(self) -> float | None:
        """The airspeed the elevator holds (None: it holds the commanded alpha)."""
        return self._airspeed_target

    def hold_airspeed(self, target_mps: float | None) -> None:
        """Hold ``target_mps`` with the elevator from the next step on (the commanded alpha becomes its
        feed-forward), or stop (None); the airspeed loop's integral restarts from zero, as
        ``InnerLoops.hold_airspeed`` does."""
        target = None if target_mps is None else check_positive("airspeed_target_mps", target_mps)
        self._airspeed_target = target
        self._work[TARGET] = math.nan if target is None else target
        self._work[INTEGRAL + 0] = 0.0  # the airspeed loop: the first of the four

    def close(self) -> None:
        """Nothing to release by hand: the FDM is freed with the object."""

    def log_fields(self) -> dict[str, float]:
        """What the loops track beyond the AircraftState (whose ``alpha_air_rad``/``beta_air_rad`` are
        the measured vane angles): the air-relative bank, the tracking errors (the command, shifted to
        air-relative angles, minus the air-relative angle), the normalized surface commands and the
        density."""
        alpha, beta, mu = self._work[AIR : AIR + 3].tolist()
        alpha_c, beta_c, mu_c = self._work[COMMAND : COMMAND + 3].tolist()
        elevator, aileron, rudder = self._work[SURFACES : SURFACES + 3].tolist()
        return {
            "mu_air_rad": mu,
            "alpha_error_rad": alpha_c - alpha,
            "beta_error_rad": beta_c - beta,
            "mu_error_rad": math.remainder(mu_c - mu, 2.0 * math.pi),
            "elevator_norm": elevator,
            "aileron_norm": aileron,
            "rudder_norm": rudder,
            "rho_kgpm3": self._density() * RHO_KGPM3_PER_SLUG_FT3,
        }

    def loop_handles(self) -> LoopHandles:
        """What a compiled loop needs to fly this glider from where ``reset`` left it (``LoopHandles``)."""
        return LoopHandles(
            substeps=self._substeps,
            inertial=self._inertial,
            origin_m=self._origin,
            rho_slugft3=self._density(),
            rho_target_slugft3=self._rho_target,
            sea_level_pressure_psf=self._sea_level_pressure,
            pressure_scale=self._pressure_scale,
            ground_reactions_on=self._ground_reactions_on,
            work=self._work,
            loop_getters=self._loop_getters,
            state_getters=self._state_getters,
            set_wind=self._set_wind,
            set_surfaces=self._set_surfaces,
            nodes=MappingProxyType(self._w),
            contacts=self._contacts,
            housekeeping=self._housekeeping,
            share_work=self._share_work,
            finish=self._finish_loop,
            gradient=self._gradient,
        )

    # -- internals -------------------------------------------------------------------------------

    def _share_work(self, work: np.ndarray) -> None:
        self._work = work

    def _finish_loop(self, pressure_scale: float | None, ground_reactions_on: bool | None) -> None:
        if pressure_scale is not None:
            self._pressure_scale = pressure_scale
        if ground_reactions_on is not None:
            self._ground_reactions_on = ground_reactions_on
        self._state = None

    def _substeps(self, dt_s: float) -> int:
        """How many JSBSim steps make ``dt_s`` (cached in ``_substeps_of``)."""
        dt_s = check_positive("dt_s", dt_s)
        n = round(dt_s / self.dt_s)
        if n < 1 or abs(n * self.dt_s - dt_s) > 1e-9 * max(1.0, dt_s) + 1e-6 * self.dt_s:
            raise ParameterError(
                f"dt_s: the jsbsim backend steps in whole multiples of its integration step "
                f"{self.dt_s:.6g} s, got {dt_s!r}; pass options dt_s to change the integration step"
            )
        self._substeps_of = (dt_s, n)
        return n

    def _inject_wind(self, x: float, y: float, z: float, t_s: float) -> tuple[float, float, float]:
        """Write the field's wind at ``(x, y, z)`` and ``t_s`` into JSBSim (used by its next step)."""
        wind = wn, we, wu = self._wind_at_point(x, y, z, t_s)
        set_north, set_east, set_down = self._set_wind
        set_north(wn * FT_PER_M)
        set_east(we * FT_PER_M)
        set_down(-wu * FT_PER_M)
        self._wind = wind
        return wind

    def _housekeeping(self, agl_ft: float, rho: float) -> tuple[float, bool]:
        """After a JSBSim step: hold the density, switch the ground reactions by height; the height in
        m and whether a contact point touches."""
        target = self._rho_target
        if target is not None and abs(rho - target) > 1e-6 * target:
            self._hold_density(rho)
        z = agl_ft * M_PER_FT
        low = z < CONTACT_CHECK_M
        if low is not self._ground_reactions_on:
            self._switch_ground_reactions(z)
        return z, low and any(wow() > 0.5 for wow in self._contacts)

    def _sense(self) -> int:
        """After a JSBSim step within ``step``: the loops' measurements into the work array, the wind
        at the new position and time injected, and the flight's status code (0: flying)."""
        get = self._loop_getters
        north, east, agl, alpha, beta = get[0](), get[1](), get[2](), get[3](), get[4]()
        phi, theta, alphadot, betadot, phidot, vt, rho = (
            get[5](), get[6](), get[7](), get[8](), get[9](), get[10](), get[11](),
        )  # fmt: skip
        z, touching = self._housekeeping(agl, rho)
        origin = self._origin
        self._inject_wind(
            origin[0] + north * M_PER_FT, origin[1] + east * M_PER_FT, z, self._steps * self.dt_s
        )
        return self._sense_kernel(
            self._work, touching, alpha, beta, phi, theta, alphadot, betadot, phidot, vt, z
        )

    def _read_state(self) -> AircraftState:
        """``_sense`` after the last JSBSim step of ``step``, and the full state. (``_housekeeping`` and
        ``_inject_wind`` inlined: this runs at every step, and each call costs 3 % of it.)"""
        g0, g1, g2, g3, g4, g5, g6, g7, g8, g9, g10, g11 = self._loop_getters
        north, east, agl, alpha, beta, phi, theta = g0(), g1(), g2(), g3(), g4(), g5(), g6()
        alphadot, betadot, phidot, vt, rho = g7(), g8(), g9(), g10(), g11()
        g0, g1, g2, g3, g4, g5, g6, g7, g8, g9, g10, g11 = self._state_getters
        vn, ve, vd, u, v, w = g0(), g1(), g2(), g3(), g4(), g5()
        udot, vdot, wdot, p, q, r = g6(), g7(), g8(), g9(), g10(), g11()
        target = self._rho_target
        if target is not None and abs(rho - target) > 1e-6 * target:
            self._hold_density(rho)
        z = agl * M_PER_FT
        low = z < CONTACT_CHECK_M
        if low is not self._ground_reactions_on:
            self._switch_ground_reactions(z)
        origin = self._origin
        x, y, t_s = origin[0] + north * M_PER_FT, origin[1] + east * M_PER_FT, self._steps * self.dt_s
        wind = wn, we, wu = self._wind_at_point(x, y, z, t_s)
        set_north, set_east, set_down = self._set_wind
        set_north(wn * FT_PER_M)
        set_east(we * FT_PER_M)
        set_down(-wu * FT_PER_M)
        self._wind = wind
        code, values, alpha_air, beta_air = self._read_out(
            self._work, low and any(wow() > 0.5 for wow in self._contacts),
            alpha, beta, phi, theta, alphadot, betadot, phidot, vt, z,
            vn, ve, vd, u, v, w, udot, vdot, wdot, p, q, r, wn, we, wu,
        )  # fmt: skip
        state = self._state = _new_tuple(
            AircraftState, (t_s, x, y, z, *values, wn, we, wu, _STATUSES[code], alpha_air, beta_air)
        )
        if self._gradient is not None and state.status is _FLYING:
            self._feed_gradient(state)
        return state

    def _switch_ground_reactions(self, z_m: float) -> None:
        on = z_m < CONTACT_CHECK_M
        self._set_ground_reactions(1.0 if on else 0.0)
        self._ground_reactions_on = on

    def _hold_density(self, rho_slugft3: float) -> None:
        """Scale JSBSim's sea-level pressure so that the density here becomes the target (the density
        at a given height is proportional to it); takes effect at the next JSBSim step."""
        if not rho_slugft3 > 0.0:
            return
        self._pressure_scale *= self._rho_target / rho_slugft3
        self._set_sea_level_pressure(self._sea_level_pressure * self._pressure_scale)


OPTIONS = (
    "dt_s", "latitude_deg", "longitude_deg", "airspeed_hold_mps", "rho_kgpm3", "isa", "aircraft_dir",
    "command_frame", "roll_gradient",
)  # fmt: skip
COMMAND_FRAMES = ("inertial", "air")
"""The option keys ``build`` accepts."""


def build(airframe: str, wind: WindField, options: Mapping[str, Any]) -> JSBSimGlider:
    """Registry factory (``soarlab.aircraft.registry``): a JSBSimGlider flying the named airframe."""
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise ParameterError(f"jsbsim options: unknown key {unknown[0]!r}; expected some of {list(OPTIONS)}")
    options = dict(options)
    frame = load_airframe(airframe, options.pop("aircraft_dir", None))
    return JSBSimGlider(frame, wind, **options)


__all__ = [
    "GAMMA_LIMIT_RAD",
    "MIN_AIRSPEED_MPS",
    "MU_LIMIT_RAD",
    "OPTIONS",
    "JSBSimAirframe",
    "JSBSimGlider",
    "bare_fdm",
    "build",
    "check_properties",
    "euler_from_flight_angles_rad",
    "flight_angles_rad",
    "load_airframe",
    "wind_axis_bank_rad",
]
