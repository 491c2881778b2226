"""``soarlab export``: each format read back by a parser that is not soarlab's, fixes matched in numbers.

The flight is a synthetic run directory: a climbing right-hand circle of radius R at V, logged at
20 Hz, whose every position and angle is known in closed form. The mapping to latitude and longitude
is checked against an independent construction (geodetic -> Earth-centred Cartesian, the textbook
WGS-84 formulas): the Cartesian distance from the origin must be the local distance, to the
tangent-plane error d^2 / (2 R_earth) stated in the module.
"""

from __future__ import annotations

import csv
import datetime as dt
import io
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from aerofiles.igc import Reader

from soarlab import runs
from soarlab.cli import main
from soarlab.report import flight_export as fe

RATE_HZ = 20.0
DURATION_S = 30.0
RADIUS_M = 80.0
V_MPS = 15.0
CLIMB_MPS = 0.8
ALPHA_RAD = math.radians(4.0)
BETA_RAD = math.radians(1.5)
START = dt.datetime(2025, 7, 14, 10, 30, 0, tzinfo=dt.UTC)
COLUMNS = (
    "t_s", "x_m", "y_m", "z_m", "V_mps", "gamma_rad", "chi_rad",
    "alpha_rad", "beta_rad", "mu_rad", "airspeed_mps",
)  # fmt: skip


def helix() -> dict[str, np.ndarray]:
    """A circle flown clockwise seen from above (a right turn), starting north-bound at the origin."""
    t = np.arange(0.0, DURATION_S + 0.5 / RATE_HZ, 1.0 / RATE_HZ)
    omega = V_MPS / RADIUS_M
    chi = omega * t
    gamma = math.asin(CLIMB_MPS / V_MPS)
    mu = math.atan(V_MPS**2 / (9.81 * RADIUS_M))
    return {
        "t_s": t,
        "x_m": RADIUS_M * np.sin(chi),
        "y_m": RADIUS_M * (1.0 - np.cos(chi)),
        "z_m": 250.0 + CLIMB_MPS * t,
        "V_mps": np.full_like(t, V_MPS),
        "gamma_rad": np.full_like(t, gamma),
        "chi_rad": np.remainder(chi + math.pi, 2 * math.pi) - math.pi,
        "alpha_rad": np.full_like(t, ALPHA_RAD),
        "beta_rad": np.full_like(t, BETA_RAD),
        "mu_rad": np.full_like(t, mu),
        "airspeed_mps": np.full_like(t, V_MPS),
    }


def write_run(directory: Path, columns: dict[str, np.ndarray]) -> Path:
    """A run directory as ``soarlab run`` leaves it, holding ``columns`` as its trajectory."""
    directory.mkdir()
    writer = runs.TableWriter(directory / "trajectory", COLUMNS)
    for row in zip(*(columns[name] for name in COLUMNS), strict=True):
        writer.append(row)
    writer.close()
    scenario = {"id": "helix", "seed": 3, "backend": "pointmass", "controller": {"type": "fixed_bank"}}
    runs.atomic_write_json(directory / runs.MANIFEST, runs.manifest(scenario, status="complete"))
    return directory


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    return write_run(tmp_path_factory.mktemp("export") / "helix-pointmass-seed3", helix())


def ecef_m(latitude_deg, longitude_deg, altitude_m):
    """Earth-centred, Earth-fixed Cartesian coordinates of WGS-84 geodetic ones (the textbook formula)."""
    lat, lon = np.radians(latitude_deg), np.radians(longitude_deg)
    n = fe.WGS84_A_M / np.sqrt(1.0 - fe.WGS84_E2 * np.sin(lat) ** 2)
    return np.stack(
        [
            (n + altitude_m) * np.cos(lat) * np.cos(lon),
            (n + altitude_m) * np.cos(lat) * np.sin(lon),
            (n * (1.0 - fe.WGS84_E2) + altitude_m) * np.sin(lat),
        ],
        axis=-1,
    )


@pytest.mark.parametrize(
    "origin", [fe.Origin(), fe.Origin(-33.9, 151.2, 40.0), fe.Origin(60.0, 179.9995, 0.0)]
)
def test_local_offsets_are_the_same_distances_on_the_earth(origin):
    """1 km north, east and diagonally: the Earth-centred distance to the origin is the local distance
    within d^2 / (2 R) (R >= 6.3e6 m: 0.08 m at 1 km), and the direction is north or east."""
    offsets = np.array([[1000.0, 0.0], [0.0, 1000.0], [-707.1, 707.1], [250.0, -400.0]])
    lat, lon, alt = fe.local_to_geodetic(origin, offsets[:, 0], offsets[:, 1], np.zeros(len(offsets)))
    assert np.all(np.abs(lon) <= 180.0)
    chord = np.linalg.norm(
        ecef_m(lat, lon, alt) - ecef_m(origin.latitude_deg, origin.longitude_deg, origin.altitude_m), axis=1
    )
    distance = np.hypot(offsets[:, 0], offsets[:, 1])
    assert np.all(np.abs(chord - distance) <= distance**2 / (2 * 6.3e6))
    assert lat[0] > origin.latitude_deg and math.isclose(lon[0], origin.longitude_deg, abs_tol=1e-12)
    assert math.isclose(lat[1], origin.latitude_deg, abs_tol=1e-12)
    assert np.all(alt == origin.altitude_m)


