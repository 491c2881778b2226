"""The arena guard: takes over outside the radius, turns the short way, comes back within a derived
time bound, pauses the inner controller and hands back inside the hysteresis margin."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from soarlab.aircraft.airframes import BeelerAirframe
from soarlab.aircraft.base import CalmAir, Command, InitialState
from soarlab.aircraft.point_mass import PointMassGlider
from soarlab.control.alpha import ConstantAlpha
from soarlab.control.arena import ArenaGuard
from soarlab.control.baselines import Straight
from soarlab.errors import ParameterError
from soarlab.units import G_MPS2

D = math.radians
R_ARENA, HYST, BANK, RATE, TOL, DT = 550.0, 20.0, D(25.0), D(20.0), D(10.0), 0.01


class RecordingInner:
    """A straight-flying inner controller that records how it was called."""

    alpha_policy = ConstantAlpha(0.07)

    def __init__(self) -> None:
        self.calls: list[tuple[str, float]] = []

    def reset(self, state):
        self.calls.append(("reset", state.t_s))
        return Command(0.07, 0.0, 0.0)

    def act(self, state):
        self.calls.append(("act", state.t_s))
        return Command(0.07, 0.0, 0.0)

    def pause(self):
        self.calls.append(("pause", math.nan))

    def log_fields(self):
        return {"inner_value": 42.0}


class Kinematic:
    """Constant speed, coordinated turn: chidot = g tan(mu) / V, the bank held as commanded."""

    def __init__(self, state_factory, x_m, y_m, chi_rad, V_mps=16.0):
        self.make, self.x, self.y, self.chi, self.V, self.t, self.mu = (
            state_factory,
            x_m,
            y_m,
            chi_rad,
            V_mps,
            0.0,
            0.0,
        )

    def state(self):
        return self.make(self.t, x_m=self.x, y_m=self.y, chi_rad=self.chi, V_mps=self.V, mu_rad=self.mu)

    def step(self, command, dt):
        self.mu = command.mu_rad
        self.chi += G_MPS2 * math.tan(self.mu) / self.V * dt
        self.x += self.V * math.cos(self.chi) * dt
        self.y += self.V * math.sin(self.chi) * dt
        self.t += dt
        return self.state()


def guard_for(inner) -> ArenaGuard:
    return ArenaGuard(
        inner,
        control_dt_s=DT,
        arena_radius_m=R_ARENA,
        hysteresis_m=HYST,
        bank_rad=BANK,
        bank_rate_radps=RATE,
        heading_tolerance_rad=TOL,
    )


def return_bound_s(r0_m, V_lo, V_hi, omega_lo):
    """Roll in (t_r = bank / rate), turn at least omega_lo - V_hi / (R - h) towards the centre's
    bearing (the bearing itself drifts at most V / r, r >= R - h while guarding) through at most pi,
    roll out (t_r); meanwhile the glider gets at most 2 V t_r + 2 V / omega farther out. Then fly
    straight with the heading error below 2 tol (else the guard turns again) over the distance back
    to R - h."""
    t_roll = BANK / RATE
    t_turn = math.pi / (omega_lo - V_hi / (R_ARENA - HYST))
    farthest = r0_m + 2.0 * V_hi * t_roll + 2.0 * V_hi / omega_lo
    return 2.0 * t_roll + t_turn + (farthest - (R_ARENA - HYST)) / (V_lo * math.cos(2.0 * TOL))


@pytest.mark.parametrize(
    ("x0", "y0", "chi0_deg", "first_sign"),
    [
        (600.0, 0.0, 0.0, 1),  # straight outward: error exactly pi, wrap gives +pi, turn right
        (600.0, 0.0, 30.0, 1),  # heading NNE at the north edge: centre bearing 180 deg, error +150
        (600.0, 0.0, -30.0, -1),  # mirror image: error -150 deg, turn left
        (0.0, -560.0, 180.0, -1),  # west edge heading south: centre bearing 90 deg, error -90 (270)
    ],
)
def test_guard_brings_a_kinematic_glider_back_within_the_bound(state_factory, x0, y0, chi0_deg, first_sign):
    V = 16.0
    inner = RecordingInner()
    guard = guard_for(inner)
    plane = Kinematic(state_factory, x0, y0, D(chi0_deg), V)
    command = guard.reset(plane.state())
    assert guard.active and inner.calls == [("reset", 0.0), ("pause", math.nan)]
    mus, t_back = [command.mu_rad], None
    for _ in range(int(120 / DT)):
        state = plane.step(command, DT)
        command = guard.act(state)
        if not guard.active:
            t_back = state.t_s
            assert math.hypot(state.x_m, state.y_m) < R_ARENA - HYST
            break
        mus.append(command.mu_rad)
        assert guard.log_fields()["guard_active"] == 1.0
    mus = np.array(mus)
    omega = G_MPS2 * math.tan(BANK) / V
    assert t_back is not None and t_back <= return_bound_s(math.hypot(x0, y0), V, V, omega)
    assert np.sign(mus[1]) == first_sign
    assert np.max(np.abs(mus)) <= BANK + 1e-12
    assert np.max(np.abs(np.diff(mus))) <= RATE * DT + 1e-12
    # Inner controller: reset, paused at take-over, not called while guarding, acts again on hand-back.
    assert [name for name, _ in inner.calls] == ["reset", "pause", "act"]
    assert inner.calls[-1][1] == pytest.approx(t_back)
    fields = guard.log_fields()
    assert fields["inner_value"] == 42.0 and fields["guard_active"] == 0.0
    assert fields["arena_distance_m"] < R_ARENA - HYST


def test_hysteresis_keeps_the_guard_on_until_the_margin(state_factory):
    """Heading straight in from just outside: the guard holds on between R and R - h."""
    guard = guard_for(RecordingInner())
    inward = math.pi
    assert guard.reset(state_factory(0.0, x_m=551.0, chi_rad=inward)).mu_rad == 0.0 and guard.active
    for r in (549.0, 540.0, 530.5):
        guard.act(state_factory(0.1, x_m=r, chi_rad=inward))
        assert guard.active
    guard.act(state_factory(0.2, x_m=529.9, chi_rad=inward))
    assert not guard.active
    guard.act(state_factory(0.3, x_m=549.9, chi_rad=0.0))
    assert not guard.active


def test_guard_returns_the_point_mass_glider(state_factory):
    """The real Beeler point mass, alpha at best glide, starting 10 m outside heading straight out.
    Its turn rate at bank mu is chidot = L sin(mu) / (m V cos gamma) >= rho V_lo S CL sin(mu) / (2 m)
    (MODELS.md §3, calm air: L = rho V^2 S CL / 2), checked along with V_lo <= V cos(gamma), V <= V_hi."""
    airframe = BeelerAirframe()
    alpha0 = airframe.best_glide_alpha_rad()
    glider = PointMassGlider(airframe, CalmAir())
    guard = ArenaGuard(
        Straight(alpha_policy=ConstantAlpha(alpha0)),
        control_dt_s=DT,
        arena_radius_m=R_ARENA,
        hysteresis_m=HYST,
        bank_rad=BANK,
        bank_rate_radps=RATE,
        heading_tolerance_rad=TOL,
    )
    state = glider.reset(InitialState(x_m=560.0, y_m=0.0, z_m=300.0, V_mps=16.0, heading_rad=0.0))
    command = guard.reset(state)
    assert guard.active
    speeds, horizontal, t_back = [], [], None
    for _ in range(int(120 / DT)):
        state = glider.step(command, DT)
        speeds.append(state.V_mps)
        horizontal.append(state.V_mps * math.cos(state.gamma_rad))
        command = guard.act(state)
        if not guard.active:
            t_back = state.t_s
            break
    V_lo, V_hi = 14.0, 18.0
    assert min(horizontal) >= V_lo and max(speeds) <= V_hi
    CL = airframe.lift_coefficient(alpha0)
    omega_lo = 1.225 * V_lo * airframe.wing_area_m2 * CL * math.sin(BANK) / (2.0 * airframe.mass_kg)
    assert t_back is not None and t_back <= return_bound_s(560.0, V_lo, V_hi, omega_lo)


def test_disabled_guard_passes_through(state_factory):
    inner = RecordingInner()
    guard = ArenaGuard(inner, control_dt_s=DT, enabled=False)
    guard.reset(state_factory(0.0, x_m=900.0))
    guard.act(state_factory(0.01, x_m=901.0))
    assert not guard.active and [name for name, _ in inner.calls] == ["reset", "act"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"control_dt_s": DT, "arena_radius_m": 100.0, "hysteresis_m": 100.0},
            "hysteresis_m: must be < arena_radius_m (100.0), got 100.0",
        ),
        ({"control_dt_s": DT, "bank_rad": 0.0}, "bank_rad: must be in (0, pi/2), got 0.0"),
        ({"control_dt_s": 0.0}, "control_dt_s: must be > 0, got 0.0"),
    ],
)
def test_guard_parameters_are_checked(kwargs, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        ArenaGuard(RecordingInner(), **kwargs)
