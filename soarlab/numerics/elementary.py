"""The elementary functions of a flight in *lane form*: ``sin_cos``, ``sin``, ``cos``, ``atan2``,
``exp``, ``expm1``, ``tanh``, ``log`` and ``pow_positive``, written as kernels with no branch and no
library call.

Each is an argument reduction, a polynomial and a rescaling, on the argument and its bits, and picks
between candidate results with conditional expressions, which compile to selects. So a compiled loop
over many lanes (roll-outs or thermals) laid out contiguously runs it in vector registers: the C
library's functions are calls, which keep any loop around them scalar (numba from PyPI has no vector
maths library). ``benchmarks/elementary.py`` measures both. Called one at a time, these kernels are no
faster than the C library's (a polynomial's chain of dependent operations is as long as a table
lookup's); only lanes make them pay.

The polynomials are Taylor series (of ``sin``, ``cos``, ``expm1``, ``tanh`` and ``atanh``), taken to a
degree whose first omitted term is below 1e-17 of the result on the reduced range, except ``atan``'s,
which are the Sun/FreeBSD libm's minimax coefficients for ``|t| <= 7/16``. The reductions split ``pi/2``
and ``ln 2`` into parts whose products with a small integer are exact (that libm's split). ``sin`` and
``cos`` lie within 1 unit in the last place of the exact value, the others but ``pow_positive`` within
2, and ``pow_positive`` within the bound its docstring derives (``tests/numerics/test_elementary.py``
checks each against a 40-digit reference), but a result is not always the C library's nearest float.
With no library call, a kernel gives the same bits compiled and as plain Python
(``SOARLAB_PURE_PYTHON``).
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Final

from soarlab.numerics import DBL_MIN, float_bits, float_from_bits, kernel


def tanh_series(n: int) -> tuple[float, ...]:
    """The first ``n`` coefficients ``a_k`` of ``tanh x = sum a_k x^(2k+1)``, rounded from exact
    fractions: ``tanh' = 1 - tanh^2`` gives ``a_0 = 1`` and ``(2k+1) a_k = -sum_{i+j=k-1} a_i a_j``."""
    exact = [Fraction(1)]
    for k in range(1, n):
        exact.append(-sum(exact[i] * exact[k - 1 - i] for i in range(k)) / (2 * k + 1))
    return tuple(float(c) for c in exact)


TWO_OVER_PI: Final = 0.6366197723675814
"""``2/pi`` rounded: it only picks the quadrant, so its rounding costs nothing."""
PIO2_1: Final = 1.57079632673412561417e00
"""The first 33 bits of ``pi/2``: its product with an integer below 2^20 is exact."""
PIO2_2: Final = 6.07710050630396597660e-11
"""The next 33 bits of ``pi/2``."""
PIO2_3: Final = 2.02226624871116645580e-21
"""The next 33 bits of ``pi/2``."""
PIO2_3T: Final = 8.47842766036889956997e-32
"""The rest of ``pi/2``, rounded: ``PIO2_1 + PIO2_2 + PIO2_3 + PIO2_3T`` is ``pi/2`` within 1e-47."""

SIN_COEFFICIENTS: Final = tuple((-1.0) ** k / math.factorial(2 * k + 1) for k in range(1, 9))
"""``-1/3!, 1/5!, ..., 1/17!``: on ``|y| <= pi/4`` the first omitted term is below 2e-19 of ``sin y``."""
COS_COEFFICIENTS: Final = tuple((-1.0) ** k / math.factorial(2 * k) for k in range(2, 9))
"""``1/4!, -1/6!, ..., 1/16!``: on ``|y| <= pi/4`` the first omitted term is below 3e-18 of ``cos y``."""

