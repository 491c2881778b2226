"""The JSBSim twin of the Beeler point-mass glider, written from ``BeelerAirframe`` so the numbers
cannot drift (MODELS.md §3).

The twin's *forces* are exactly the point mass's: lift ``CL = CLalpha (alpha - alpha0)``, side force
``CC = CCbeta beta`` opposing the sideslip, and the drag polar
``CD = CD0 + CdL (CL - CLmin)^2 + (CL^2 + CC^2 S/S_V) / (pi e AR)``, all of the air-relative angles, in
JSBSim's wind axes (drag along -va, lift in the body x-z plane). Nothing else makes a force: the control
surfaces and the rotation rates only make moments, so a steady flight held at (alpha, beta, mu) is the
point mass's steady flight. The moments, which the point mass does not have, come from textbook
estimates on the same geometry; each is derived in ``twin_derivatives``.

Run ``python -m soarlab.aircraft.jsbsim.twin`` to (re)write ``aircraft/beeler_glider/beeler_glider.xml``,
or with ``--check`` to fail if the file differs from what the airframe gives.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from soarlab.aircraft.airframes import BeelerAirframe, get_airframe
from soarlab.units import RAD_PER_DEG

REPO_AIRCRAFT_DIR = Path(__file__).resolve().parents[3] / "aircraft"
"""Where the repository's JSBSim models live (one folder per model)."""

# Assumptions the moments rest on (the point mass needs none of them).
TAIL_EFFICIENCY = 0.9
"""Dynamic-pressure ratio at the horizontal tail, eta (Nelson 1998, §2.4: 0.8-1.0)."""
STATIC_MARGIN = 0.10
"""(h_n - h) / c, usual for sailplanes (5-15 %)."""
DIHEDRAL_RAD = 3.0 * RAD_PER_DEG
FIN_HEIGHT_PER_SPAN = 0.065
"""Height of the fin's centre of pressure above the roll axis, over the span (about 0.1 m here)."""
ELEVATOR_TAU = 0.55
"""Elevator effectiveness d(alpha_t)/d(delta_e) for a 35 % chord elevator (Nelson 1998, fig. 2.21)."""
RUDDER_TAU = 0.5
AILERON_TAU = 0.4
"""Effectiveness of a 25 % chord aileron."""
AILERON_SPAN_STATIONS = (0.5, 0.95)
"""Inner and outer aileron edges as fractions of the half span."""
ADVERSE_YAW_K = -0.15
"""Adverse yaw of the ailerons, Cn_da = 2 K CL Cl_da with K about -0.15 (Nelson 1998, ch. 2, aileron yaw)."""
SURFACE_LIMIT_RAD = 20.0 * RAD_PER_DEG
GRADIENT_ROLL_RATE = "soarlab/gradient-roll-rate-rad_sec"
"""The air roll rate equivalent to the spanwise updraft gradient at the wings
(``soarlab.control.cues.gradient_roll_rate_radps``), written by the backend before each step; the
model's external rolling moment is ``q S b Cl_p (b / 2V) p`` of it, the roll damping's at that rate."""

# Mass build-up (fractions of the total mass), for the inertias.
WING_MASS_FRACTION = 0.35
TAIL_MASS_FRACTION = 0.05
FUSELAGE_MASS_FRACTION = 0.20
"""The rest (payload, battery, servos) sits at the centre of gravity."""
FUSELAGE_NOSE_PER_TAIL_ARM = 0.6
"""The fuselage runs from 0.6 l_t ahead of the CG to the tail, l_t behind it."""


@dataclass(frozen=True)
class TwinDerivatives:
    """Stability and control derivatives, per radian; rates nondimensional as JSBSim uses them
    (p b / 2V, q c / 2V, r b / 2V). Those that scale with CL are stored per unit CL."""

    tail_lift_slope_per_rad: float
    downwash_slope: float
    Cm0: float
    Cm_alpha: float
    Cm_q: float
    Cm_alphadot: float
    Cm_de: float
    Cl_beta: float
    Cl_p: float
    Cl_r_per_CL: float
    Cl_da: float
    Cn_beta: float
    Cn_r: float
    Cn_p_per_CL: float
    Cn_da_per_CL: float
    Cn_dr: float


@dataclass(frozen=True)
class TwinInertia:
    """Mass and principal moments of inertia about the centre of gravity (body axes, Ixz = 0)."""

    mass_kg: float
    Ixx_kgm2: float
    Iyy_kgm2: float
    Izz_kgm2: float


