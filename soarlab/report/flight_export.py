"""A run's flight in the formats other tools read: CSV, IGC, KML and Tacview ACMI.

**Placing the flight on the Earth.** soarlab flies in a local frame: x north, y east, z up, in metres,
z = 0 on the ground (``soarlab.aircraft.base``). An ``Origin`` puts the frame's (0, 0, 0) at a geodetic
latitude, longitude (WGS-84, degrees) and altitude (metres above the ellipsoid, where the ground is).
A point is mapped on the plane tangent at the origin, with the WGS-84 radii of curvature there:

    latitude  = lat0 + x / M(lat0),   M = a (1 - e^2) / (1 - e^2 sin^2 lat0)^(3/2)   (meridian)
    longitude = lon0 + y / (N(lat0) cos lat0),   N = a / (1 - e^2 sin^2 lat0)^(1/2)  (prime vertical)
    altitude  = alt0 + z

which is exact at the origin and, over soarlab's arenas (a few km), off the ellipsoid's geodesics by
about d^2 / (2 R): under 0.1 m at 1 km. The default origin, 45 deg N 0 deg E on the ground at 0 m,
is where the JSBSim backend starts its flights unless told otherwise (``latitude_deg``,
``longitude_deg``); ``--origin LAT,LON[,ALT]`` moves it.

**Time.** The flight's t = 0 is ``start`` (UTC). Every logged row is exported, except in IGC, whose B
records carry whole seconds: there the row nearest each whole second of flight is kept (stamped with
that second), so a 20 Hz log gives one fix a second.

**Attitude** (ACMI). soarlab's angles orient the airframe against the inertial velocity: the velocity
has course chi and flight-path angle gamma, the airframe is banked mu about it and set at alpha and
beta to it. With frame rotations R1 (about x), R2 (about y), R3 (about z) in north-east-down axes,
the body axes are ``C = R2(alpha) R3(-beta) R1(mu) R2(gamma) R3(chi)`` from the earth's, and the
Euler angles (yaw, pitch, roll: the 3-2-1 sequence) are read from it:
``pitch = -asin(C[0, 2])``, ``roll = atan2(C[1, 2], C[2, 2])``, ``yaw = atan2(C[0, 1], C[0, 0])``.
Wings level at beta = 0 this is roll = 0, pitch = gamma + alpha, yaw = chi.

Formats:

- ``csv``: every trajectory column, preceded by ``time_utc``, ``latitude_deg``, ``longitude_deg`` and
  ``altitude_m``;
- ``igc``: the gliding flight-log format (FAI IGC), written with aerofiles: A and H records (the
  scenario, airframe and controller as glider type and pilot), one B fix a second, GNSS and pressure
  altitude both the geodetic altitude (soarlab's atmosphere has no pressure offset);
- ``kml``: for Google Earth, written with simplekml: a gx:Track (time-stamped, for the time slider)
  and a LineString of the same points, altitudes absolute;
- ``acmi``: Tacview's text format 2.2: global header (reference time and position), then one frame a
  logged row, ``T=lon|lat|alt|roll|pitch|yaw`` with longitude and latitude relative to the reference,
  plus true airspeed, angle of attack and sideslip.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import math
import os
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Final

import numpy as np

from soarlab import __version__
from soarlab.errors import ParameterError, SoarlabError

FORMATS: Final = ("csv", "igc", "kml", "acmi")
SUFFIX: Final = {"csv": ".csv", "igc": ".igc", "kml": ".kml", "acmi": ".acmi"}

WGS84_A_M: Final = 6378137.0
WGS84_F: Final = 1.0 / 298.257223563
WGS84_E2: Final = WGS84_F * (2.0 - WGS84_F)

ACMI_OBJECT_ID: Final = "1"
"""The glider's object id in an ACMI file (hexadecimal; 0 is the global object)."""
IGC_MANUFACTURER: Final = "XSL"
"""An IGC manufacturer code starting with X: a logger without an FAI-approved manufacturer code."""
IGC_LOGGER_ID: Final = "SIM"