def test_the_radii_of_curvature_at_45_degrees():
    """M = a (1 - e^2) / w^1.5 and N = a / w^0.5 with w = 1 - e^2 / 2 at 45 deg (sin^2 = 1/2)."""
    m_m, n_m = fe.radii_of_curvature_m(45.0)
    w = 1.0 - fe.WGS84_E2 / 2.0
    assert math.isclose(m_m, 6378137.0 * (1.0 - fe.WGS84_E2) / w**1.5, rel_tol=1e-15)
    assert math.isclose(n_m, 6378137.0 / math.sqrt(w), rel_tol=1e-15)
    assert round(m_m, 1) == 6367381.8 and round(n_m, 1) == 6388838.3


def _ned(v_neu: np.ndarray) -> np.ndarray:
    return np.array([v_neu[0], v_neu[1], -v_neu[2]])


@pytest.mark.parametrize(
    ("chi_deg", "gamma_deg", "mu_deg", "alpha_deg", "beta_deg"),
    [(0, 0, 0, 0, 0), (30, -3, 0, 5, 0), (200, 4, 35, 6, -2), (-60, 10, -50, 2, 7), (90, 0, 90, 5, 0)],
)
def test_euler_angles_orient_the_airframe_as_the_point_mass_states(
    chi_deg, gamma_deg, mu_deg, alpha_deg, beta_deg
):
    """The body axes built from (roll, pitch, yaw) with the textbook 3-2-1 matrix must hold the inertial
    velocity at body components (cos a cos b, sin b, sin a cos b) and the wind-axis right wing
    ``cos mu e_chi - sin mu e_gamma`` where ``soarlab.aircraft.point_mass`` states them."""
    chi, gamma, mu, alpha, beta = (math.radians(v) for v in (chi_deg, gamma_deg, mu_deg, alpha_deg, beta_deg))
    roll, pitch, yaw = (math.radians(float(v)) for v in fe.euler_angles_deg(chi, gamma, mu, alpha, beta))
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    body_from_ned = np.array(
        [
            [cp * cy, cp * sy, -sp],
            [sr * sp * cy - cr * sy, sr * sp * sy + cr * cy, sr * cp],
            [cr * sp * cy + sr * sy, cr * sp * sy - sr * cy, cr * cp],
        ]
    )
    e_v = _ned(np.array([math.cos(gamma) * math.cos(chi), math.cos(gamma) * math.sin(chi), math.sin(gamma)]))
    e_gamma = _ned(
        np.array([-math.sin(gamma) * math.cos(chi), -math.sin(gamma) * math.sin(chi), math.cos(gamma)])
    )
    e_chi = _ned(np.array([-math.sin(chi), math.cos(chi), 0.0]))
    y_wind = math.cos(mu) * e_chi - math.sin(mu) * e_gamma
    expected_v = [math.cos(alpha) * math.cos(beta), math.sin(beta), math.sin(alpha) * math.cos(beta)]
    expected_y = [-math.cos(alpha) * math.sin(beta), math.cos(beta), -math.sin(alpha) * math.sin(beta)]
    assert np.allclose(body_from_ned @ e_v, expected_v, atol=1e-12)
    assert np.allclose(body_from_ned @ y_wind, expected_y, atol=1e-12)


def test_wings_level_and_banked_special_cases():
    roll, pitch, yaw = fe.euler_angles_deg(math.radians(30), math.radians(-3), 0.0, math.radians(5), 0.0)
    assert np.allclose([roll, pitch, yaw], [0.0, 2.0, 30.0], atol=1e-12)
    # Banked 90 deg right, heading north: the alpha tilts the nose east, a yaw of alpha.
    roll, pitch, yaw = fe.euler_angles_deg(0.0, 0.0, math.radians(90), math.radians(5), 0.0)
    assert np.allclose([roll, pitch, yaw], [90.0, 0.0, 5.0], atol=1e-12)


ORIGIN = fe.Origin(46.5, 7.25, 500.0)


def _flight(run_dir):
    return fe.load_flight(run_dir, origin=ORIGIN, start=START)