ATAN_HALF_HI: Final = 4.63647609000806093515e-01
"""``atan(1/2)`` rounded; ``ATAN_HALF_LO`` is what the rounding left out."""
ATAN_HALF_LO: Final = 2.26987774529616870924e-17
ATAN_ONE_HI: Final = 7.85398163397448278999e-01
"""``atan(1) = pi/4`` rounded; ``ATAN_ONE_LO`` is what the rounding left out."""
ATAN_ONE_LO: Final = 3.06161699786838301793e-17
ATAN_T: Final = (
    3.33333333333329318027e-01, -1.99999999998764832476e-01, 1.42857142725034663711e-01,
    -1.11111104054623557880e-01, 9.09088713343650656196e-02, -7.69187620504482999495e-02,
    6.66107313738753120669e-02, -5.83357013379057348645e-02, 4.97687799461593236017e-02,
    -3.65315727442169155270e-02, 1.62858201153657823623e-02,
)  # fmt: skip
"""The Sun/FreeBSD libm's minimax polynomial for ``(t - atan t) / t^3`` in ``t^2``, ``|t| <= 7/16``."""
ATAN_EVEN: Final = ATAN_T[0::2]
ATAN_ODD: Final = ATAN_T[1::2]
PIO2_HI: Final = 1.57079632679489655800e00
"""``pi/2`` rounded; ``PIO2_LO`` is what the rounding left out."""
PIO2_LO: Final = 6.12323399573676603587e-17
REDUCE_LIMIT: Final = 2.0**19 * PIO2_HI
"""``2^19 pi/2``, the largest ``|x|`` ``sin_cos`` reduces (its quadrant count stays below 2^20);
beyond it gives NaN: a flight's angles are wrapped to ``(-pi, pi]`` long before."""
PI_HI: Final = 3.14159265358979311600e00
"""``pi`` rounded; ``PI_LO`` is what the rounding left out."""
PI_LO: Final = 1.22464679914735317720e-16

INV_LN2: Final = 1.44269504088896338700e00
"""``1/ln 2`` rounded: it only picks the power of two."""
LN2_HI: Final = 6.93147180369123816490e-01
"""``ln 2`` to 32 bits: its product with an integer below 2^21 is exact."""
LN2_LO: Final = 1.90821492927058770002e-10
"""The rest of ``ln 2``, rounded: ``LN2_HI + LN2_LO`` is ``ln 2`` within half an ulp of ``LN2_LO``."""
EXP_RANGE: Final = (-746.0, 710.0)
"""``exp``'s argument is clamped to this range: below, ``e^x`` rounds to 0, above, it overflows."""
EXPM1_COEFFICIENTS: Final = tuple(1.0 / math.factorial(n) for n in range(2, 17))
"""``1/2!, ..., 1/16!``: on ``|r| <= 1/2`` the first omitted term is below 1e-19 of ``expm1 r``."""
SERIES_ONLY: Final = 0.5
"""Up to ``|x| = 1/2`` ``expm1`` takes its series without reduction: with ``k = 1`` just above
``ln(2)/2``, ``2 expm1(r) + 1`` would cancel a bit."""
EXPM1_RANGE: Final = (-40.0, 44.0)
"""Where ``expm1`` rescales its series itself; below, ``e^x - 1`` rounds to -1, above, it is
``exp(x) - 1``."""
TANH_SERIES: Final = 0.55
"""Up to ``|x| = 0.55`` ``tanh`` takes its Taylor series; beyond, ``1 - 2 / (expm1(2|x|) + 2)``."""
TANH_COEFFICIENTS: Final = tanh_series(20)[1:]
"""``-1/3, 2/15, -17/315, ...``: the series' coefficients after the first, in powers of ``x^2``; at
``|x| = 0.55`` the first omitted term is below 1e-18 of ``tanh x``."""
TANH_LOW: Final = TANH_COEFFICIENTS[:10]
TANH_HIGH: Final = TANH_COEFFICIENTS[10:]
"""``TANH_COEFFICIENTS`` in two parts, for ``horner_from``."""
TANH_ONE: Final = 22.0
"""Beyond ``|x| = 22``, ``tanh x`` rounds to +-1 (``1 - tanh 22 < 2e-19``)."""

LOG_COEFFICIENTS: Final = tuple(2.0 / (2 * k + 1) for k in range(1, 13))
"""``2/3, 2/5, ..., 2/25``: ``ln((1+s)/(1-s)) = 2s + s (2/3 s^2 + 2/5 s^4 + ...)``; for ``|s| <=
0.1716`` the first omitted term is below 1e-19 of the result."""
SQRT2: Final = 1.4142135623730951
DBL_MAX: Final = 1.7976931348623157e308
TWO_54: Final = 18014398509481984.0
"""``2^54``: a subnormal times it is normal, and ``log`` subtracts ``54 ln 2`` again."""
_MANTISSA: Final = (1 << 52) - 1
_ONE_BITS: Final = 1023 << 52


