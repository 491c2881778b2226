"""Fixed-step integrators, picked by name from a closed set (STYLE.md: the integrator is separate).

An integrator is a pure function ``step(rates, t_s, x, dt_s, k1=None) -> x_new``: ``rates(t_s, x)``
returns dx/dt as a sequence of floats the length of ``x``. States are tuples of Python floats (stages
may be lists): for one six-element state, scalar arithmetic is several times faster than numpy's
per-call overhead. ``k1``, when given, is ``rates(t_s, x)`` already known to the caller (a backend's
derivative at the end of its previous step), which saves one evaluation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from soarlab.errors import ParameterError

State = tuple[float, ...]
Rates = Callable[[float, Sequence[float]], Sequence[float]]
Integrator = Callable[[Rates, float, Sequence[float], float, "Sequence[float] | None"], State]

# zip(strict=True) doubles the cost of these six-element loops; the lengths are equal by construction.


def euler_step(
    rates: Rates, t_s: float, x: Sequence[float], dt_s: float, k1: Sequence[float] | None = None
) -> State:
    """Explicit Euler, first order: x + dt f(t, x)."""
    if k1 is None:
        k1 = rates(t_s, x)
    return tuple([xi + dt_s * ki for xi, ki in zip(x, k1, strict=False)])


def rk4_step(
    rates: Rates, t_s: float, x: Sequence[float], dt_s: float, k1: Sequence[float] | None = None
) -> State:
    """The classical fourth-order Runge-Kutta step, with ``rates`` evaluated at each stage's own
    time and state (so a wind field is queried at every stage's position and time)."""
    if k1 is None:
        k1 = rates(t_s, x)
    half = 0.5 * dt_s
    k2 = rates(t_s + half, [xi + half * ki for xi, ki in zip(x, k1, strict=False)])
    k3 = rates(t_s + half, [xi + half * ki for xi, ki in zip(x, k2, strict=False)])
    k4 = rates(t_s + dt_s, [xi + dt_s * ki for xi, ki in zip(x, k3, strict=False)])
    sixth = dt_s / 6.0
    return tuple(
        [xi + sixth * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4, strict=False)]
    )


INTEGRATORS: dict[str, Integrator] = {"euler": euler_step, "rk4": rk4_step}
"""The closed set of integrator names."""

ORDER: dict[str, int] = {"euler": 1, "rk4": 4}
"""Global order of accuracy of each integrator."""


def get_integrator(name: str) -> Integrator:
    """The integrator called ``name``; a ParameterError for any other name."""
    try:
        return INTEGRATORS[name]
    except (KeyError, TypeError):
        raise ParameterError(
            f"integrator: unknown integrator {name!r}; expected one of {sorted(INTEGRATORS)}"
        ) from None