def test_igc_read_back_by_aerofiles_has_one_fix_a_second_at_the_logged_positions(run_dir, tmp_path):
    flight = _flight(run_dir)
    path = fe.export(flight, "igc", tmp_path / "f.igc")
    with open(path) as file:
        parsed = Reader().read(file)
    fixes = parsed["fix_records"][1]
    assert parsed["header"][1]["utc_date"] == START.date()
    assert len(fixes) == int(DURATION_S) + 1
    columns = helix()
    lat, lon, alt = fe.local_to_geodetic(flight.origin, columns["x_m"], columns["y_m"], columns["z_m"])
    rows = np.arange(0, len(columns["t_s"]), int(RATE_HZ))  # the rows at whole seconds
    half_milliminute_deg = 0.5 / 60000.0
    for second, (fix, row) in enumerate(zip(fixes, rows, strict=True)):
        assert fix["datetime"] == START + dt.timedelta(seconds=second)
        assert abs(fix["lat"] - lat[row]) <= half_milliminute_deg + 1e-12
        assert abs(fix["lon"] - lon[row]) <= half_milliminute_deg + 1e-12
        assert fix["gps_alt"] == round(alt[row]) and fix["pressure_alt"] == round(alt[row])
        assert fix["validity"] == "A"


def test_igc_fix_rows_keep_the_row_nearest_each_second():
    t = np.array([0.0, 0.3, 0.6, 0.95, 1.4, 2.1, 2.4])  # rounded: 0 0 1 1 1 2 2
    assert fe.igc_fix_rows(t).tolist() == [0, 3, 5]


def test_kml_parsed_as_xml_holds_every_row_with_its_time(run_dir, tmp_path):
    flight = _flight(run_dir)
    path = fe.export(flight, "kml", tmp_path / "f.kml")
    root = ET.parse(path).getroot()
    ns = {"k": "http://www.opengis.net/kml/2.2", "gx": "http://www.google.com/kml/ext/2.2"}
    whens = [e.text for e in root.iterfind(".//gx:Track/k:when", ns)]
    coords = np.array([[float(v) for v in e.text.split()] for e in root.iterfind(".//gx:Track/gx:coord", ns)])
    line = root.find(".//k:LineString/k:coordinates", ns).text.split()
    path_coords = np.array([[float(v) for v in point.split(",")] for point in line])
    columns = helix()
    lat, lon, alt = fe.local_to_geodetic(flight.origin, columns["x_m"], columns["y_m"], columns["z_m"])
    expected = np.column_stack([lon, lat, alt])
    assert len(whens) == len(columns["t_s"])
    assert whens[0] == "2025-07-14T10:30:00.000Z" and whens[21] == "2025-07-14T10:30:01.050Z"
    assert np.allclose(coords, expected, rtol=0.0, atol=1e-9)
    assert np.allclose(path_coords, expected, rtol=0.0, atol=1e-9)
    assert root.find(".//k:LineString/k:altitudeMode", ns).text == "absolute"


def parse_acmi(text: str) -> tuple[dict[str, str], list[tuple[float, dict[str, str]]]]:
    """A reader of the ACMI 2.2 text format as Tacview documents it: two header lines, ``0,Key=Value``
    global properties, ``#seconds`` frames and ``id,Key=Value,...`` object lines (commas escaped by
    backslashes)."""
    lines = text.split("\n")
    assert lines[0] == "FileType=text/acmi/tacview" and lines[1] == "FileVersion=2.2"
    globals_: dict[str, str] = {}
    frames: list[tuple[float, dict[str, str]]] = []
    for line in lines[2:]:
        if not line:
            continue
        if line.startswith("#"):
            frames.append((float(line[1:]), {}))
            continue
        object_id, _, rest = line.partition(",")
        fields = [f.replace("\0", ",") for f in rest.replace("\\,", "\0").split(",")]
        properties = dict(field.split("=", 1) for field in fields)
        if object_id == "0":
            globals_.update(properties)
        else:
            assert object_id == fe.ACMI_OBJECT_ID
            frames[-1][1].update(properties)
    return globals_, frames