@kernel(inline=True)
def horner_from(x: float, coefficients: tuple[float, ...], p: float) -> float:
    """``c0 + x (c1 + x (... + x p))``: Horner's form continued from the accumulated value ``p`` of the
    higher terms, one multiply and one add per coefficient. A loop over a tuple of 15 coefficients is
    unrolled and vectorises with numba 0.68, one over 19 was not, so a longer series is taken in two
    parts (``tanh``)."""
    for i in range(len(coefficients) - 1, -1, -1):
        p = coefficients[i] + x * p
    return p


@kernel(inline=True)
def horner(x: float, coefficients: tuple[float, ...]) -> float:
    """``c0 + x (c1 + x (c2 + ...))``, at least two coefficients: Horner's form, highest degree first."""
    return horner_from(x, coefficients[:-1], coefficients[-1])


@kernel(inline=True)
def power_of_two(k: int) -> float:
    """``2^k`` for an integer ``-1022 <= k <= 1024`` (1024 gives infinity), built from its bits."""
    return float_from_bits((k + 1023) << 52)


@kernel(inline=True)
def sin_cos_reduced(y: float, tail: float) -> tuple[float, float]:
    """``(sin, cos)`` of ``y + tail`` for ``|y|`` up to about ``pi/4`` and ``|tail|`` within an ulp of
    ``y`` (what the reduction left out), by their Taylor series in ``y``, with ``tail`` entering through
    the derivatives (``sin' = cos``, ``cos' = -sin``, to first order). The cosine adds ``1 - y^2/2``
    last, with that subtraction's rounding error put back (as the C library does), so that its largest
    term is rounded once."""
    z = y * y
    s = horner(z, SIN_COEFFICIENTS)
    sine = y + (y * z * s + tail * (1.0 - 0.5 * z))
    c = horner(z, COS_COEFFICIENTS)
    hz = 0.5 * z
    w = 1.0 - hz
    cosine = w + (((1.0 - w) - hz) + (z * z * c - y * tail))
    return sine, cosine