def finite_wing_slope(section_slope_per_rad: float, oswald: float, aspect_ratio: float) -> float:
    """Lift slope of a finite surface, a0 / (1 + a0 / (pi e AR)) (MODELS.md §3)."""
    return section_slope_per_rad / (1.0 + section_slope_per_rad / (math.pi * oswald * aspect_ratio))


def twin_derivatives(airframe: BeelerAirframe) -> TwinDerivatives:
    """Textbook estimates on the Beeler geometry (MODELS.md §3's tail arm, volumes and fin aspect ratio).

    Sources: Nelson, *Flight Stability and Automatic Control* (1998), ch. 2-5 (tail contributions
    to Cm_alpha, Cm_q, Cm_alphadot, Cn_beta, Cn_r, control power); Etkin & Reid, *Dynamics of Flight*
    (1996), strip theory for an untapered wing (Cl_p = -CLalpha/6, Cl_r = CL/3, Cn_p = -CL/8,
    Cl_beta = -CLalpha Gamma/4, Cl_da = CLalpha tau (eta2^2 - eta1^2)/4). The horizontal tail is taken
    with the fin's aspect ratio AR/2 (Beeler gives only the fin's).
    """
    a0 = airframe.section_lift_slope_per_deg / RAD_PER_DEG
    CLa = airframe.CLalpha_per_rad
    tail_slope = finite_wing_slope(a0, airframe.oswald, airframe.fin_aspect_ratio)
    downwash = 2.0 * CLa / (math.pi * airframe.aspect_ratio)
    V_H = airframe.horizontal_tail_volume
    lt_over_c = airframe.tail_arm_m / airframe.chord_m
    lt_over_b = airframe.tail_arm_per_span

    Cm_alpha = -STATIC_MARGIN * CLa
    Cm_q = -2.0 * TAIL_EFFICIENCY * V_H * tail_slope * lt_over_c
    # The side-force slope of the point mass is the fin's lift: its moment about the CG is Cn_beta.
    Cn_beta = airframe.CCbeta_per_rad * lt_over_b
    Cl_beta = -CLa * DIHEDRAL_RAD / 4.0 - airframe.CCbeta_per_rad * FIN_HEIGHT_PER_SPAN
    eta1, eta2 = AILERON_SPAN_STATIONS
    Cl_da = CLa * AILERON_TAU * (eta2 * eta2 - eta1 * eta1) / 4.0
    return TwinDerivatives(
        tail_lift_slope_per_rad=tail_slope,
        downwash_slope=downwash,
        # Trimmed with the elevator neutral at the best-glide angle of attack.
        Cm0=-Cm_alpha * airframe.best_glide_alpha_rad(),
        Cm_alpha=Cm_alpha,
        Cm_q=Cm_q,
        Cm_alphadot=Cm_q * downwash,
        Cm_de=-TAIL_EFFICIENCY * V_H * tail_slope * ELEVATOR_TAU,
        Cl_beta=Cl_beta,
        Cl_p=-CLa / 6.0,
        Cl_r_per_CL=1.0 / 3.0,
        Cl_da=Cl_da,
        Cn_beta=Cn_beta,
        Cn_r=-2.0 * Cn_beta * lt_over_b - airframe.CD0 / 4.0,
        Cn_p_per_CL=-1.0 / 8.0,
        Cn_da_per_CL=2.0 * ADVERSE_YAW_K * Cl_da,
        Cn_dr=-Cn_beta * RUDDER_TAU,
    )


def twin_inertia(airframe: BeelerAirframe) -> TwinInertia:
    """Component build-up: the wing a uniform plate of span b and chord c, the tail surfaces a point
    mass at the tail arm, the fuselage a uniform rod, the rest a point mass at the CG."""
    m, b, c, lt = airframe.mass_kg, airframe.span_m, airframe.chord_m, airframe.tail_arm_m
    m_wing, m_tail, m_fus = WING_MASS_FRACTION * m, TAIL_MASS_FRACTION * m, FUSELAGE_MASS_FRACTION * m
    length = (1.0 + FUSELAGE_NOSE_PER_TAIL_ARM) * lt
    offset = 0.5 * (1.0 - FUSELAGE_NOSE_PER_TAIL_ARM) * lt
    fuselage = m_fus * (length * length / 12.0 + offset * offset)
    tail = m_tail * lt * lt
    return TwinInertia(
        mass_kg=m,
        Ixx_kgm2=m_wing * b * b / 12.0,
        Iyy_kgm2=m_wing * c * c / 12.0 + tail + fuselage,
        Izz_kgm2=m_wing * (b * b + c * c) / 12.0 + tail + fuselage,
    )