def test_acmi_frames_carry_position_and_attitude(run_dir, tmp_path):
    flight = _flight(run_dir)
    path = fe.export(flight, "acmi", tmp_path / "f.acmi")
    globals_, frames = parse_acmi(path.read_text(encoding="utf-8"))
    assert globals_["ReferenceTime"] == "2025-07-14T10:30:00Z"
    reference_lon, reference_lat = float(globals_["ReferenceLongitude"]), float(globals_["ReferenceLatitude"])
    assert (reference_lat, reference_lon) == (46.5, 7.25)
    assert "46.5\\,7.25\\,500" not in globals_["Comments"] and "46.5,7.25,500" in globals_["Comments"]
    columns = helix()
    lat, lon, alt = fe.local_to_geodetic(flight.origin, columns["x_m"], columns["y_m"], columns["z_m"])
    roll, pitch, yaw = fe.euler_angles_deg(
        columns["chi_rad"], columns["gamma_rad"], columns["mu_rad"], columns["alpha_rad"], columns["beta_rad"]
    )
    assert len(frames) == len(columns["t_s"])
    assert frames[0][1]["Type"] == "Air+FixedWing" and frames[0][1]["Pilot"] == "soarlab fixed_bank"
    for i, (t_s, properties) in enumerate(frames):
        assert abs(t_s - columns["t_s"][i]) <= 5e-4
        values = [float(v) for v in properties["T"].split("|")]
        assert len(values) == 6
        assert (
            abs(reference_lon + values[0] - lon[i]) <= 5e-10
            and abs(reference_lat + values[1] - lat[i]) <= 5e-10
        )
        assert abs(values[2] - alt[i]) <= 5e-4
        assert np.allclose(values[3:], [roll[i], pitch[i], yaw[i]], atol=5e-5)
        assert abs(float(properties["AOA"]) - 4.0) <= 5e-5 and abs(float(properties["AOS"]) - 1.5) <= 5e-5
    # A steady right turn: a constant right bank, yaw advancing at V / R.
    assert all(float(p["T"].split("|")[3]) > 0 for _, p in frames)


def test_csv_has_geodetic_columns_and_every_logged_value_exactly(run_dir, tmp_path):
    flight = _flight(run_dir)
    path = fe.export(flight, "csv", tmp_path / "f.csv")
    rows = list(csv.DictReader(io.StringIO(path.read_text(encoding="utf-8"))))
    columns = helix()
    lat, lon, alt = fe.local_to_geodetic(flight.origin, columns["x_m"], columns["y_m"], columns["z_m"])
    assert len(rows) == len(columns["t_s"])
    for i, row in enumerate(rows):
        assert float(row["latitude_deg"]) == lat[i] and float(row["longitude_deg"]) == lon[i]
        assert float(row["altitude_m"]) == alt[i]
        for name in COLUMNS:
            assert float(row[name]) == columns[name][i]
    assert rows[20]["time_utc"] == "2025-07-14T10:30:01.000Z"


def test_command_writes_each_format_refuses_to_overwrite_and_names_bad_options(run_dir, capsys):
    for fmt in fe.FORMATS:
        assert main(["export", str(run_dir), "--format", fmt, "--start", "2025-07-14T10:30:00"]) == 0
        out = run_dir / "export" / f"{run_dir.name}.{fmt}"
        assert out.is_file()
        assert capsys.readouterr().out.strip().endswith(f"-> {out}")
    igc = run_dir / "export" / f"{run_dir.name}.igc"
    before = igc.read_bytes()
    assert main(["export", str(run_dir), "--format", "igc", "--origin", "10,20"]) == 2
    assert "already exists; pass --overwrite" in capsys.readouterr().err
    assert igc.read_bytes() == before
    assert main(["export", str(run_dir), "--format", "igc", "--origin", "10,20", "--overwrite"]) == 0
    assert igc.read_bytes() != before
    capsys.readouterr()
    assert main(["export", str(run_dir), "--format", "kml", "--origin", "95,0", "--out", "x.kml"]) == 2
    assert "--origin: latitude must be a number in [-89, 89], got 95.0" in capsys.readouterr().err
    assert main(["export", str(run_dir), "--format", "kml", "--origin", "north", "--out", "x.kml"]) == 2
    assert "--origin: expected LAT,LON or LAT,LON,ALT" in capsys.readouterr().err
    assert main(["export", str(run_dir), "--format", "kml", "--start", "noon", "--out", "x.kml"]) == 2
    assert "--start: expected a UTC date and time" in capsys.readouterr().err
    assert main(["export", str(run_dir / "export"), "--format", "kml"]) == 2
    assert "no manifest.json" in capsys.readouterr().err
    assert not Path("x.kml").exists()


@pytest.mark.parametrize(("column", "value"), [("t_s", math.nan), ("x_m", math.inf), ("z_m", -math.inf)])
def test_a_non_finite_logged_value_is_an_error_naming_its_column_and_row(tmp_path, capsys, column, value):
    """A trajectory the engine wrote is finite (a non-finite state ends the flight first), so a NaN or
    an infinity means a damaged file: every format refuses it by name, before writing anything."""
    columns = helix()
    columns[column] = columns[column].copy()
    columns[column][7] = value
    directory = write_run(tmp_path / "damaged", columns)
    for fmt in fe.FORMATS:
        assert main(["export", str(directory), "--format", fmt]) == 2
        err = capsys.readouterr().err
        assert f"the trajectory's {column} is {value} at row 7 (1 non-finite row(s))" in err
        assert not (directory / "export").exists()