@kernel(inline=True)
def sin_cos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)``: ``x = n pi/2 + y`` with ``n`` the integer nearest ``2x/pi``; ``y = x - n PIO2_1
    - n PIO2_2 - n PIO2_3 - n PIO2_3T`` (the first two products exact) is kept as a float and a
    tail: the rounding errors of its two subtractions (each exact by Fast2Sum) less ``n PIO2_3T``, so
    that ``sin_cos_reduced`` sees it to about twice the precision, near multiples of ``pi/2``
    too; then the quadrant ``n mod 4`` swaps and signs the two. NaN for a NaN, an infinity, or ``|x|
    > REDUCE_LIMIT``; ``sin`` of a zero keeps its sign."""
    inside = abs(x) <= REDUCE_LIMIT
    xr = x if inside else 0.0
    n = math.floor(xr * TWO_OVER_PI + 0.5)
    y1 = xr - n * PIO2_1
    w2 = n * PIO2_2
    y2 = y1 - w2
    w3 = n * PIO2_3
    y = y2 - w3
    tail = (((y1 - y2) - w2) + ((y2 - y) - w3)) - n * PIO2_3T
    s, c = sin_cos_reduced(y, tail)
    quadrant = int(n) & 3
    swap = (quadrant & 1) == 1
    s1 = c if swap else s
    c1 = -s if swap else c
    flip = (quadrant & 2) == 2
    s2 = -s1 if flip else s1
    c2 = -c1 if flip else c1
    s2 = x if x == 0.0 else s2
    return (s2 if inside else math.nan), (c2 if inside else math.nan)


@kernel(inline=True)
def sin(x: float) -> float:
    """``sin x`` (``sin_cos``)."""
    return sin_cos(x)[0]


@kernel(inline=True)
def cos(x: float) -> float:
    """``cos x`` (``sin_cos``)."""
    return sin_cos(x)[1]


@kernel(inline=True)
def atan_unit(t: float) -> float:
    """``atan t`` for ``t`` in ``[0, 1]``: directly below 7/16, else as ``atan(c) + atan(u)`` with ``u =
    (t - c) / (1 + t c)`` and ``c = 1/2`` (below 11/16) or ``c = 1``, so that the polynomial sees ``|u|
    <= 7/16``; ``atan(c)`` is added as a rounded part and its remainder (the C library's method)."""
    near_zero = t < 0.4375
    near_half = t < 0.6875
    numerator = t if near_zero else (2.0 * t - 1.0 if near_half else t - 1.0)
    denominator = 1.0 if near_zero else (2.0 + t if near_half else t + 1.0)
    hi = 0.0 if near_zero else (ATAN_HALF_HI if near_half else ATAN_ONE_HI)
    lo = 0.0 if near_zero else (ATAN_HALF_LO if near_half else ATAN_ONE_LO)
    u = numerator / denominator
    z = u * u
    w = z * z
    s1 = z * horner(w, ATAN_EVEN)
    s2 = w * horner(w, ATAN_ODD)
    return hi - ((u * (s1 + s2) - lo) - u)


@kernel(inline=True)
def atan2(y: float, x: float) -> float:
    """The angle of ``(x, y)`` in ``[-pi, pi]``, as the C library's ``atan2`` defines it, signed zeros
    and infinities included: ``atan_unit`` of the smaller of ``|x|, |y|`` over the larger, reflected
    into the octant of ``(x, y)``. NaN if either is NaN."""
    ax, ay = abs(x), abs(y)
    small = ay if ay < ax else ax
    big = ax if ay < ax else ay
    # equal magnitudes: both infinite (an odd multiple of pi/4), both zero (0 or pi), or t = 1 anyway
    t = small / big if small < big else (1.0 if small > 0.0 else 0.0)
    a = atan_unit(t)
    west = math.copysign(1.0, x) < 0.0
    # the octant: pi/2 + atan t, pi/2 - atan t, pi - atan t or atan t, each rounded once at the end
    steep = PIO2_HI + (a + PIO2_LO) if west else PIO2_HI - (a - PIO2_LO)
    flat = PI_HI - (a - PI_LO) if west else a
    a = math.copysign(steep if ay > ax else flat, y)
    return a if (x == x and y == y) else x + y


@kernel(inline=True)
def expm1_reduced(r: float) -> float:
    """``e^r - 1`` for ``|r| <= 1/2``, by its Taylor series (no cancellation near 0)."""
    p = horner(r, EXPM1_COEFFICIENTS)
    return r + r * r * p


@kernel(inline=True)
def clamped(x: float, lowest: float, highest: float) -> float:
    """``x`` clamped to ``[lowest, highest]``, and 0 for a NaN, so that the integer conversions after
    it stay defined (``exp`` and ``expm1`` restore the NaN at the end)."""
    xc = lowest if x < lowest else (highest if x > highest else x)
    return xc if x == x else 0.0


@kernel(inline=True)
def reduced_by_ln2(x: float, k: float) -> float:
    """``r = x - k ln 2`` for an integer ``k``, as ``(x - k LN2_HI) - k LN2_LO``: the first product is
    exact, so ``r`` is as accurate as ``x`` is near a multiple of ``ln 2``."""
    return (x - k * LN2_HI) - k * LN2_LO


@kernel(inline=True)
def exp(x: float) -> float:
    """``e^x``: ``x = k ln 2 + r`` with ``k`` the integer nearest ``x / ln 2`` (``r = (x - k LN2_HI) -
    k LN2_LO``, the first product exact), then ``(1 + expm1_reduced(r)) 2^(k - j) 2^j`` with ``j =
    k / 2``: two powers of two, so that results near overflow and subnormal ones round once. The
    argument is clamped to ``EXP_RANGE`` first, which keeps infinity and 0 beyond; NaN gives NaN."""
    xc = clamped(x, EXP_RANGE[0], EXP_RANGE[1])
    k = math.floor(xc * INV_LN2 + 0.5)
    r = reduced_by_ln2(xc, k)
    ki = int(k)
    half = ki >> 1
    e = (1.0 + expm1_reduced(r)) * power_of_two(ki - half) * power_of_two(half)
    return e if x == x else x


@kernel(inline=True)
def expm1(x: float) -> float:
    """``e^x - 1``. Within ``EXPM1_RANGE``, ``2^k expm1_reduced(r) + (2^k - 1)`` with ``x = k ln 2 +
    r`` as in ``exp``, and ``k = 0`` for ``|x| <= SERIES_ONLY`` (the series alone, where ``exp(x) - 1``
    would cancel); ``2^k - 1`` is exact for ``|k| <= 53`` and rounds once for the larger ``k`` of
    ``x <= 44``. Below the range -1, above it ``exp(x) - 1``; NaN gives NaN, and a zero keeps its
    sign."""
    xc = clamped(x, EXPM1_RANGE[0], EXPM1_RANGE[1])
    k = math.floor(xc * INV_LN2 + 0.5) if abs(xc) > SERIES_ONLY else 0
    r = reduced_by_ln2(xc, k)
    two_k = power_of_two(int(k))
    m = two_k * expm1_reduced(r) + (two_k - 1.0)
    m = exp(x) - 1.0 if x > EXPM1_RANGE[1] else m
    return m if (x == x and x != 0.0) else x


@kernel(inline=True)
def tanh(x: float) -> float:
    """``tanh x``, signed as ``x``: its Taylor series up to ``|x| = TANH_SERIES``, then ``1 - 2 / (t +
    2)`` with ``t = expm1(2 |x|)``, where the subtracted part is small, so that its rounding is small
    against the result (``t / (t + 2)`` near 0 would add up three roundings). ``|x|`` is clamped to
    22, where the result already rounds to 1. NaN gives NaN."""
    a = abs(x)
    a = TANH_ONE if a > TANH_ONE else a
    z = a * a
    series = a + a * (z * horner_from(z, TANH_LOW, horner(z, TANH_HIGH)))
    far = 1.0 - 2.0 / (expm1(2.0 * a) + 2.0)
    return math.copysign(series if a <= TANH_SERIES else far, x)


@kernel(inline=True)
def log(x: float) -> float:
    """``ln x``. A positive finite ``x`` (a subnormal scaled by 2^54 first) is ``m 2^e`` with ``m`` in
    ``[sqrt(1/2), sqrt(2))`` from its bits; with ``f = m - 1`` and ``s = f / (2 + f)``, ``ln m = 2 atanh
    s = f - (f^2/2 - s (f^2/2 + R))``, ``R`` the series in ``s^2`` (the C library's arrangement, which
    keeps ``f`` exact and adds the small terms first), and ``e ln 2`` is added in two parts. ``-inf`` at
    0, NaN below 0 or for NaN, ``inf`` at ``inf``."""
    subnormal = x < DBL_MIN
    finite = 0.0 < x <= DBL_MAX
    xn = x * TWO_54 if subnormal else x
    xn = xn if finite else 1.0
    bits = float_bits(xn)
    e = ((bits >> 52) & 2047) - 1023 - (54 if subnormal else 0)
    m = float_from_bits((bits & _MANTISSA) | _ONE_BITS)
    high = m > SQRT2
    m = 0.5 * m if high else m
    e = e + 1 if high else e
    f = m - 1.0
    s = f / (2.0 + f)
    z = s * s
    r = horner(z, LOG_COEFFICIENTS)
    r = z * r
    hfsq = 0.5 * f * f
    k = float(e)
    value = k * LN2_HI - ((hfsq - (s * (hfsq + r) + k * LN2_LO)) - f)
    edge = -math.inf if x == 0.0 else (x if x > 0.0 else math.nan)
    return value if finite else edge


@kernel(inline=True)
def pow_positive(x: float, y: float) -> float:
    """``x^y`` for ``x >= 0`` and finite ``y``, as ``exp(y ln x)``; 1 for ``y = 0`` (0^0 and inf^0
    included, as in C), and +0 for a zero ``x`` and ``y > 0`` (C gives -0 for ``x = -0`` and an odd
    integer ``y``). The rounding of ``ln x`` is
    multiplied by ``y``: with ``v = y ln x``, the relative error is at most ``5 |v| + 4`` units of
    2^-53 (the product's rounding, ``|v|``; ``ln x``'s 2 ulp times ``y``, up to ``4 |v|``; ``exp``'s 2
    ulp, up to 4). A bound, not the C library's correctly rounded ``pow``: for the Allen bell's
    exponents, at most 43, and results above 1e-300, it is below 1e-12."""
    v = exp(y * log(x))
    return v if y != 0.0 else 1.0