def _g(value: float) -> str:
    return f"{value:.10g}"


def _product(*terms: str) -> str:
    return "<product>" + "".join(terms) + "</product>"


def _p(name: str) -> str:
    return f"<property>{name}</property>"


def _v(value: float) -> str:
    return f"<value>{_g(value)}</value>"


def _function(name: str, description: str, body: str, indent: str = "      ") -> str:
    return (
        f'{indent}<function name="{name}">\n'
        f"{indent}  <description>{description}</description>\n"
        f"{indent}  {body}\n"
        f"{indent}</function>\n"
    )


def _moment(name: str, description: str, length: str, *terms: str) -> str:
    return _function(
        name, description, _product(_p("aero/qbar-psf"), _p("metrics/Sw-sqft"), _p(length), *terms)
    )


def twin_xml(airframe: BeelerAirframe) -> str:
    """The JSBSim model of ``airframe`` as XML text (SI units, converted by JSBSim on load)."""
    d = twin_derivatives(airframe)
    inertia = twin_inertia(airframe)
    S, b, c = airframe.wing_area_m2, airframe.span_m, airframe.chord_m
    S_over_SV = S / airframe.vertical_tail_area_m2
    k = airframe.induced_k
    lt = airframe.tail_arm_m
    cg_x = FUSELAGE_NOSE_PER_TAIL_ARM * lt
    limit = SURFACE_LIMIT_RAD

    def contact(name: str, x: float, y: float, z: float) -> str:
        return (
            f'    <contact type="STRUCTURE" name="{name}">\n'
            f'      <location unit="M"> <x>{_g(x)}</x> <y>{_g(y)}</y> <z>{_g(z)}</z> </location>\n'
            "      <static_friction>0.8</static_friction>\n"
            "      <dynamic_friction>0.5</dynamic_friction>\n"
            '      <spring_coeff unit="N/M">500</spring_coeff>\n'
            '      <damping_coeff unit="N/M/SEC">50</damping_coeff>\n'
            "    </contact>\n"
        )

    def surface(channel: str, command: str, outputs: Sequence[tuple[str, str, str]]) -> str:
        scales = "".join(
            f'      <aerosurface_scale name="{label}">\n'
            f"        <input>{sign}{command}</input>\n"
            f"        <range> <min>{_g(-limit)}</min> <max>{_g(limit)}</max> </range>\n"
            f"        <output>{output}</output>\n"
            "      </aerosurface_scale>\n"
            for label, output, sign in outputs
        )
        return f'    <channel name="{channel}">\n{scales}    </channel>\n'

    pitch_channel = surface("Pitch", "fcs/elevator-cmd-norm", [("Elevator", "fcs/elevator-pos-rad", "")])
    roll_channel = surface(
        "Roll",
        "fcs/aileron-cmd-norm",
        [
            ("Left aileron", "fcs/left-aileron-pos-rad", ""),
            ("Right aileron", "fcs/right-aileron-pos-rad", "-"),
        ],
    )
    yaw_channel = surface("Yaw", "fcs/rudder-cmd-norm", [("Rudder", "fcs/rudder-pos-rad", "")])

    CL, CC = "aero/beeler/CL", "aero/beeler/CC"
    aero = (
        _function(
            CL,
            "Lift coefficient, CLalpha (alpha_w - alpha0) (MODELS.md 3)",
            _product(
                _v(airframe.CLalpha_per_rad), f"<sum>{_p('aero/alpha-rad')}{_v(-airframe.alpha0_rad)}</sum>"
            ),
            "    ",
        )
        + _function(
            CC,
            "Side-force coefficient magnitude, CCbeta beta_w (MODELS.md 3); the force opposes beta",
            _product(_v(airframe.CCbeta_per_rad), _p("aero/beta-rad")),
            "    ",
        )
        + _function(
            "aero/beeler/CD",
            "Drag polar CD0 + CdL (CL - CLmin)^2 + (CL^2 + CC^2 S/S_V) / (pi e AR) (MODELS.md 3)",
            "<sum>"
            + _v(airframe.CD0)
            + _product(
                _v(airframe.CdL), f"<pow><difference>{_p(CL)}{_v(airframe.CLmin)}</difference>{_v(2)}</pow>"
            )
            + _product(_v(k), f"<pow>{_p(CL)}{_v(2)}</pow>")
            + _product(_v(k * S_over_SV), f"<pow>{_p(CC)}{_v(2)}</pow>")
            + "</sum>",
            "    ",
        )
    )
    qS = (_p("aero/qbar-psf"), _p("metrics/Sw-sqft"))
    drag = _function("aero/force/drag", "Drag, q S CD", _product(*qS, _p("aero/beeler/CD")))
    side = _function("aero/force/side", "Side force, -q S CC", _product(*qS, _p(CC), _v(-1.0)))
    lift = _function("aero/force/lift", "Lift, q S CL", _product(*qS, _p(CL)))
    # (name, description, rate or angle properties, coefficient) per axis, each times q S (b or c).
    p_hat = ("aero/bi2vel", "velocities/p-aero-rad_sec")
    q_hat = ("aero/ci2vel", "velocities/q-aero-rad_sec")
    r_hat = ("aero/bi2vel", "velocities/r-aero-rad_sec")
    aileron = ("fcs/left-aileron-pos-rad",)
    roll_terms = [
        ("Cl_beta", "Dihedral effect and fin height", ("aero/beta-rad",), d.Cl_beta),
        ("Cl_p", "Roll damping, -CLalpha/6", p_hat, d.Cl_p),
        ("Cl_r", "Roll due to yaw rate, CL/3", (*r_hat, CL), d.Cl_r_per_CL),
        ("Cl_da", "Aileron power", aileron, d.Cl_da),
    ]
    pitch_terms = [
        ("Cm0", "Trim: elevator neutral at best glide", (), d.Cm0),
        ("Cm_alpha", "Static stability, -(h_n - h) CLalpha", ("aero/alpha-rad",), d.Cm_alpha),
        ("Cm_q", "Pitch damping, -2 eta V_H a_t l_t/c", q_hat, d.Cm_q),
        (
            "Cm_alphadot",
            "Downwash lag, Cm_q de/dalpha",
            ("aero/ci2vel", "aero/alphadot-rad_sec"),
            d.Cm_alphadot,
        ),
        ("Cm_de", "Elevator power, -eta V_H a_t tau_e", ("fcs/elevator-pos-rad",), d.Cm_de),
    ]
    yaw_terms = [
        ("Cn_beta", "Weathercock stability of the fin, CCbeta l_t/b", ("aero/beta-rad",), d.Cn_beta),
        ("Cn_r", "Yaw damping, -2 V_V a_v l_t/b - CD0/4", r_hat, d.Cn_r),
        ("Cn_p", "Yaw due to roll rate, -CL/8", (*p_hat, CL), d.Cn_p_per_CL),
        ("Cn_da", "Adverse yaw, 2 K CL Cl_da", (*aileron, CL), d.Cn_da_per_CL),
        ("Cn_dr", "Rudder power, -V_V a_v tau_r", ("fcs/rudder-pos-rad",), d.Cn_dr),
    ]

    def moments(terms: Sequence[tuple[str, str, Sequence[str], float]], length: str) -> str:
        return "".join(
            _moment(f"aero/moment/{name}", text, length, *(_p(prop) for prop in props), _v(value))
            for name, text, props, value in terms
        )

    roll = moments(roll_terms, "metrics/bw-ft")
    gradient_moment = _product(*qS, _p("metrics/bw-ft"), *(_p(prop) for prop in ("aero/bi2vel",)),
                               _p(GRADIENT_ROLL_RATE), _v(d.Cl_p))  # fmt: skip
    pitch = moments(pitch_terms, "metrics/cbarw-ft")
    yaw = moments(yaw_terms, "metrics/bw-ft")

    return f"""<?xml version="1.0"?>
<!-- GENERATED by soarlab/aircraft/jsbsim/twin.py from BeelerAirframe("{airframe.name}"): do not edit by hand.
     Forces: exactly the Beeler et al. (2003) point mass of MODELS.md 3 (mass, span, area, chord, lift
     slope, zero-lift angle, side-force slope, drag polar). Moments and inertias: textbook estimates on the
     same geometry (Nelson 1998; Etkin and Reid 1996), derived in twin.twin_derivatives and
     twin_inertia. Controls make moments only, never forces, so the steady polar is the point mass's.
     Derived: CLalpha {_g(airframe.CLalpha_per_rad)} /rad, tail slope {_g(d.tail_lift_slope_per_rad)} /rad,
     downwash slope {_g(d.downwash_slope)}, static margin {_g(STATIC_MARGIN)}, dihedral {
        _g(DIHEDRAL_RAD / RAD_PER_DEG)
    } deg. -->
<fdm_config name="{airframe.name}" version="2.0" release="ALPHA">
  <fileheader>
    <author>soarlab</author>
    <description>Beeler et al. (2003) small glider, the twin of soarlab's point mass</description>
  </fileheader>

  <metrics>
    <wingarea unit="M2">{_g(S)}</wingarea>
    <wingspan unit="M">{_g(b)}</wingspan>
    <chord unit="M">{_g(c)}</chord>
    <htailarea unit="M2">{_g(airframe.horizontal_tail_area_m2)}</htailarea>
    <htailarm unit="M">{_g(lt)}</htailarm>
    <vtailarea unit="M2">{_g(airframe.vertical_tail_area_m2)}</vtailarea>
    <vtailarm unit="M">{_g(lt)}</vtailarm>
    <location name="AERORP" unit="M"> <x>{_g(cg_x)}</x> <y>0</y> <z>0</z> </location>
    <location name="EYEPOINT" unit="M"> <x>{_g(cg_x)}</x> <y>0</y> <z>0</z> </location>
    <location name="VRP" unit="M"> <x>{_g(cg_x)}</x> <y>0</y> <z>0</z> </location>
  </metrics>

  <mass_balance>
    <ixx unit="KG*M2">{_g(inertia.Ixx_kgm2)}</ixx>
    <iyy unit="KG*M2">{_g(inertia.Iyy_kgm2)}</iyy>
    <izz unit="KG*M2">{_g(inertia.Izz_kgm2)}</izz>
    <ixz unit="KG*M2">0</ixz>
    <emptywt unit="KG">{_g(inertia.mass_kg)}</emptywt>
    <location name="CG" unit="M"> <x>{_g(cg_x)}</x> <y>0</y> <z>0</z> </location>
  </mass_balance>

  <ground_reactions>
{contact("NOSE", 0.0, 0.0, -0.03)}{contact("BELLY", cg_x, 0.0, -0.04)}{
        contact("TAIL", cg_x + lt, 0.0, -0.02)
    }{contact("LEFT_TIP", cg_x, -0.5 * b, 0.02)}{
        contact("RIGHT_TIP", cg_x, 0.5 * b, 0.02)
    }  </ground_reactions>

  <propulsion/>

  <flight_control name="FCS: {airframe.name}">
{pitch_channel}{roll_channel}{yaw_channel}  </flight_control>

  <external_reactions>
    <!-- The rolling moment of a spanwise updraft gradient: Cl_p times the equivalent air roll rate
         p = -dw/dy (w down), which the backend writes before each step (0 unless asked for). -->
    <property value="0">{GRADIENT_ROLL_RATE}</property>
    <moment name="gradient_roll" frame="BODY" unit="LBSFT">
      <function>
        {gradient_moment}
      </function>
      <direction> <x>1</x> <y>0</y> <z>0</z> </direction>
    </moment>
  </external_reactions>

  <aerodynamics>
{aero}
    <axis name="DRAG">
{drag}    </axis>
    <axis name="SIDE">
{side}    </axis>
    <axis name="LIFT">
{lift}    </axis>
    <axis name="ROLL">
{roll}    </axis>
    <axis name="PITCH">
{pitch}    </axis>
    <axis name="YAW">
{yaw}    </axis>
  </aerodynamics>
</fdm_config>
"""


def twin_path(name: str, aircraft_dir: Path = REPO_AIRCRAFT_DIR) -> Path:
    return aircraft_dir / name / f"{name}.xml"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Write (or --check) the JSBSim twin of a Beeler airframe.")
    parser.add_argument("airframe", nargs="?", default="beeler_glider", help="point-mass airframe name")
    parser.add_argument("--check", action="store_true", help="fail if the file differs from the airframe")
    args = parser.parse_args(argv)
    airframe = get_airframe(args.airframe)
    path = twin_path(airframe.name)
    text = twin_xml(airframe)
    if args.check:
        if not path.is_file() or path.read_text() != text:
            print(
                f"{path}: out of date; run python -m soarlab.aircraft.jsbsim.twin {airframe.name}",
                file=sys.stderr,
            )
            return 1
        print(f"{path}: up to date")
        return 0
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
