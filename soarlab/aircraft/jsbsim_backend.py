"""The JSBSim 6-DOF backend behind ``soarlab.aircraft.base.Aircraft``.

This is the only module that knows JSBSim's property names, feet and knots (conversions come from
``soarlab.units``). Each airframe is a folder ``aircraft/<name>/`` holding ``soarlab.yaml`` (the
inner-loop gains and flight limits) and, for models of this repository, ``<name>.xml``; a
``source: bundled`` airframe flies the model of that name shipped with JSBSim.

Frames. Local x is north and y east, from JSBSim's signed ``position/from-start-neu-*`` offsets plus
the initial (x, y); z is the height above the ground (JSBSim's terrain at sea level, so z = 0 is
ground contact and the atmosphere is ISA at z). The start point sits at ``latitude_deg`` (default 45,
where JSBSim's gravity less the centrifugal term is within 0.05 % of the point mass's 9.81 m/s^2).

Angles. ``AircraftState.alpha_rad``, ``beta_rad``, ``mu_rad`` are, as in the point mass and
``base.py``, the airframe's orientation relative to the *inertial* velocity (computed from JSBSim's
Euler angles and ground velocity). The inner loops instead track the command with the *air-relative*
angles JSBSim's aerodynamics sees (``aero/alpha-rad``, ``aero/beta-rad`` and the bank about the
air-relative velocity): that is what a real autopilot measures and what a real airframe's static
stability holds, and it makes a uniform wind change nothing in the air-relative motion. In still air
the two sets are identical, so the steady polar is the point mass's; in wind the command means
"air-relative" here and "inertial" in the point mass. ``log_fields()`` gives the air-relative angles
and the tracking errors (command minus air-relative angle).

Wind. Before every JSBSim step the field's wind at the aircraft's position and time is written to
``atmosphere/wind-{north,east,down}-fps`` (an updraft is a negative wind-down).

Flight end: z <= 0 or a contact point touching (GROUND_CONTACT), air-relative alpha outside the
airframe's range (STALL), |mu| above 80 deg or |gamma| above 89 deg (LOSS_OF_CONTROL), airspeed below
1 m/s (ZERO_SPEED), any non-finite value (NON_FINITE). Further steps then raise.
"""

from __future__ import annotations

import importlib
import math
import xml.etree.ElementTree as ElementTree
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from soarlab.aircraft.airframes import get_airframe
from soarlab.aircraft.autopilot import InnerLoopParams, InnerLoops, LoopGains
from soarlab.aircraft.base import (
    AircraftState,
    Command,
    FlightStatus,
    InitialState,
    WindField,
)
from soarlab.errors import BackendError, ParameterError, check_finite, check_positive, check_range
from soarlab.units import (
    FT_PER_M,
    G_MPS2,
    M_PER_FT,
    RAD_PER_DEG,
    RHO_KGPM3_PER_SLUG_FT3,
)

REPO_AIRCRAFT_DIR = Path(__file__).resolve().parents[2] / "aircraft"
PARAMETER_FILE = "soarlab.yaml"

MU_LIMIT_RAD = 80.0 * RAD_PER_DEG
GAMMA_LIMIT_RAD = 89.0 * RAD_PER_DEG
MIN_AIRSPEED_MPS = 1.0