@dataclass(frozen=True, slots=True)
class Origin:
    """Where the local frame's (0, 0, 0) lies on the Earth (WGS-84 degrees; metres above the
    ellipsoid)."""

    latitude_deg: float = 45.0
    longitude_deg: float = 0.0
    altitude_m: float = 0.0

    def __post_init__(self) -> None:
        for name, value, low, high in (
            ("latitude", self.latitude_deg, -89.0, 89.0),
            ("longitude", self.longitude_deg, -180.0, 180.0),
            ("altitude", self.altitude_m, -500.0, 9000.0),
        ):
            if not (isinstance(value, int | float) and math.isfinite(value) and low <= value <= high):
                raise ParameterError(
                    f"--origin: {name} must be a number in [{low:g}, {high:g}], got {value!r}"
                )

    @classmethod
    def parse(cls, text: str) -> Origin:
        """``LAT,LON`` or ``LAT,LON,ALT`` (degrees, degrees, metres)."""
        parts = [part.strip() for part in str(text).split(",")]
        if len(parts) not in (2, 3):
            raise ParameterError(f"--origin: expected LAT,LON or LAT,LON,ALT (degrees, metres), got {text!r}")
        try:
            numbers = [float(part) for part in parts]
        except ValueError:
            raise ParameterError(
                f"--origin: expected LAT,LON or LAT,LON,ALT as numbers (degrees, metres), got {text!r}"
            ) from None
        return cls(*numbers)

    def __str__(self) -> str:
        return f"{self.latitude_deg:g},{self.longitude_deg:g},{self.altitude_m:g}"


def radii_of_curvature_m(latitude_deg: float) -> tuple[float, float]:
    """WGS-84 meridian (M) and prime-vertical (N) radii of curvature at ``latitude_deg``."""
    s = math.sin(math.radians(latitude_deg))
    w = 1.0 - WGS84_E2 * s * s
    return WGS84_A_M * (1.0 - WGS84_E2) / w**1.5, WGS84_A_M / math.sqrt(w)


def local_to_geodetic(
    origin: Origin, x_m: Any, y_m: Any, z_m: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Latitude and longitude (degrees, longitude wrapped to [-180, 180)) and altitude (m) of local
    points (x north, y east, z up, metres) on the plane tangent at ``origin`` (module docstring)."""
    m_m, n_m = radii_of_curvature_m(origin.latitude_deg)
    x, y, z = (np.asarray(v, dtype=float) for v in (x_m, y_m, z_m))
    latitude = origin.latitude_deg + np.degrees(x / m_m)
    longitude = origin.longitude_deg + np.degrees(y / (n_m * math.cos(math.radians(origin.latitude_deg))))
    longitude = (longitude + 180.0) % 360.0 - 180.0
    return latitude, longitude, origin.altitude_m + z


def euler_angles_deg(
    chi_rad: Any, gamma_rad: Any, mu_rad: Any, alpha_rad: Any, beta_rad: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(roll, pitch, yaw) in degrees of the airframe from soarlab's flight-path and aerodynamic angles
    (module docstring); yaw in [0, 360)."""
    chi, gamma, mu, alpha, beta = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (chi_rad, gamma_rad, mu_rad, alpha_rad, beta_rad))
    )
    c = _r2(alpha) @ _r3(-beta) @ _r1(mu) @ _r2(gamma) @ _r3(chi)
    pitch = -np.arcsin(np.clip(c[..., 0, 2], -1.0, 1.0))
    roll = np.arctan2(c[..., 1, 2], c[..., 2, 2])
    yaw = np.arctan2(c[..., 0, 1], c[..., 0, 0])
    return np.degrees(roll), np.degrees(pitch), np.degrees(yaw) % 360.0


def _frame(angle: np.ndarray, rows: Callable[[np.ndarray, np.ndarray], list[list[Any]]]) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    matrix = np.empty((*angle.shape, 3, 3))
    for i, row in enumerate(rows(c, s)):
        for j, value in enumerate(row):
            matrix[..., i, j] = value
    return matrix