# Every JSBSim property this module touches, checked against the model's catalog at start-up:
# writing a misspelled name would silently create a new, unused property.
LOOP_READS = (
    "position/from-start-neu-n-ft",
    "position/from-start-neu-e-ft",
    "position/h-agl-ft",
    "gear/wow",
    "aero/alpha-rad",
    "aero/beta-rad",
    "attitude/phi-rad",
    "attitude/theta-rad",
    "aero/alphadot-rad_sec",
    "aero/betadot-rad_sec",
    "velocities/phidot-rad_sec",
    "velocities/vt-fps",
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
DENSITY = "atmosphere/rho-slugs_ft3"
READ = (*LOOP_READS, *STATE_READS, DENSITY)
WRITE = {
    "wind_north": "atmosphere/wind-north-fps",
    "wind_east": "atmosphere/wind-east-fps",
    "wind_down": "atmosphere/wind-down-fps",
    "elevator": "fcs/elevator-cmd-norm",
    "aileron": "fcs/aileron-cmd-norm",
    "rudder": "fcs/rudder-cmd-norm",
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

    The down components of the wind axes' y and z are ``sin(mu) cos(gamma)`` and ``cos(mu) cos(gamma)``
    (Stevens & Lewis 2003, §2.4), with the body-to-wind rotation of MODELS.md §3's convention.
    """
    sa, ca = math.sin(alpha), math.cos(alpha)
    sb, cb = math.sin(beta), math.cos(beta)
    st, ct = math.sin(theta), math.cos(theta)
    sp_ct, cp_ct = math.sin(phi) * ct, math.cos(phi) * ct
    return math.atan2(ca * sb * st + cb * sp_ct - sa * sb * cp_ct, sa * st + ca * cp_ct)


def flight_angles_rad(phi: float, theta: float, u: float, v: float, w: float) -> tuple[float, float, float]:
    """``(alpha, beta, mu)`` of a velocity with body components ``(u, v, w)`` (MODELS.md §3)."""
    alpha = math.atan2(w, u)
    beta = math.atan2(v, math.hypot(u, w))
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
    best_glide_alpha_rad: float
    loops: InnerLoopParams
    twin_of: str | None = None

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
_GAIN_KEYS = {"kp", "ki", "kd", "output_limit", "integrator_limit"}


def _check_keys(where: str, mapping: Any, allowed: set[str], required: Iterable[str] = ()) -> dict:
    if not isinstance(mapping, dict):
        raise BackendError(f"{where}: expected a mapping, got {mapping!r}")
    unknown = sorted(set(mapping) - allowed)
    if unknown:
        raise BackendError(f"{where}.{unknown[0]}: unknown key; expected some of {sorted(allowed)}")
    missing = [key for key in required if key not in mapping]
    if missing:
        raise BackendError(f"{where}.{missing[0]}: required key missing")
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
        best_glide_alpha_rad=best_glide,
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


class _Logger:
    """Factory for a JSBSim logger that keeps the last warnings and errors (shown only when a load
    fails) and prints nothing: JSBSim's console chatter would otherwise flood every run."""

    _cls: Any = None

    @classmethod
    def install(cls, jsbsim: Any) -> deque[str]:
        if cls._cls is None:

            class Recorder(jsbsim.FGLogger):
                def __init__(self) -> None:
                    super().__init__()
                    self.lines: deque[str] = deque(maxlen=40)
                    self.level = 0

                def set_level(self, level: Any) -> None:
                    self.level = int(level)

                def message(self, text: str) -> None:
                    if self.level >= int(jsbsim.LogLevel.WARN) and self.level != int(jsbsim.LogLevel.STDOUT):
                        text = text.strip()
                        if text:
                            self.lines.append(text)

            cls._cls = Recorder
        recorder = cls._cls()
        jsbsim.set_logger(recorder)
        cls._keep = recorder
        return recorder.lines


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


def _new_fdm(airframe: JSBSimAirframe, dt_s: float) -> tuple[Any, Any]:
    """A loaded FGFDMExec and its property manager; JSBSim's own messages only if loading fails."""
    jsbsim = _import_jsbsim()
    path = airframe.model_file
    _check_model_file(path)
    messages = _Logger.install(jsbsim)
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
    check_properties(fdm.get_property_catalog(), READ, WRITE.values(), str(path))
    return fdm, fdm.get_property_manager()


# --------------------------------------------------------------------------------------------------
# The backend.


class JSBSimGlider:
    """A JSBSim glider flown by inner loops that take the point mass's command (module docstring).

    ``dt_s`` is JSBSim's fixed integration step (default: the airframe's); ``step(command, dt)``
    needs ``dt`` to be a whole multiple of it and runs the loops and the wind injection at every
    JSBSim step. ``airspeed_hold_mps`` makes the elevator hold that airspeed instead of the
    commanded alpha (which is then only its feed-forward).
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
        self.loops = InnerLoops(airframe.loops)
        self.loops.hold_airspeed(airspeed_hold_mps)
        self.fdm, manager = _new_fdm(airframe, self.dt_s)
        self._loop_getters = tuple(manager.get_node(name).get_double_value for name in LOOP_READS)
        self._getters = self._loop_getters + tuple(manager.get_node(n).get_double_value for n in STATE_READS)
        self._density = manager.get_node(DENSITY).get_double_value
        self._w = {key: manager.get_node(name) for key, name in WRITE.items()}
        self._set_wind = tuple(
            self._w[key].set_double_value for key in ("wind_north", "wind_east", "wind_down")
        )
        self._set_surfaces = tuple(self._w[key].set_double_value for key in ("elevator", "aileron", "rudder"))
        self._alpha_range = (airframe.alpha_min_rad, airframe.alpha_max_rad)
        self._position = np.zeros(3)
        self._origin = (0.0, 0.0)
        self._steps = 0
        self._substeps_of: tuple[float, int] = (-1.0, 0)
        self._state: AircraftState | None = None
        self._command = (0.0, 0.0, 0.0)
        self._wind = (0.0, 0.0, 0.0)
        self._air = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # alpha, beta, mu, rates, airspeed, rate
        self._surfaces = (0.0, 0.0, 0.0)

    # -- interface -------------------------------------------------------------------------------

    def reset(self, initial: InitialState) -> AircraftState:
        """Start a flight at ``initial`` (angles relative to the inertial velocity, as in base.py)."""
        if not isinstance(initial, InitialState):
            raise ParameterError(f"initial: expected an InitialState, got {initial!r}")
        alpha = self.airframe.best_glide_alpha_rad if initial.alpha_rad is None else initial.alpha_rad
        chi, gamma = initial.heading_rad, initial.gamma_rad
        phi, theta, psi = euler_from_flight_angles_rad(chi, gamma, initial.mu_rad, alpha, initial.beta_rad)
        V_ft = initial.V_mps * FT_PER_M
        w = self._w
        # Position first, then attitude, then the velocity: JSBSim keeps the body velocity fixed when
        # an Euler angle is set after it.
        w["ic_terrain"].set_double_value(0.0)
        w["ic_lat"].set_double_value(self.latitude_deg)
        w["ic_lon"].set_double_value(self.longitude_deg)
        w["ic_agl"].set_double_value(initial.z_m * FT_PER_M)
        w["ic_phi"].set_double_value(phi)
        w["ic_theta"].set_double_value(theta)
        w["ic_psi"].set_double_value(psi)
        w["ic_vn"].set_double_value(V_ft * math.cos(gamma) * math.cos(chi))
        w["ic_ve"].set_double_value(V_ft * math.cos(gamma) * math.sin(chi))
        w["ic_vd"].set_double_value(-V_ft * math.sin(gamma))
        for key in ("ic_p", "ic_q", "ic_r"):
            w[key].set_double_value(0.0)
        if not self.fdm.run_ic():
            raise BackendError(f"jsbsim: run_ic failed for {self.airframe.model_file} at {initial!r}")
        self._origin = (initial.x_m, initial.y_m)
        self._steps = 0
        self.loops.reset()
        self._command = (alpha, initial.beta_rad, initial.mu_rad)
        loops = self.airframe.loops
        self._surfaces = (loops.elevator_trim_offset + loops.elevator_trim_per_rad * alpha, 0.0, 0.0)
        w["elevator"].set_double_value(self._surfaces[0])
        w["aileron"].set_double_value(0.0)
        w["rudder"].set_double_value(0.0)
        # run_ic zeroes the wind: inject the start point's, then let JSBSim recompute its forces there
        # without advancing time.
        self._inject_wind(initial.x_m, initial.y_m, initial.z_m, 0.0)
        self.fdm.suspend_integration()
        self.fdm.run()
        self.fdm.resume_integration()
        self._air = (*self._air[:6], self._loop_getters[-1]() * M_PER_FT, 0.0)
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
        if state.status.ended:
            raise BackendError(
                f"jsbsim: the flight ended at t = {state.t_s:.6g} s ({state.status.value}); call reset()"
            )
        n = self._substeps(dt_s)
        alpha_c, beta_c, mu_c = command.alpha_rad, command.beta_rad, command.mu_rad
        if not math.isfinite(alpha_c + beta_c + mu_c):
            raise ParameterError(f"command: expected finite alpha_rad, beta_rad, mu_rad, got {command!r}")
        self._command = (alpha_c, beta_c, mu_c)
        dt = self.dt_s
        set_elevator, set_aileron, set_rudder = self._set_surfaces
        update, run = self.loops.update, self.fdm.run
        for i in range(n):
            if i > 0:
                status = self._sense()
                if status is not FlightStatus.FLYING:
                    return self._read_state()
                pos = self._position
                self._inject_wind(pos[0], pos[1], pos[2], self._steps * dt)
            alpha, beta, mu, alphadot, betadot, mudot, airspeed, airspeed_rate = self._air
            surfaces = update(
                alpha_c, beta_c, mu_c, alpha, beta, mu, alphadot, betadot, mudot, airspeed, airspeed_rate, dt
            )
            set_elevator(surfaces[0])
            set_aileron(surfaces[1])
            set_rudder(surfaces[2])
            self._surfaces = surfaces
            if not run():
                raise BackendError("jsbsim: FGFDMExec.run() reported the simulation terminated")
            self._steps += 1
        return self._read_state()

    def log_fields(self) -> dict[str, float]:
        """The air-relative angles the loops track, their tracking errors and the surface commands."""
        alpha, beta, mu = self._air[:3]
        alpha_c, beta_c, mu_c = self._command
        return {
            "alpha_air_rad": alpha,
            "beta_air_rad": beta,
            "mu_air_rad": mu,
            "alpha_error_rad": alpha_c - alpha,
            "beta_error_rad": beta_c - beta,
            "mu_error_rad": math.remainder(mu_c - mu, 2.0 * math.pi),
            "elevator_cmd": self._surfaces[0],
            "aileron_cmd": self._surfaces[1],
            "rudder_cmd": self._surfaces[2],
            "rho_kgpm3": self._density() * RHO_KGPM3_PER_SLUG_FT3,
        }

    # -- internals -------------------------------------------------------------------------------

    def _substeps(self, dt_s: float) -> int:
        last_dt, last_n = self._substeps_of
        if dt_s == last_dt:
            return last_n
        dt_s = check_positive("dt_s", dt_s)
        n = round(dt_s / self.dt_s)
        if n < 1 or abs(n * self.dt_s - dt_s) > 1e-9 * max(1.0, dt_s) + 1e-6 * self.dt_s:
            raise ParameterError(
                f"dt_s: the jsbsim backend steps in whole multiples of its integration step "
                f"{self.dt_s:.6g} s, got {dt_s!r}; pass options dt_s to change the integration step"
            )
        self._substeps_of = (dt_s, n)
        return n

    def _inject_wind(self, x: float, y: float, z: float, t_s: float) -> None:
        pos = self._position
        pos[0], pos[1], pos[2] = x, y, z
        wn, we, wu = self.wind.wind_at(pos, t_s).tolist()
        set_north, set_east, set_down = self._set_wind
        set_north(wn * FT_PER_M)
        set_east(we * FT_PER_M)
        set_down(-wu * FT_PER_M)
        self._wind = (wn, we, wu)

    def _sense(self) -> FlightStatus:
        """Read what the loops need after a JSBSim step (position into ``_position``); the status."""
        north, east, agl, wow, alpha, beta, phi, theta, alphadot, betadot, phidot, vt = [
            get() for get in self._loop_getters
        ]
        return self._take_air(north, east, agl, wow, alpha, beta, phi, theta, alphadot, betadot, phidot, vt)

    def _take_air(
        self,
        north: float,
        east: float,
        agl: float,
        wow: float,
        alpha: float,
        beta: float,
        phi: float,
        theta: float,
        alphadot: float,
        betadot: float,
        phidot: float,
        vt: float,
    ) -> FlightStatus:
        """Store one JSBSim step's loop measurements (SI) and say whether the flight goes on."""
        z = agl * M_PER_FT
        pos = self._position
        pos[0] = self._origin[0] + north * M_PER_FT
        pos[1] = self._origin[1] + east * M_PER_FT
        pos[2] = z
        mu = wind_axis_bank_rad(phi, theta, alpha, beta)
        airspeed = vt * M_PER_FT
        self._air = (
            alpha,
            beta,
            mu,
            alphadot,
            betadot,
            phidot,
            airspeed,
            (airspeed - self._air[6]) / self.dt_s,
        )
        if not math.isfinite(z + alpha + mu + airspeed):
            return FlightStatus.NON_FINITE
        if z <= 0.0 or wow > 0.5:
            return FlightStatus.GROUND_CONTACT
        if airspeed < MIN_AIRSPEED_MPS:
            return FlightStatus.ZERO_SPEED
        if not self._alpha_range[0] <= alpha <= self._alpha_range[1]:
            return FlightStatus.STALL
        if abs(mu) > MU_LIMIT_RAD:
            return FlightStatus.LOSS_OF_CONTROL
        return FlightStatus.FLYING

    def _read_state(self) -> AircraftState:
        """The full state after the last JSBSim step. Also refreshes the loops' measurements and
        injects the wind at this state's position and time, which the next JSBSim step uses."""
        (north, east, agl, wow, alpha, beta, phi, theta, alphadot, betadot, phidot, vt,
         vn, ve, vd, u, v, w, udot, vdot, wdot, p, q, r) = [get() for get in self._getters]  # fmt: skip
        status = self._take_air(north, east, agl, wow, alpha, beta, phi, theta, alphadot, betadot, phidot, vt)
        x, y, z = self._position.tolist()
        t_s = self._steps * self.dt_s
        self._inject_wind(x, y, z, t_s)
        wn, we, wu = self._wind

        vn, ve, vd = vn * M_PER_FT, ve * M_PER_FT, vd * M_PER_FT
        V_ft = math.sqrt(u * u + v * v + w * w)
        V = V_ft * M_PER_FT
        horizontal = math.hypot(vn, ve)
        gamma = math.atan2(-vd, horizontal)
        alpha_i = math.atan2(w, u)
        beta_i = math.atan2(v, math.hypot(u, w))
        # Earth-relative acceleration in body axes, a = d(uvw)/dt + omega x uvw; its down component.
        ax, ay, az = udot + q * w - r * v, vdot + r * u - p * w, wdot + p * v - q * u
        ct = math.cos(theta)
        a_down = (-math.sin(theta) * ax + math.sin(phi) * ct * ay + math.cos(phi) * ct * az) * M_PER_FT
        Vdot = (u * udot + v * vdot + w * wdot) / V_ft * M_PER_FT if V_ft > 0.0 else math.nan
        gammadot = (vd * Vdot - a_down * V) / (V * horizontal) if horizontal > 0.0 else math.nan
        mu_i = wind_axis_bank_rad(phi, theta, alpha_i, beta_i)

        if status is FlightStatus.FLYING:
            if not math.isfinite(V + gammadot + Vdot + mu_i):
                status = FlightStatus.NON_FINITE
            elif abs(gamma) > GAMMA_LIMIT_RAD:
                status = FlightStatus.LOSS_OF_CONTROL
        # Positional, in AircraftState's field order: a third faster than keywords on this hot path.
        state = AircraftState(
            t_s,
            x,
            y,
            z,
            V,
            gamma,
            math.atan2(ve, vn),
            alpha_i,
            beta_i,
            mu_i,
            -vd,
            gammadot,
            z + V * V / (2.0 * G_MPS2),
            -vd + V * Vdot / G_MPS2,
            math.sqrt((vn - wn) ** 2 + (ve - we) ** 2 + (vd + wu) ** 2),
            wn,
            we,
            wu,
            status,
            alpha,
            beta,
        )
        self._state = state
        return state


OPTIONS = ("dt_s", "latitude_deg", "longitude_deg", "airspeed_hold_mps", "aircraft_dir")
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
    "OPTIONS",
    "JSBSimAirframe",
    "JSBSimGlider",
    "build",
    "check_properties",
    "euler_from_flight_angles_rad",
    "flight_angles_rad",
    "load_airframe",
    "wind_axis_bank_rad",
]