def _r1(a: np.ndarray) -> np.ndarray:
    return _frame(a, lambda c, s: [[1, 0, 0], [0, c, s], [0, -s, c]])


def _r2(a: np.ndarray) -> np.ndarray:
    return _frame(a, lambda c, s: [[c, 0, -s], [0, 1, 0], [s, 0, c]])


def _r3(a: np.ndarray) -> np.ndarray:
    return _frame(a, lambda c, s: [[c, s, 0], [-s, c, 0], [0, 0, 1]])


# -- the run ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Flight:
    """What an export needs of a run: its trajectory (a DataFrame, SI columns), its names, where and
    when it is placed."""

    trajectory: Any
    name: str
    scenario_id: str
    backend: str
    airframe: str
    controller: str
    origin: Origin
    start: dt.datetime

    def geodetic(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = self.trajectory
        return local_to_geodetic(self.origin, t["x_m"].to_numpy(), t["y_m"].to_numpy(), t["z_m"].to_numpy())

    def times(self) -> list[dt.datetime]:
        return [self.start + dt.timedelta(seconds=float(s)) for s in self.trajectory["t_s"].to_numpy()]


REQUIRED_COLUMNS: Final = ("t_s", "x_m", "y_m", "z_m")


def load_flight(
    run_dir: str | Path, *, origin: Origin | None = None, start: dt.datetime | None = None
) -> Flight:
    """The flight of run directory ``run_dir`` (``manifest.json`` and the trajectory, as ``soarlab run``
    writes them; a batch roll-out kept with ``--keep-logs`` has them too). ``start`` defaults to 12:00
    UTC on the day the manifest was written; ``origin`` to ``Origin()``."""
    from soarlab import runs

    run = Path(run_dir)
    if not run.is_dir():
        raise ParameterError(
            f"RUN {run}: not a directory; expected a run directory (soarlab runs lists them)"
        )
    manifest = _read_manifest(run)
    trajectory = runs.read_trajectory(run)
    missing = [c for c in REQUIRED_COLUMNS if c not in trajectory.columns]
    if missing:
        raise SoarlabError(
            f"{run}: the trajectory has no column {', '.join(missing)}; expected {REQUIRED_COLUMNS}"
        )
    if len(trajectory) == 0:
        raise SoarlabError(f"{run}: the trajectory has no rows; nothing to export")
    for column in REQUIRED_COLUMNS:
        values = trajectory[column].to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise SoarlabError(
                f"{run}: the trajectory's {column} is {values[bad[0]]} at row {bad[0]} "
                f"({bad.size} non-finite row(s)); expected finite values: the file is damaged"
            )
    scenario = manifest.get("scenario") if isinstance(manifest.get("scenario"), Mapping) else {}
    aircraft = scenario.get("aircraft") if isinstance(scenario.get("aircraft"), Mapping) else {}
    controller = scenario.get("controller") if isinstance(scenario.get("controller"), Mapping) else {}
    if start is None:
        written = dt.datetime.fromtimestamp((run / runs.MANIFEST).stat().st_mtime, dt.UTC)
        start = written.replace(hour=12, minute=0, second=0, microsecond=0)
    return Flight(
        trajectory=trajectory,
        name=run.name,
        scenario_id=str(manifest.get("scenario_id") or scenario.get("id") or run.name),
        backend=str(manifest.get("backend") or scenario.get("backend") or "unknown"),
        airframe=str(aircraft.get("airframe") or _default_airframe(manifest.get("backend"))),
        controller=str(controller.get("type") or "unknown"),
        origin=origin or Origin(),
        start=start,
    )


def _default_airframe(backend: Any) -> str:
    """The airframe a scenario without ``aircraft.airframe`` flew: its backend's default."""
    from soarlab.aircraft.registry import default_airframe

    try:
        return default_airframe(str(backend))
    except SoarlabError:
        return "unknown airframe"


def _read_manifest(run: Path) -> dict[str, Any]:
    import json

    path = run / "manifest.json"
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SoarlabError(f"{run}: no manifest.json; expected a soarlab run directory") from None
    except (OSError, ValueError) as error:
        raise SoarlabError(f"{path}: unreadable ({error})") from None
    if not isinstance(document, dict):
        raise SoarlabError(f"{path}: expected a JSON object, got {type(document).__name__}")
    return document


# -- writers ------------------------------------------------------------------------------------------


def write_csv(flight: Flight, file: IO[str]) -> None:
    import csv

    lat, lon, alt = flight.geodetic()
    columns = list(flight.trajectory.columns)
    writer = csv.writer(file, lineterminator="\n")
    writer.writerow(["time_utc", "latitude_deg", "longitude_deg", "altitude_m", *columns])
    values = flight.trajectory.to_numpy(dtype=float).tolist()
    for i, when in enumerate(flight.times()):
        writer.writerow(
            [_iso(when), repr(float(lat[i])), repr(float(lon[i])), repr(float(alt[i])), *map(repr, values[i])]
        )


def igc_fix_rows(t_s: np.ndarray) -> np.ndarray:
    """Indices of the rows kept as IGC fixes: per whole second of flight (t rounded), the row nearest it."""
    seconds = np.rint(t_s)
    keep: dict[float, int] = {}
    for i, (t, second) in enumerate(zip(t_s, seconds, strict=True)):
        best = keep.get(second)
        if best is None or abs(t - second) < abs(t_s[best] - second):
            keep[second] = i
    return np.asarray(sorted(keep.values()), dtype=int)


def write_igc(flight: Flight, file: IO[bytes]) -> None:
    from aerofiles.igc import Writer

    lat, lon, alt = flight.geodetic()
    t_s = flight.trajectory["t_s"].to_numpy()
    writer = Writer(file)
    writer.write_headers(
        {
            "manufacturer_code": IGC_MANUFACTURER,
            "logger_id": IGC_LOGGER_ID,
            "date": flight.start.date(),
            "fix_accuracy": 1,
            "pilot": f"soarlab {flight.controller}",
            "glider_type": f"{flight.airframe} ({flight.backend})",
            "glider_id": flight.scenario_id[:40],
            "firmware_version": __version__,
            "hardware_version": "simulation",
            "logger_type": f"soarlab,{__version__}",
            "gps_receiver": "none (simulated flight)",
            "pressure_sensor": "none (geodetic altitude)",
        }
    )
    writer.write_comment(IGC_MANUFACTURER, f"soarlab run {flight.name}, origin {flight.origin}")
    for i in igc_fix_rows(t_s):
        when = flight.start + dt.timedelta(seconds=float(np.rint(t_s[i])))
        altitude = round(float(alt[i]))
        writer.write_fix(
            when.time(),
            latitude=_milliminutes(float(lat[i])),
            longitude=_milliminutes(float(lon[i])),
            valid=True,
            pressure_alt=altitude,
            gps_alt=altitude,
        )


def _milliminutes(degrees: float) -> float:
    """``degrees`` rounded to IGC's resolution, a thousandth of a minute, before aerofiles formats it (a
    value just under a whole degree then carries into the degree, not into a 60.000th minute)."""
    return round(degrees * 60000.0) / 60000.0


def write_kml(flight: Flight, file: IO[str]) -> None:
    import simplekml

    lat, lon, alt = flight.geodetic()
    coordinates = list(zip(lon.tolist(), lat.tolist(), alt.tolist(), strict=True))
    kml = simplekml.Kml(name=f"soarlab {flight.name}")
    kml.document.description = (
        f"{flight.scenario_id} on {flight.backend} ({flight.airframe}), controller {flight.controller}; "
        f"local origin {flight.origin}; soarlab {__version__}"
    )
    track = kml.newgxtrack(name=f"{flight.name} (track)", altitudemode=simplekml.AltitudeMode.absolute)
    track.newwhen([_iso(when) for when in flight.times()])
    track.newgxcoord(coordinates)
    track.style.linestyle.width = 2
    path = kml.newlinestring(name=f"{flight.name} (path)", coords=coordinates)
    path.altitudemode = simplekml.AltitudeMode.absolute
    path.style.linestyle.width = 2
    path.style.linestyle.color = simplekml.Color.red
    file.write(kml.kml())


def write_acmi(flight: Flight, file: IO[str]) -> None:
    t = flight.trajectory
    lat, lon, alt = flight.geodetic()
    columns = {
        name: t[name].to_numpy() for name in ("chi_rad", "gamma_rad", "mu_rad", "alpha_rad", "beta_rad")
    }
    roll, pitch, yaw = euler_angles_deg(
        columns["chi_rad"], columns["gamma_rad"], columns["mu_rad"], columns["alpha_rad"], columns["beta_rad"]
    )
    airspeed = t["airspeed_mps"].to_numpy() if "airspeed_mps" in t else np.full(len(t), np.nan)
    alpha_deg, beta_deg = np.degrees(columns["alpha_rad"]), np.degrees(columns["beta_rad"])
    reference_lat, reference_lon = flight.origin.latitude_deg, flight.origin.longitude_deg
    file.write("FileType=text/acmi/tacview\nFileVersion=2.2\n")
    file.write(f"0,ReferenceTime={flight.start.strftime('%Y-%m-%dT%H:%M:%SZ')}\n")
    file.write(f"0,ReferenceLongitude={reference_lon!r}\n0,ReferenceLatitude={reference_lat!r}\n")
    file.write(f"0,DataSource=soarlab {__version__}\n")
    file.write(f"0,Title={_acmi_text(f'{flight.scenario_id} ({flight.name})')}\n")
    file.write(f"0,Comments={_acmi_text(f'local frame origin {flight.origin}, x north, y east, z up')}\n")
    d_lon = (lon - reference_lon + 180.0) % 360.0 - 180.0
    for i, t_s in enumerate(t["t_s"].to_numpy()):
        file.write(f"#{t_s:.3f}\n")
        position = f"{d_lon[i]:.9f}|{lat[i] - reference_lat:.9f}|{alt[i]:.3f}"
        fields = [f"T={position}|{roll[i]:.4f}|{pitch[i]:.4f}|{yaw[i]:.4f}"]
        if math.isfinite(airspeed[i]):
            fields.append(f"TAS={airspeed[i]:.3f}")
        fields += [f"AOA={alpha_deg[i]:.4f}", f"AOS={beta_deg[i]:.4f}"]
        if i == 0:
            fields += [
                "Type=Air+FixedWing",
                f"Name={_acmi_text(flight.airframe)}",
                f"Pilot={_acmi_text('soarlab ' + flight.controller)}",
            ]
        file.write(f"{ACMI_OBJECT_ID},{','.join(fields)}\n")


def _acmi_text(text: str) -> str:
    """An ACMI property value: commas escaped with a backslash, no line breaks."""
    return " ".join(str(text).split()).replace(",", "\\,")


def _iso(when: dt.datetime) -> str:
    return when.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


WRITERS: Final = {
    "csv": (write_csv, "w"),
    "igc": (write_igc, "wb"),
    "kml": (write_kml, "w"),
    "acmi": (write_acmi, "w"),
}


def export(flight: Flight, fmt: str, out_path: str | Path, *, overwrite: bool = False) -> Path:
    """Write ``flight`` as ``fmt`` to ``out_path`` (through a temporary file and a rename, so a file at
    that name is always complete). An existing file is refused unless ``overwrite``."""
    if fmt not in WRITERS:
        raise ParameterError(f"--format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    path = Path(out_path)
    if path.is_dir():
        raise ParameterError(f"--out {path}: is a directory; expected a file name")
    if path.exists() and not overwrite:
        raise ParameterError(
            f"--out {path}: already exists; pass --overwrite to replace it or choose another --out"
        )
    from soarlab.runs import make_out_dir

    make_out_dir(path.parent)
    write, mode = WRITERS[fmt]
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, mode, **({} if "b" in mode else {"encoding": "utf-8", "newline": ""})) as file:
            write(flight, file)
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise
    return path
