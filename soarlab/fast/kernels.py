"""Compiled (numba) transcription of the reference loop: field, point mass, Q-learner, arena guard.

Every function here mirrors one reference function operation by operation, in the same order, so that
the fast path rounds as the reference does (``tests/fast`` measures how close it is). The reference
stays the readable one; each kernel names what it transcribes:

- ``_vertical_mps``: ``ThermalField._point_vertical`` with ``allen._point_heights``,
  ``allen._point_contribution`` and ``lifecycle._point_life`` (MODELS.md §1-2);
- ``_wind``: ``ThermalField.wind_at`` for one point (ambient + noise, then the thermals);
- ``_rates``: ``point_mass._rates`` (MODELS.md §3); ``_physics_step``: ``PointMassGlider.step`` with
  ``integrators.rk4_step`` / ``euler_step`` and ``PointMassGlider._enter``;
- ``_observe``, ``_update``, ``_choose``: ``QLearningController`` (MODELS.md §4) with its readings
  (``control.features``) and alpha policies (``control.alpha``);
- ``_guard_reset``, ``_guard_act``: ``ArenaGuard``;
- ``_advance``: ``sim.fly`` (physics substeps, then the controller, then the log), for one roll-out.

Python's own arithmetic is reproduced where compiled code would round otherwise (``tests/fast/
test_arithmetic.py`` checks each bit for bit): ``math.hypot`` is CPython's correctly rounded algorithm
(``_hypot``); ``x ** 2`` is the C library's ``pow``, not ``x * x`` (``_square``); ``math.cbrt`` is
glibc's algorithm inlined (``_cbrt``, with the library call where the port differs); the Q-values and
theta's norm call the very BLAS routines ``numpy.dot`` calls (``_cblas_dgemv``): that BLAS rounds a row
by its position, and the reference breaks ties between actions by exact equality, so nothing else
would pick the same actions. ``min``/``max`` keep Python's argument order, ``sum`` adds left to right,
and no fused multiply-add is formed (numba does not contract without fastmath). Division by zero
gives IEEE infinities (``error_model="numpy"``), where Python would raise; the loop never divides by
zero in a flight the reference completes.

Thermals come as *lanes*: one per scripted thermal, one per random slot, each a list of generations
(``layout.LANE_COLUMNS``) with a pointer to the current one. Times only grow within a flight, so the
pointers only move forward. Noise comes as the rows of the field's own noise blocks that the current
chunk of steps can reach; exploration uniforms as the next values of the learner's own Generator.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.core.types import ExternalFunction
from numba.extending import intrinsic

from soarlab._numba import drop_stale_cache
from soarlab.aircraft.point_mass import (
    _ISA_EXPONENT,
    _ISA_G0_MPS2,
    _ISA_LAPSE_KPM,
    _ISA_R_JPKGK,
    _ISA_RHO11_KGPM3,
    _ISA_T0_K,
    _ISA_T11_K,
    _ISA_TROPOPAUSE_M,
    _TINY,
    GAMMA_LIMIT_RAD,
    MIN_SPEED_MPS,
)
from soarlab.atmosphere.allen import _ROW_MIDPOINTS, CEILING_H, R2_FLOOR_M, SHAPE_TABLE
from soarlab.atmosphere.field import _INTERVAL_EPS
from soarlab.fast.layout import (
    A_C,
    A_INV_ZI,
    A_LIFE,
    A_PRESENT,
    A_R,
    A_R2BAR,
    A_SWD,
    A_WBAR,
    A_WSTAR,
    A_X,
    A_Y,
    A_ZI,
    ERR_COMMAND,
    ERR_INITIAL,
    ERR_NOISE,
    ERR_Q_NONFINITE,
    ERR_UNIFORMS,
    FLYING,
    GROUND_CONTACT,
    H_COVER,
    H_FLAG,
    H_NEAR,
    H_NUMER,
    H_R2BAR,
    H_SWD,
    H_WBAR,
    HALF_LIFE,
    INV_ZI,
    LOSS_OF_CONTROL,
    N_FEATURES,
    NON_FINITE,
    RATE,
    STALL,
    T_BIRTH,
    T_DEATH,
    TMID,
    VX,
    VY,
    WSTAR,
    XA,
    YA,
    ZERO_SPEED,
    ZI,
    D,
)
from soarlab.units import G_MPS2, RHO_SEA_LEVEL_KGPM3

drop_stale_cache(__file__)

_MIDPOINTS = np.ascontiguousarray(_ROW_MIDPOINTS)
_SHAPE_K = np.ascontiguousarray(SHAPE_TABLE[:, 1:])
_TWO_PI = 2.0 * math.pi
_remainder = ExternalFunction("remainder", types.float64(types.float64, types.float64))
"""The C library's ``remainder`` (IEEE 754: exact, as CPython's ``math.remainder``)."""
_MANTISSA = (1 << 52) - 1
_DBL_MIN = 2.2250738585072014e-308
_CBRT_FACTOR = np.array(
    [
        1.0 / 1.5874010519681994748,
        1.0 / 1.2599210498948731648,
        1.0,
        1.2599210498948731648,
        1.5874010519681994748,
    ]
)
"""glibc s_cbrt.c's ``factor``: 2^(n/3) for n = -2..2, as C computes the quotients."""
_CBRT_FACTOR_M2 = float(_CBRT_FACTOR[0])
_CBRT_FACTOR_M1 = float(_CBRT_FACTOR[1])
_NAN = math.nan
_FAR = 4.0 * (1.0 + 1e-6)
"""``(r / r2)^2`` beyond which ``x = r / r2 >= 2`` holds after rounding (with a margin of 1e-6)."""

# ---------------------------------------------------------------------------------------------------
# Arrays without reference counts.


@intrinsic
def _borrowed(typingctx, array):
    """A view of ``array`` without its reference count (no meminfo), as ``numba.carray`` makes.

    Numba increments and decrements the count of every array a compiled function receives, with atomic
    instructions; in the stage loop that is dozens per step, and K roll-outs sliced from one batch array
    share one count, so parallel threads fight over one cache line. The batch arrays outlive every
    kernel call (the driver holds them), so the kernels can borrow them.
    """
    if not isinstance(array, types.Array):
        return None

    def codegen(context, builder, signature, args):
        source = context.make_array(signature.args[0])(context, builder, value=args[0])
        view = context.make_array(signature.return_type)(context, builder)
        context.populate_array(
            view, data=source.data, shape=source.shape, strides=source.strides, itemsize=source.itemsize,
            meminfo=None,
        )  # fmt: skip
        return view._getvalue()

    return array(array), codegen


@intrinsic
def _cblas_dgemv(typingctx, address, m, n, a, x, y):
    """``y[:m] = a[:m * n] (as m x n, row-major) @ x[:n]`` through the ILP64 ``cblas_dgemv`` at ``address``,
    called exactly as numpy's ``np.dot(matrix, vector)`` calls it: (RowMajor, NoTrans, m, n, 1.0, a,
    lda = n, x, 1, 0.0, y, 1). ``engine`` finds numpy's own BLAS and checks the call against ``np.dot``.
    """
    if not (isinstance(a, types.Array) and isinstance(x, types.Array) and isinstance(y, types.Array)):
        return None

    def codegen(context, builder, signature, args):
        address_v, m_v, n_v, a_v, x_v, y_v = args
        i32, i64, f64 = ir.IntType(32), ir.IntType(64), ir.DoubleType()
        data = [
            context.make_array(ty)(context, builder, value=v).data
            for ty, v in zip(signature.args[3:], (a_v, x_v, y_v), strict=True)
        ]
        function_type = ir.FunctionType(
            ir.VoidType(), [i32, i32, i64, i64, f64, f64.as_pointer(), i64, f64.as_pointer(), i64, f64,
                            f64.as_pointer(), i64]
        )  # fmt: skip
        function = builder.inttoptr(address_v, function_type.as_pointer())
        builder.call(
            function,
            [
                i32(101),
                i32(111),
                m_v,
                n_v,
                f64(1.0),
                data[0],
                n_v,
                data[1],
                i64(1),
                f64(0.0),
                data[2],
                i64(1),
            ],
        )
        return context.get_dummy_value()

    return types.void(types.int64, types.int64, types.int64, a, x, y), codegen


@intrinsic
def _cblas_ddot(typingctx, address, n, x):
    """``x[:n] . x[:n]`` through the ILP64 ``cblas_ddot`` at ``address``, as ``np.linalg.norm`` takes it."""
    if not isinstance(x, types.Array):
        return None

    def codegen(context, builder, signature, args):
        address_v, n_v, x_v = args
        i64, f64 = ir.IntType(64), ir.DoubleType()
        data = context.make_array(signature.args[2])(context, builder, value=x_v).data
        function_type = ir.FunctionType(f64, [i64, f64.as_pointer(), i64, f64.as_pointer(), i64])
        function = builder.inttoptr(address_v, function_type.as_pointer())
        return builder.call(function, [n_v, data, i64(1), data, i64(1)])

    return types.float64(types.int64, types.int64, x), codegen


# ---------------------------------------------------------------------------------------------------
# Python's float arithmetic where the compiler's differs.


@intrinsic
def _bits(typingctx, value):
    """The IEEE 754 bits of a float64, as an int64."""
    if value != types.float64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _from_bits(typingctx, bits):
    """The float64 whose IEEE 754 bits are ``bits``."""
    if bits != types.int64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


@intrinsic
def _fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (``llvm.fma``: one instruction where the CPU has it)."""
    if not (a == b == c == types.float64):
        return None

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return types.float64(types.float64, types.float64, types.float64), codegen


@njit(cache=True, error_model="numpy", inline="always")
def _two_product(a: float, b: float) -> tuple[float, float]:
    """``(a*b, a*b - fl(a*b))``: the exact error of a product (CPython's ``dl_mul``)."""
    p = a * b
    return p, _fma(a, b, -p)


@njit(cache=True, error_model="numpy", inline="always")
def _square(x: float, two: float) -> float:
    """Python's ``x ** 2``, which is the C library's ``pow(x, 2.0)``, not always ``x * x``.

    glibc's ``pow`` is within 0.54 ulp of the exact result (its e_pow.c states the worst case), so when
    the exact ``x^2`` lies within 0.45 ulp of the correctly rounded ``x * x`` it must return that same
    double. The exact error of ``x * x`` tells; the few undecided cases (and powers of two, subnormals,
    non-finite values) call ``pow`` itself.
    """
    p = x * x
    _, error = _two_product(x, x)
    bits = _bits(p)
    biased = bits >> 52
    if 52 < biased < 2047 and bits & _MANTISSA and abs(error) <= 0.45 * _from_bits((biased - 52) << 52):
        return p
    return x**two


@njit(cache=True, error_model="numpy", inline="always")
def _cbrt(x: float, port: bool) -> float:
    """``math.cbrt(x)``: with ``port``, glibc's own algorithm (``s_cbrt.c``: a polynomial guess, one
    Halley step, the exponent split by 3, in C's integer division) inlined, else the C library's call.

    The port matches the library bit for bit where the library is that glibc; ``engine`` checks it at
    start-up and clears ``port`` (``layout.PARAMS.cbrt_port``) where it does not.
    """
    bits = _bits(x)
    biased = bits >> 52
    if not (port and 0 < biased < 2047):
        return np.cbrt(x)
    xm = _from_bits((bits & _MANTISSA) | (1022 << 52))
    xe = biased - 1022
    u = 0.784932344976639262 - 0.145263899385486377 * xm  # the polynomial, innermost first
    u = -1.83469277483613086 + u * xm
    u = 2.44693122563534430 + u * xm
    u = -2.11499494167371287 + u * xm
    u = 1.50819193781584896 + u * xm
    u = 0.354895765043919860 + u * xm
    t2 = u * u * u
    third = xe // 3 if xe >= 0 else -((-xe) // 3)
    ym = u * (t2 + 2.0 * xm) / (2.0 * t2 + xm) * _CBRT_FACTOR[2 + xe - 3 * third]
    return ym * _from_bits((third + 1023) << 52)


@njit(cache=True, error_model="numpy", inline="always")
def _hypot(a: float, b: float) -> float:
    """``math.hypot(a, b)``: CPython's ``math_hypot`` and ``vector_norm`` for two coordinates (it is
    correctly rounded, so its Veltkamp-split and fma versions agree)."""
    a = abs(a)
    b = abs(b)
    largest = 0.0
    if a > largest:
        largest = a
    if b > largest:
        largest = b
    if math.isinf(largest):
        return largest
    if math.isnan(a) or math.isnan(b):
        return _NAN
    if largest == 0.0:
        return largest
    biased = _bits(largest) >> 52
    if biased == 0 and math.frexp(largest)[1] < -1023:
        # vector_norm: below 2^-1024, ldexp(1, -e) would overflow; rescale by DBL_MIN and recurse once.
        return _DBL_MIN * _vector_norm(a / _DBL_MIN, b / _DBL_MIN, largest / _DBL_MIN)
    return _vector_norm(a, b, largest)


@njit(cache=True, error_model="numpy", inline="always")
def _vector_norm(a: float, b: float, largest: float) -> float:
    """CPython's ``vector_norm`` past its special cases: scale by ``2^-e`` (``frexp(largest) = (m, e)``),
    square exactly, sum with a compensated sum from 1, and correct the square root once."""
    biased = _bits(largest) >> 52
    if 0 < biased < 2045:
        scale = _from_bits((2045 - biased) << 52)  # ldexp(1.0, -e) = 2^(1022 - biased)
    else:
        scale = math.ldexp(1.0, -math.frexp(largest)[1])
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    for value in (a, b):
        hi, lo = _two_product(value * scale, value * scale)
        total = csum + hi
        frac2 += (csum - total) + hi
        csum = total
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _two_product(-h, h)
    total = csum + hi
    frac2 += (csum - total) + hi
    csum = total
    frac1 += lo
    h += (csum - 1.0 + (frac1 + frac2)) / (2.0 * h)
    return h / scale


@njit(cache=True, error_model="numpy", inline="always")
def _wrap(angle: float) -> float:
    """``base.wrap_angle_rad``: ``math.remainder(angle, 2 pi)`` with -pi mapped to pi.

    For ``|angle| < 3 pi`` the remainder is ``angle - n 2pi`` with ``n`` in {-1, 0, 1} (ties to even at
    ``|angle| = pi``), and the subtraction is exact (Sterbenz), so this equals it; that is every angle of
    an ordinary flight (a course just integrated, a heading error). Larger ones (a course after a
    diverging step) go to the C library's ``remainder``, exact as CPython's is.
    """
    if -3.0 * math.pi < angle < 3.0 * math.pi:
        while angle > math.pi:
            angle -= _TWO_PI
        while angle < -math.pi:
            angle += _TWO_PI
    else:
        angle = _remainder(angle, _TWO_PI)
    return math.pi if angle == -math.pi else angle


@njit(cache=True, error_model="numpy", inline="always")
def _clip(value: float, limit: float) -> float:
    """``q_learning._clip``."""
    return limit if value > limit else -limit if value < -limit else value


# ---------------------------------------------------------------------------------------------------
# The thermal field (MODELS.md §1-2).


@njit(cache=True, error_model="numpy", inline="always")
def _contribution(r: float, w_bar: float, r2bar: float, swd: float, we: float) -> float:
    """``allen._point_contribution``: ``w2 (1 - we / w_peak)`` of one thermal, without ``c``."""
    r2 = r2bar if r2bar > R2_FLOOR_M else R2_FLOOR_M
    x = r / r2
    if x >= 2.0:
        return 0.0
    q = 0.0011 * r2 + 0.14
    if 0.8 < q:
        q = 0.8
    row = 0
    while row < _MIDPOINTS.shape[0] and _MIDPOINTS[row] <= q:
        row += 1
    k1 = _SHAPE_K[row, 0]
    k2 = _SHAPE_K[row, 1]
    k3 = _SHAPE_K[row, 2]
    k4 = _SHAPE_K[row, 3]
    ws = 1.0 / (1.0 + (k1 * abs(x + k3)) ** k2) + k4 * x
    if not ws > 0.0:
        ws = 0.0
    wd = 0.0
    if r > q * r2:
        wd = swd * (math.pi / 6.0) * math.sin(math.pi * x)
        if not wd < 0.0:
            wd = 0.0
    bar_over_peak = (1.0 - q**3.0) / (3.0 * (1.0 - q))
    return w_bar * (ws / bar_over_peak + wd) - we * (ws + wd * bar_over_peak)


@njit(cache=True, error_model="numpy", inline="always")
def _refresh_lanes(lanes: np.ndarray, gen: np.ndarray, s, t: float, acting: np.ndarray) -> None:
    """Move every lane's pointer to its generation at ``t`` and copy that generation's height constants
    into ``acting`` (``A_INV_ZI``, ``A_ZI``, ``A_WSTAR``, ``A_PRESENT``); ``s.field_next_t_s`` becomes
    the next birth or death, before which no lane changes."""
    next_t = math.inf
    present = 0
    for lane in range(lanes.shape[0]):
        g = gen[lane]
        while lanes[lane, g, T_DEATH] <= t:
            g += 1
        gen[lane] = g
        if lanes[lane, g, T_BIRTH] > t:
            acting[A_PRESENT, lane] = 0.0
            next_t = min(next_t, lanes[lane, g, T_BIRTH])
            continue
        present = 1
        acting[A_PRESENT, lane] = 1.0
        acting[A_INV_ZI, lane] = lanes[lane, g, INV_ZI]
        acting[A_ZI, lane] = lanes[lane, g, ZI]
        acting[A_WSTAR, lane] = lanes[lane, g, WSTAR]
        next_t = min(next_t, lanes[lane, g, T_DEATH])
    s.field_next_t_s = next_t
    s.field_present = present
    s.field_t_s = _NAN  # the life coefficients are due again


@njit(cache=True, error_model="numpy", inline="always")
def _life_all(lanes: np.ndarray, gen: np.ndarray, t: float, acting: np.ndarray) -> None:
    """``lifecycle._point_life`` and the drifted centre of every present lane at ``t`` (``A_LIFE``,
    ``A_X``, ``A_Y``): RK4's k2 and k3, and its k4 and the new state, share them."""
    for lane in range(lanes.shape[0]):
        if acting[A_PRESENT, lane] == 0.0:
            continue
        g = gen[lane]
        a = abs(t - lanes[lane, g, TMID])
        c = 0.0
        if not a > lanes[lane, g, HALF_LIFE]:
            phase = a - lanes[lane, g, D]
            # 0.5 + 0.5 cos(rate max(phase, 0)) is exactly 1 at maturity: no cosine needed there.
            c = 0.5 + 0.5 * math.cos(lanes[lane, g, RATE] * phase) if phase > 0.0 else 1.0
        acting[A_LIFE, lane] = c
        acting[A_X, lane] = lanes[lane, g, XA] + lanes[lane, g, VX] * t
        acting[A_Y, lane] = lanes[lane, g, YA] + lanes[lane, g, VY] * t


@njit(cache=True, error_model="numpy", inline="always")
def _sink_terms(c, w_bar, r2bar, swd, disc, dx, dy, alive) -> tuple[float, bool]:
    """A lane's term of the sink's numerator (0 unless ``alive``) and whether the point may lie within
    2 r2 of it (beyond that for certain, its contribution is exactly 0)."""
    numerator = c * w_bar * (1.0 - swd) * disc
    r2 = r2bar if r2bar > R2_FLOOR_M else R2_FLOOR_M
    near = alive & (not dx * dx + dy * dy > _FAR * r2 * r2)
    return (numerator if alive else 0.0), near


@njit(cache=True, error_model="numpy", inline="always")
def _all_lanes(acting: np.ndarray, n: int, x: float, y: float, z: float, port: bool) -> int:
    """Every lane at the point, branch-free so that the compiler runs the lanes side by side in vector
    registers (each lane's arithmetic is unchanged): ``allen._point_heights``, ``pi r2bar^2`` (the
    lane's term of the covered area, 0 where it does not act), its term of the sink's numerator and
    whether the point is near it. Returns how many lanes ``_vertical_mps`` must redo one by one.

    The cube root is ``_cbrt``'s port with C's quotient ``xe / 3`` taken as ``-floor(-xe / 3)``
    (heights in (0, 0.9] have ``xe <= 0``) and the factor picked without a table; ``r2bar^2`` is
    ``_square``'s ``x * x``. ``H_FLAG`` is 0 where the lane does not act (absent, or the height is
    outside (0, 0.9]), 1 where the values stand, 2 where the square is undecided (about one lane in ten:
    ``_square`` calls ``pow``), 3 where the cube root is not ported (no port, a subnormal height).
    """
    redo = 0
    for i in range(n):
        h = z * acting[A_INV_ZI, i]
        bits = _bits(h)
        biased = bits >> 52
        xm = _from_bits((bits & _MANTISSA) | (1022 << 52))
        xe = biased - 1022
        u = 0.784932344976639262 - 0.145263899385486377 * xm
        u = -1.83469277483613086 + u * xm
        u = 2.44693122563534430 + u * xm
        u = -2.11499494167371287 + u * xm
        u = 1.50819193781584896 + u * xm
        u = 0.354895765043919860 + u * xm
        t2 = u * u * u
        third = -(((-xe) * 43691) >> 17)  # -((-xe) // 3) for 0 <= -xe < 2^16
        remainder = xe - 3 * third
        factor = _CBRT_FACTOR_M2 if remainder == -2 else (_CBRT_FACTOR_M1 if remainder == -1 else 1.0)
        ym = u * (t2 + 2.0 * xm) / (2.0 * t2 + xm) * factor
        cb = ym * _from_bits((third + 1023) << 52)
        w_bar = acting[A_WSTAR, i] * cb * (1.0 - 1.1 * h)
        r2bar = 0.102 * cb * (1.0 - 0.25 * h) * acting[A_ZI, i]
        swd = 2.5 * (h - 0.5)
        swd = swd if swd > 0.0 else 0.0
        square = r2bar * r2bar
        error = _fma(r2bar, r2bar, -square)
        square_bits = _bits(square)
        square_biased = square_bits >> 52
        exact = (
            (52 < square_biased)
            & (square_biased < 2047)
            & ((square_bits & _MANTISSA) != 0)
            & (abs(error) <= 0.45 * _from_bits((square_biased - 52) << 52))
        )
        disc = math.pi * square
        acts = (acting[A_PRESENT, i] != 0.0) & (0.0 < h) & (h <= CEILING_H)
        ported = port & (0 < biased) & (biased < 2047)
        c = acting[A_LIFE, i]
        numerator, near = _sink_terms(
            c, w_bar, r2bar, swd, disc, x - acting[A_X, i], y - acting[A_Y, i], acts & (c > 0.0)
        )
        acting[H_WBAR, i] = w_bar
        acting[H_R2BAR, i] = r2bar
        acting[H_SWD, i] = swd
        acting[H_COVER, i] = disc if acts else 0.0
        acting[H_NUMER, i] = numerator
        acting[H_NEAR, i] = 1.0 if near else 0.0
        acting[H_FLAG, i] = (1.0 if ported & exact else 2.0 if ported else 3.0) if acts else 0.0
        redo += acts & (not (ported & exact))
    return redo


@njit(cache=True, error_model="numpy", inline="always")
def _redo_lane(acting: np.ndarray, lane: int, x: float, y: float, z: float, two: float, port: bool) -> None:
    """``_all_lanes`` for one lane with ``_square`` (``H_FLAG`` 2) or also ``_cbrt`` (3) themselves."""
    if acting[H_FLAG, lane] == 2.0:
        w_bar, r2bar, swd = acting[H_WBAR, lane], acting[H_R2BAR, lane], acting[H_SWD, lane]
    else:
        h = z * acting[A_INV_ZI, lane]
        cb = _cbrt(h, port)
        w_bar = acting[A_WSTAR, lane] * cb * (1.0 - 1.1 * h)
        r2bar = 0.102 * cb * (1.0 - 0.25 * h) * acting[A_ZI, lane]
        swd = 2.5 * (h - 0.5)
        if not swd > 0.0:
            swd = 0.0
    disc = math.pi * _square(r2bar, two)
    c = acting[A_LIFE, lane]
    numerator, near = _sink_terms(
        c, w_bar, r2bar, swd, disc, x - acting[A_X, lane], y - acting[A_Y, lane], c > 0.0
    )
    acting[H_WBAR, lane] = w_bar
    acting[H_R2BAR, lane] = r2bar
    acting[H_SWD, lane] = swd
    acting[H_COVER, lane] = disc
    acting[H_NUMER, lane] = numerator
    acting[H_NEAR, lane] = 1.0 if near else 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _vertical_mps(
    lanes: np.ndarray,
    gen: np.ndarray,
    s,
    area: float,
    x: float,
    y: float,
    z: float,
    t: float,
    acting: np.ndarray,
    two: float,
    cbrt_port: bool,
) -> tuple[bool, float]:
    """``ThermalField._point_vertical`` over the thermals present at ``t``: ``(any present, w)``.

    Lanes are in the field's window order (scripted thermals, then the random slots), and the covered
    area and the sink's numerator add their terms in that order, as the reference does; a lane that
    does not act adds 0.0, which leaves those sums (never -0.0: every term is >= 0) unchanged.
    ``acting`` (``layout.ACTING_ROWS`` x lanes) is scratch: rows ``A_C..A_SWD`` collect the thermals
    that act at the point, one per column; per lane, the others keep its current generation
    (``_refresh_lanes``), its life coefficient and centre at the last instant (``_life_all``) and its
    values at the point (``_all_lanes``).
    """
    if t >= s.field_next_t_s:
        _refresh_lanes(lanes, gen, s, t, acting)
    if t != s.field_t_s:
        _life_all(lanes, gen, t, acting)
        s.field_t_s = t
    n_lanes = lanes.shape[0]
    if _all_lanes(acting, n_lanes, x, y, z, cbrt_port != 0):
        for lane in range(n_lanes):
            if acting[H_FLAG, lane] > 1.0:
                _redo_lane(acting, lane, x, y, z, two, cbrt_port)
    numerator = 0.0
    covered = 0.0
    for lane in range(n_lanes):
        covered += acting[H_COVER, lane]
        numerator += acting[H_NUMER, lane]
    n_acting = 0
    for lane in range(n_lanes):
        if acting[H_NEAR, lane] != 0.0:
            acting[A_C, n_acting] = acting[A_LIFE, lane]
            acting[A_R, n_acting] = _hypot(x - acting[A_X, lane], y - acting[A_Y, lane])
            acting[A_WBAR, n_acting] = acting[H_WBAR, lane]
            acting[A_R2BAR, n_acting] = acting[H_R2BAR, lane]
            acting[A_SWD, n_acting] = acting[H_SWD, lane]
            n_acting += 1
    we = -numerator / (area - covered)
    if not we < 0.0:
        we = 0.0
    total = 0.0
    for i in range(n_acting):
        total += acting[A_C, i] * _contribution(
            acting[A_R, i], acting[A_WBAR, i], acting[A_R2BAR, i], acting[A_SWD, i], we
        )
    return s.field_present != 0, we + total


@njit(cache=True, error_model="numpy", inline="always")
def _wind(p, s, lanes, gen, noise, noise_k0, x, y, z, t, acting) -> tuple[float, float, float]:
    """``ThermalField.wind_at`` at one point: ``(ambient + noise)`` then ``+ vertical`` on 'up'."""
    wn = p.ambient_north_mps
    we = p.ambient_east_mps
    wu = p.ambient_up_mps
    if p.has_noise:
        row = math.floor(t * p.inv_noise_dt + _INTERVAL_EPS) - noise_k0
        if row < 0 or row >= noise.shape[0]:
            s.error = ERR_NOISE
            return _NAN, _NAN, _NAN
        wn = wn + noise[row, 0]
        we = we + noise[row, 1]
        wu = wu + noise[row, 2]
    present, w = _vertical_mps(lanes, gen, s, p.area_m2, x, y, z, t, acting, p.pow_two, p.cbrt_port)
    if present:
        wu += w
    return wn, we, wu


# ---------------------------------------------------------------------------------------------------
# The point mass (MODELS.md §3).


@njit(cache=True, error_model="numpy", inline="always")
def _density(p, z: float) -> float:
    """``point_mass.isa_density_kgpm3`` when ``isa``, else the fixed density."""
    if not p.isa:
        return p.rho_kgpm3
    if z <= _ISA_TROPOPAUSE_M:
        return RHO_SEA_LEVEL_KGPM3 * (1.0 - _ISA_LAPSE_KPM * z / _ISA_T0_K) ** _ISA_EXPONENT
    return _ISA_RHO11_KGPM3 * math.exp(-_ISA_G0_MPS2 * (z - _ISA_TROPOPAUSE_M) / (_ISA_R_JPKGK * _ISA_T11_K))


@njit(cache=True, error_model="numpy", inline="always")
def _rates(p, V, gamma, chi, ca, sa, cb, sb, cm, sm, wn, we, wu, rho):
    """``point_mass._rates``: ``(xdot, ydot, zdot, Vdot, gammadot, chidot, alpha_w, beta_w, |va|)``."""
    cg = math.cos(gamma)
    sg = math.sin(gamma)
    cc = math.cos(chi)
    sc = math.sin(chi)

    w_V = cg * (wn * cc + we * sc) + wu * sg
    w_gamma = -sg * (wn * cc + we * sc) + wu * cg
    w_chi = -wn * sc + we * cc
    ax = V - w_V
    ay = sm * w_gamma - cm * w_chi
    az = sm * w_chi + cm * w_gamma

    u = ca * cb * ax - ca * sb * ay - sa * az
    v = sb * ax + cb * ay
    w = sa * cb * ax - sa * sb * ay + ca * az
    r = math.sqrt(u * u + w * w)
    A = math.sqrt(r * r + v * v)
    if not (abs(V) > _TINY and r > _TINY and abs(cg) > _TINY):
        return (_NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN)
    alpha_w = math.atan2(w, u)
    beta_w = math.atan2(v, r)

    CL = p.CLalpha_per_rad * (alpha_w - p.alpha0_rad)
    CC = p.CCbeta_per_rad * beta_w
    CD = p.CD0 + p.CdL * _square(CL - p.CLmin, p.pow_two) + p.induced_k * (CL * CL + CC * CC * p.S_over_SV)
    qS = 0.5 * rho * A * A * p.wing_area_m2
    L = qS * CL
    C = qS * CC
    Dr = qS * CD

    D_A = Dr / A
    L_r = L / r
    C_rA = C / (r * A)
    Fbx = -D_A * u + C_rA * u * v + L_r * w
    Fby = -D_A * v - C_rA * r * r
    Fbz = -D_A * w + C_rA * w * v - L_r * u

    Fwx = ca * cb * Fbx + sb * Fby + sa * cb * Fbz
    Fwy = -ca * sb * Fbx + cb * Fby - sa * sb * Fbz
    Fwz = -sa * Fbx + ca * Fbz

    m = p.mass_kg
    Vcg = V * cg
    return (
        Vcg * cc,
        Vcg * sc,
        V * sg,
        Fwx / m - G_MPS2 * sg,
        ((-sm * Fwy - cm * Fwz) / m - G_MPS2 * cg) / V,
        (cm * Fwy - sm * Fwz) / (m * Vcg),
        alpha_w,
        beta_w,
        A,
    )


@njit(cache=True, error_model="numpy", inline="always")
def _trig(alpha: float, beta: float, mu: float):
    return (math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta), math.cos(mu), math.sin(mu))


@njit(cache=True, error_model="numpy", inline="always")
def _axpy(x, h: float, k):
    """``[xi + h * ki for xi, ki in zip(x, k)]``, as ``integrators.rk4_step`` forms its stages."""
    return (
        x[0] + h * k[0],
        x[1] + h * k[1],
        x[2] + h * k[2],
        x[3] + h * k[3],
        x[4] + h * k[4],
        x[5] + h * k[5],
    )


@njit(cache=True, error_model="numpy", inline="always")
def _finite_sum(x) -> bool:
    """``math.isfinite(sum(x))``."""
    return math.isfinite(x[0] + x[1] + x[2] + x[3] + x[4] + x[5])


@njit(cache=True, error_model="numpy")
def _physics_step(p, s, lanes, gen, noise, noise_k0, acting, integrate: bool) -> bool:
    """``PointMassGlider.step`` holding the roll-out's command over ``physics_dt_s`` (``integrate``), or
    ``PointMassGlider.reset``'s entry of the current state (not ``integrate``). False when the new state
    cannot be entered (the status is then set as the reference sets it, the state left unchanged).

    The stages run in one loop so that the wind and the rates have one call site (small compiled code):
    stage 0 is ``k1`` at ``(t, x)``, skipped when the derivative cached by the last ``_enter`` was taken
    with the same angles, and otherwise taken with the wind ``_enter`` found there (the field is a pure
    function of position and time); 1-3 are RK4's ``k2..k4`` (``integrators.rk4_step``); the last is
    ``PointMassGlider._enter`` at the new state.
    """
    alpha, beta, mu = s.cmd_alpha_rad, s.cmd_beta_rad, s.cmd_mu_rad
    if not (math.isfinite(alpha) and math.isfinite(beta) and math.isfinite(mu)):
        s.error = ERR_COMMAND
        return False
    ca, sa, cb, sb, cm, sm = _trig(alpha, beta, mu)
    dt = p.physics_dt_s
    half = 0.5 * dt
    t = s.t_s
    x = (s.x_m, s.y_m, s.z_m, s.V_mps, s.gamma_rad, s.chi_rad)
    k1 = k2 = k3 = k4 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    last = (4 if p.rk4 else 1) if integrate else 0
    stage = 0
    if integrate and s.k_valid and alpha == s.k_alpha_rad and beta == s.k_beta_rad and mu == s.k_mu_rad:
        k1 = (s.k0, s.k1, s.k2, s.k3, s.k4, s.k5)
        stage = 1
    while True:
        xs, ts = x, t
        if stage == last:
            if integrate:
                if p.rk4:
                    sixth = dt / 6.0
                    xs = (
                        x[0] + sixth * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
                        x[1] + sixth * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
                        x[2] + sixth * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
                        x[3] + sixth * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
                        x[4] + sixth * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
                        x[5] + sixth * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
                    )
                else:
                    xs = _axpy(x, dt, k1)
                if math.isfinite(xs[5]):
                    xs = (xs[0], xs[1], xs[2], xs[3], xs[4], _wrap(xs[5]))
                ts = t + dt
            if not _finite_sum(xs):
                break
        elif stage == 1:
            xs, ts = _axpy(x, half, k1), t + half
        elif stage == 2:
            xs, ts = _axpy(x, half, k2), t + half
        elif stage == 3:
            xs, ts = _axpy(x, dt, k3), t + dt
        if stage == 0 and integrate:
            # k1 is taken at the current state, where _enter already asked the field for the wind.
            wn, we, wu = s.wind_north_mps, s.wind_east_mps, s.wind_up_mps
        else:
            wn, we, wu = _wind(p, s, lanes, gen, noise, noise_k0, xs[0], xs[1], xs[2], ts, acting)
        r = _rates(p, xs[3], xs[4], xs[5], ca, sa, cb, sb, cm, sm, wn, we, wu, _density(p, xs[2]))
        if stage == last:
            if math.isfinite(r[0] + r[1] + r[2] + r[3] + r[4] + r[5] + r[6] + r[7] + r[8] + wn + we + wu):
                _enter(p, s, xs, ts, alpha, beta, mu, wn, we, wu, r)
                return True
            break
        k = (r[0], r[1], r[2], r[3], r[4], r[5])
        if stage == 0:
            k1 = k
        elif stage == 1:
            k2 = k
        elif stage == 2:
            k3 = k
        else:
            k4 = k
        stage += 1
    # PointMassGlider.step: singular at the new state (V through zero within the step, or a failure).
    if integrate:
        s.status = ZERO_SPEED if _finite_sum(xs) and xs[3] < MIN_SPEED_MPS else NON_FINITE
    return False


@njit(cache=True, error_model="numpy", inline="always")
def _enter(p, s, x, t, alpha, beta, mu, wn, we, wu, r) -> None:
    """``PointMassGlider._enter`` once the wind ``(wn, we, wu)`` and rates ``r`` at ``x`` are known
    finite: the flight-end checks, then the new AircraftState and the cached derivative."""
    z, V, gamma = x[2], x[3], x[4]
    alpha_w, airspeed = r[6], r[8]
    if z <= 0.0:
        status = GROUND_CONTACT
    elif V < MIN_SPEED_MPS or airspeed < MIN_SPEED_MPS:
        status = ZERO_SPEED
    elif abs(gamma) > GAMMA_LIMIT_RAD:
        status = LOSS_OF_CONTROL
    elif not p.alpha_min_rad <= alpha_w <= p.alpha_max_rad:
        status = STALL
    else:
        status = FLYING
    s.t_s = t
    s.x_m = x[0]
    s.y_m = x[1]
    s.z_m = z
    s.V_mps = V
    s.gamma_rad = gamma
    s.chi_rad = x[5]
    s.alpha_rad = alpha
    s.beta_rad = beta
    s.mu_rad = mu
    s.zdot_mps = r[2]
    s.gammadot_radps = r[4]
    s.energy_height_m = z + V * V / (2.0 * G_MPS2)
    s.energy_rate_mps = r[2] + V * r[3] / G_MPS2
    s.airspeed_mps = airspeed
    s.wind_north_mps = wn
    s.wind_east_mps = we
    s.wind_up_mps = wu
    s.status = status
    s.alpha_air_rad = r[6]
    s.beta_air_rad = r[7]
    s.k_valid = 1
    s.k_alpha_rad = alpha
    s.k_beta_rad = beta
    s.k_mu_rad = mu
    s.k0, s.k1, s.k2, s.k3, s.k4, s.k5 = r[0], r[1], r[2], r[3], r[4], r[5]


# ---------------------------------------------------------------------------------------------------
# The Q-learner (MODELS.md §4) and its alpha policy.


@njit(cache=True, error_model="numpy", inline="always")
def _features(F: np.ndarray, row: int, x1: float, x2: float, x3: float, x4: float) -> None:
    """``Reading.features`` for one row: ``x_p x_q`` over ``0 <= p <= q <= 4`` with ``x_0 = 1``."""
    F[row, 0] = 1.0 * 1.0
    F[row, 1] = 1.0 * x1
    F[row, 2] = 1.0 * x2
    F[row, 3] = 1.0 * x3
    F[row, 4] = 1.0 * x4
    F[row, 5] = x1 * x1
    F[row, 6] = x1 * x2
    F[row, 7] = x1 * x3
    F[row, 8] = x1 * x4
    F[row, 9] = x2 * x2
    F[row, 10] = x2 * x3
    F[row, 11] = x2 * x4
    F[row, 12] = x3 * x3
    F[row, 13] = x3 * x4
    F[row, 14] = x4 * x4


@njit(cache=True, error_model="numpy", inline="always")
def _dot(theta: np.ndarray, offset: int, F: np.ndarray, row: int) -> float:
    total = 0.0
    for f in range(N_FEATURES):
        total += F[row, f] * theta[offset + f]
    return total


@njit(cache=True, error_model="numpy")
def _q_values(p, theta: np.ndarray, F: np.ndarray, q: np.ndarray) -> None:
    """``Reading.q_values``: ``Q(s, a) = theta . phi(s, a)`` (per_action: ``theta_a . phi(s)``), by
    numpy's own ``dot`` (its BLAS) where ``engine`` found it: the reference breaks ties between actions
    by exact equality, so the Q-values must round as ``np.dot`` rounds them."""
    if p.blas_dgemv != 0:
        if p.reading == 1:
            _cblas_dgemv(p.blas_dgemv, p.n_actions, N_FEATURES, theta, F[0], q)
        else:
            _cblas_dgemv(p.blas_dgemv, p.n_actions, N_FEATURES, F, theta, q)
        return
    for a in range(p.n_actions):
        if p.reading == 1:
            q[a] = _dot(theta, a * N_FEATURES, F, 0)
        else:
            q[a] = _dot(theta, 0, F, a)


@njit(cache=True, error_model="numpy")
def _observe(p, s, mu: float, beta: float, theta, F, q, eff) -> None:
    """``QLearningController._observe``: features of every action at the state, and their Q-values.

    ``eff`` receives ``(eff_dmu[0..2], eff_dbeta[0..2])`` for the commanded pair ``(mu, beta)``.
    """
    eff[0] = _clip(mu - p.dmu_rad, p.mu_max_rad) - mu
    eff[1] = 0.0
    eff[2] = _clip(mu + p.dmu_rad, p.mu_max_rad) - mu
    eff[3] = _clip(beta - p.dbeta_rad, p.beta_max_rad) - beta
    eff[4] = 0.0
    eff[5] = _clip(beta + p.dbeta_rad, p.beta_max_rad) - beta
    x1 = math.tanh(p.gain_zdot * s.zdot_mps)
    x2 = math.tanh(p.gain_gammadot * s.gammadot_radps)
    if p.reading == 0:  # post_action
        b0 = math.tanh(p.gain_beta * (s.beta_rad + eff[3]))
        b1 = math.tanh(p.gain_beta * (s.beta_rad + eff[4]))
        b2 = math.tanh(p.gain_beta * (s.beta_rad + eff[5]))
        for i in range(3):
            m = math.tanh(p.gain_mu * (s.mu_rad + eff[i]))
            _features(F, 3 * i, x1, x2, m, b0)
            _features(F, 3 * i + 1, x1, x2, m, b1)
            _features(F, 3 * i + 2, x1, x2, m, b2)
    elif p.reading == 1:  # per_action
        _features(F, 0, x1, x2, math.tanh(p.gain_mu * s.mu_rad), math.tanh(p.gain_beta * s.beta_rad))
    else:  # increment
        m = math.tanh(p.gain_mu * s.mu_rad)
        inv = 1.0 / p.dmu_rad
        for i in range(3):
            _features(F, i, x1, x2, m, eff[i] * inv)
    _q_values(p, theta, F, q)


@njit(cache=True, error_model="numpy", inline="always")
def _q_max(q: np.ndarray, n: int) -> float:
    """Python's ``max(list)``: the first element, replaced by any later one that compares greater."""
    best = q[0]
    for a in range(1, n):
        if q[a] > best:
            best = q[a]
    return best


@njit(cache=True, error_model="numpy")
def _update(p, s, theta, phi_prev, F, q) -> None:
    """``QLearningController._update``: reward from the two energy heights, TD step on theta."""
    dt = s.t_s - s.t_prev_s
    energy_rate = (s.energy_height_m - s.E_prev_m) / dt
    reward = p.reward_scale * (energy_rate - p.reward_baseline_mps)
    delta = reward + p.discount * _q_max(q, p.n_actions) - s.q_prev
    step = p.learning_rate * delta
    offset = s.a_prev * N_FEATURES if p.reading == 1 else 0
    for f in range(N_FEATURES):
        theta[offset + f] += step * phi_prev[f]
    _q_values(p, theta, F, q)
    s.measured_energy_rate_mps = energy_rate
    s.reward_mps = reward
    s.td_error = delta
    s.updated = 1


@njit(cache=True, error_model="numpy", inline="always")
def _uniform(s, uniforms: np.ndarray) -> float:
    """The next U[0, 1) of the learner's exploration stream."""
    i = s.u_next
    if i >= s.u_len:
        s.error = ERR_UNIFORMS
        return 0.5
    s.u_next = i + 1
    return uniforms[i]


@njit(cache=True, error_model="numpy")
def _alpha(p, s) -> float:
    """``ConstantAlpha`` / ``GammadotDamping`` / ``AirRelativeAlpha``.alpha_rad(state)."""
    if p.alpha_mode == 0:
        return p.alpha_0_rad
    if p.alpha_mode == 1:
        delta = -p.alpha_k_q_s * s.gammadot_radps
        limit = p.alpha_authority_rad
        return p.alpha_0_rad + (limit if delta > limit else -limit if delta < -limit else delta)
    if math.isfinite(s.alpha_air_rad):
        return p.alpha_0_rad - (s.alpha_air_rad - s.alpha_rad)
    # control.alpha.wind_angle_of_attack_rad
    sg, cg = math.sin(s.gamma_rad), math.cos(s.gamma_rad)
    sc, cc = math.sin(s.chi_rad), math.cos(s.chi_rad)
    sm, cm = math.sin(s.mu_rad), math.cos(s.mu_rad)
    wn, we, wu = s.wind_north_mps, s.wind_east_mps, s.wind_up_mps
    along = wn * cg * cc + we * cg * sc + wu * sg
    up = sm * (-wn * sc + we * cc) + cm * (-wn * sg * cc - we * sg * sc + wu * cg)
    return p.alpha_0_rad - math.atan2(up, s.V_mps - along)


@njit(cache=True, error_model="numpy")
def _choose(p, s, phi_prev, F, q, eff, uniforms) -> None:
    """``QLearningController._choose``: epsilon-greedy action, applied to the commanded pair."""
    n = p.n_actions
    if _uniform(s, uniforms) < p.epsilon:
        action = int(_uniform(s, uniforms) * n)
        s.exploratory = 1
    else:
        q_max = _q_max(q, n)
        count = 0
        for a in range(n):
            if q[a] == q_max:
                count += 1
        if count == 0:
            s.error = ERR_Q_NONFINITE
            return
        pick = 0 if count == 1 else int(_uniform(s, uniforms) * count)
        action = -1
        for a in range(n):
            if q[a] == q_max:
                if pick == 0:
                    action = a
                    break
                pick -= 1
        s.exploratory = 0
    s.action = action
    if n == 9:
        i, j = action // 3, action % 3
    else:
        i, j = action, 1
    s.mu_cmd_rad += eff[i]
    s.beta_cmd_rad += eff[3 + j]
    row = 0 if p.reading == 1 else action
    for f in range(N_FEATURES):
        phi_prev[f] = F[row, f]
    s.q_prev = q[action]
    s.a_prev = action
    s.E_prev_m = s.energy_height_m
    s.t_prev_s = s.t_s
    s.pending = 1
    s.alpha_cmd_rad = _alpha(p, s)
    s.cmd_alpha_rad = s.alpha_cmd_rad
    s.cmd_beta_rad = s.beta_cmd_rad
    s.cmd_mu_rad = s.mu_cmd_rad


@njit(cache=True, error_model="numpy", inline="always")
def _clear_log(s) -> None:
    s.reward_mps = _NAN
    s.measured_energy_rate_mps = _NAN
    s.td_error = _NAN
    s.updated = 0


@njit(cache=True, error_model="numpy", inline="always")
def _sync_commands(p, s) -> None:
    s.mu_cmd_rad = _clip(s.mu_rad, p.mu_max_rad)
    s.beta_cmd_rad = _clip(s.beta_rad, p.beta_max_rad) if p.n_actions == 9 else 0.0


@njit(cache=True, error_model="numpy")
def _learner_reset(p, s, theta, phi_prev, F, q, eff, uniforms) -> None:
    """``QLearningController.reset``."""
    s.pending = 0
    s.resync = 0
    _sync_commands(p, s)
    _clear_log(s)
    _observe(p, s, s.mu_cmd_rad, s.beta_cmd_rad, theta, F, q, eff)
    _choose(p, s, phi_prev, F, q, eff, uniforms)


@njit(cache=True, error_model="numpy")
def _learner_act(p, s, theta, phi_prev, F, q, eff, uniforms) -> None:
    """``QLearningController.act``."""
    if s.resync:
        _sync_commands(p, s)
        s.resync = 0
    _observe(p, s, s.mu_cmd_rad, s.beta_cmd_rad, theta, F, q, eff)
    if s.pending:
        _update(p, s, theta, phi_prev, F, q)
    else:
        _clear_log(s)
    _choose(p, s, phi_prev, F, q, eff, uniforms)


@njit(cache=True, error_model="numpy", inline="always")
def _learner_pause(s) -> None:
    s.pending = 0
    s.resync = 1
    _clear_log(s)


# ---------------------------------------------------------------------------------------------------
# The arena guard.


@njit(cache=True, error_model="numpy")
def _distance(p, s) -> float:
    s.arena_distance_m = _hypot(s.x_m - p.centre_x_m, s.y_m - p.centre_y_m)
    return s.arena_distance_m


@njit(cache=True, error_model="numpy")
def _steer(p, s) -> None:
    """``ArenaGuard._steer``: bank towards the centre at a limited roll rate."""
    bearing = math.atan2(p.centre_y_m - s.y_m, p.centre_x_m - s.x_m)
    error = _wrap(bearing - s.chi_rad)
    if s.turn_sign != 0:
        if abs(error) <= p.heading_tolerance_rad:
            s.turn_sign = 0
    elif abs(error) > 2.0 * p.heading_tolerance_rad:
        s.turn_sign = 1 if error > 0.0 else -1
    change = s.turn_sign * p.guard_bank_rad - s.guard_mu_cmd_rad
    step = p.max_bank_step_rad
    s.guard_mu_cmd_rad += step if change > step else -step if change < -step else change
    s.cmd_alpha_rad = _alpha(p, s)
    s.cmd_beta_rad = 0.0
    s.cmd_mu_rad = s.guard_mu_cmd_rad


@njit(cache=True, error_model="numpy")
def _take_over(p, s) -> None:
    _learner_pause(s)
    s.guard_active = 1
    s.turn_sign = 0
    s.guard_mu_cmd_rad = s.mu_rad
    _steer(p, s)


@njit(cache=True, error_model="numpy")
def _guard_reset(p, s, theta, phi_prev, F, q, eff, uniforms) -> None:
    """``ArenaGuard.reset``."""
    s.guard_active = 0
    _learner_reset(p, s, theta, phi_prev, F, q, eff, uniforms)
    if _distance(p, s) > p.arena_radius_m and p.guard_enabled:
        _take_over(p, s)


@njit(cache=True, error_model="numpy")
def _guard_act(p, s, theta, phi_prev, F, q, eff, uniforms) -> None:
    """``ArenaGuard.act``."""
    r = _distance(p, s)
    if not p.guard_enabled:
        _learner_act(p, s, theta, phi_prev, F, q, eff, uniforms)
    elif s.guard_active:
        if r < p.enter_radius_m:
            s.guard_active = 0
            _learner_act(p, s, theta, phi_prev, F, q, eff, uniforms)
        else:
            _steer(p, s)
    elif r > p.arena_radius_m:
        _take_over(p, s)
    else:
        _learner_act(p, s, theta, phi_prev, F, q, eff, uniforms)


# ---------------------------------------------------------------------------------------------------
# The loop (sim.fly) and its log (sim._Recorder).


@njit(cache=True, error_model="numpy")
def _record(p, s, theta, force, traj, traj_n, theta_log, theta_n, therm, therm_n) -> None:
    """``_Recorder.record``: a trajectory row, a thermal-log time and a theta row when due."""
    step = s.step
    if force or step % p.log_every == 0:
        row = traj[traj_n[0]]
        row[0] = s.t_s
        row[1] = s.x_m
        row[2] = s.y_m
        row[3] = s.z_m
        row[4] = s.V_mps
        row[5] = s.gamma_rad
        row[6] = s.chi_rad
        row[7] = s.alpha_rad
        row[8] = s.beta_rad
        row[9] = s.mu_rad
        row[10] = s.zdot_mps
        row[11] = s.gammadot_radps
        row[12] = s.energy_height_m
        row[13] = s.energy_rate_mps
        row[14] = s.airspeed_mps
        row[15] = s.wind_north_mps
        row[16] = s.wind_east_mps
        row[17] = s.wind_up_mps
        row[18] = s.alpha_air_rad
        row[19] = s.beta_air_rad
        row[20] = s.cmd_alpha_rad
        row[21] = s.cmd_beta_rad
        row[22] = s.cmd_mu_rad
        row[23] = s.reward_mps
        row[24] = s.measured_energy_rate_mps
        row[25] = s.td_error
        row[26] = float(s.updated)
        size = p.n_actions * N_FEATURES if p.reading == 1 else N_FEATURES
        if p.blas_ddot != 0:
            square = _cblas_ddot(p.blas_ddot, size, theta)  # np.linalg.norm: sqrt(x.dot(x))
        else:
            square = 0.0
            for f in range(size):
                square += theta[f] * theta[f]
        row[27] = math.sqrt(square)
        row[28] = float(s.exploratory)
        row[29] = float(s.action)
        row[30] = s.mu_cmd_rad
        row[31] = s.beta_cmd_rad
        row[32] = s.alpha_cmd_rad
        row[33] = float(s.guard_active)
        row[34] = s.arena_distance_m
        traj_n[0] += 1
    if force or step % p.thermal_every == 0:
        therm[therm_n[0], 0] = s.t_s
        therm[therm_n[0], 1] = s.z_m
        therm_n[0] += 1
    if force or step % p.theta_every == 0:
        row = theta_log[theta_n[0]]
        row[0] = s.t_s
        for f in range(theta.shape[0]):
            row[1 + f] = theta[f]
        theta_n[0] += 1


@njit(cache=True, error_model="numpy")
def _advance(
    p, s, theta, phi_prev, lanes, gen, noise, noise_k0, uniforms, n_chunk,
    traj, traj_n, theta_log, theta_n, therm, therm_n, acting, F, q, eff,
) -> None:  # fmt: skip
    """``sim.fly`` for one roll-out, for up to ``n_chunk`` control steps (the first call also resets).

    ``acting`` (``layout.ACTING_ROWS`` x lanes, see ``_vertical_mps``), ``F`` (9 x 15), ``q`` (9) and
    ``eff`` (6) are scratch.
    """
    if not s.started:
        s.started = 1
        s.step = 0
        s.t_s = 0.0
        s.k_valid = 0
        s.x_m, s.y_m, s.z_m = p.init_x_m, p.init_y_m, p.init_z_m
        s.V_mps, s.gamma_rad, s.chi_rad = p.init_V_mps, p.init_gamma_rad, p.init_chi_rad
        s.cmd_alpha_rad, s.cmd_beta_rad, s.cmd_mu_rad = p.init_alpha_rad, p.init_beta_rad, p.init_mu_rad
        if not _physics_step(p, s, lanes, gen, noise, noise_k0, acting, False):
            s.status = NON_FINITE
            if not s.error:
                s.error = ERR_INITIAL
            s.done = 1
            return
        _guard_reset(p, s, theta, phi_prev, F, q, eff, uniforms)
        _record(p, s, theta, True, traj, traj_n, theta_log, theta_n, therm, therm_n)
        if s.error or p.n_steps == 0 or s.status != FLYING:  # a start already ended: no step is flown
            s.done = 1
            return
    for _ in range(n_chunk):
        if s.done:
            return
        s.step += 1
        for _sub in range(p.substeps):
            _physics_step(p, s, lanes, gen, noise, noise_k0, acting, True)
            if s.status != FLYING or s.error:
                break
        logged = False
        if s.status == FLYING and not s.error:
            _guard_act(p, s, theta, phi_prev, F, q, eff, uniforms)
            if not s.error:
                _record(p, s, theta, False, traj, traj_n, theta_log, theta_n, therm, therm_n)
                logged = s.step % p.log_every == 0
                if s.step < p.n_steps:
                    continue
        # The flight is over (ended in its physics, failed or complete): sim.fly's final forced record,
        # unless this step's state is already the log's last row.
        s.done = 1
        if not logged:
            _record(p, s, theta, True, traj, traj_n, theta_log, theta_n, therm, therm_n)
        return


@njit(cache=True, error_model="numpy")
def advance_serial(
    params, st, theta, phi_prev, lanes, gen, noise, noise_k0, uniforms, n_chunk,
    traj, traj_n, theta_log, theta_n, therm, therm_n, acting, F, q, eff,
) -> None:  # fmt: skip
    """Advance every roll-out by up to ``n_chunk`` control steps, one after the other."""
    for k in range(params.shape[0]):
        _advance(
            params[k], st[k], _borrowed(theta[k]), _borrowed(phi_prev[k]), _borrowed(lanes[k]),
            _borrowed(gen[k]), _borrowed(noise[k]), noise_k0[k], _borrowed(uniforms[k]), n_chunk,
            _borrowed(traj[k]), _borrowed(traj_n[k:k + 1]), _borrowed(theta_log[k]),
            _borrowed(theta_n[k:k + 1]), _borrowed(therm[k]), _borrowed(therm_n[k:k + 1]),
            _borrowed(acting[k]), _borrowed(F[k]), _borrowed(q[k]), _borrowed(eff[k]),
        )  # fmt: skip


@njit(cache=True, error_model="numpy", parallel=True)
def advance_parallel(
    params, st, theta, phi_prev, lanes, gen, noise, noise_k0, uniforms, n_chunk,
    traj, traj_n, theta_log, theta_n, therm, therm_n, acting, F, q, eff,
) -> None:  # fmt: skip
    """``advance_serial`` with the roll-outs spread over the CPU's cores (they share nothing)."""
    for k in prange(params.shape[0]):
        _advance(
            params[k], st[k], _borrowed(theta[k]), _borrowed(phi_prev[k]), _borrowed(lanes[k]),
            _borrowed(gen[k]), _borrowed(noise[k]), noise_k0[k], _borrowed(uniforms[k]), n_chunk,
            _borrowed(traj[k]), _borrowed(traj_n[k:k + 1]), _borrowed(theta_log[k]),
            _borrowed(theta_n[k:k + 1]), _borrowed(therm[k]), _borrowed(therm_n[k:k + 1]),
            _borrowed(acting[k]), _borrowed(F[k]), _borrowed(q[k]), _borrowed(eff[k]),
        )  # fmt: skip


# ---------------------------------------------------------------------------------------------------
# Element-wise entry points of the arithmetic transcriptions, for the start-up check and the tests.


@njit(cache=True, error_model="numpy")
def cbrt_many(values: np.ndarray, port: bool) -> np.ndarray:
    out = np.empty_like(values)
    for i in range(values.shape[0]):
        out[i] = _cbrt(values[i], port)
    return out


@njit(cache=True, error_model="numpy")
def square_many(values: np.ndarray, two: float) -> np.ndarray:
    out = np.empty_like(values)
    for i in range(values.shape[0]):
        out[i] = _square(values[i], two)
    return out


@njit(cache=True, error_model="numpy")
def hypot_many(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty_like(a)
    for i in range(a.shape[0]):
        out[i] = _hypot(a[i], b[i])
    return out


@njit(cache=True, error_model="numpy")
def gemv_many(address: int, matrices: np.ndarray, vector: np.ndarray) -> np.ndarray:
    out = np.empty(matrices.shape[:2])
    for i in range(matrices.shape[0]):
        _cblas_dgemv(address, matrices.shape[1], matrices.shape[2], matrices[i], vector, out[i])
    return out


@njit(cache=True, error_model="numpy")
def self_dot_many(address: int, vectors: np.ndarray) -> np.ndarray:
    out = np.empty(vectors.shape[0])
    for i in range(vectors.shape[0]):
        out[i] = _cblas_ddot(address, vectors.shape[1], vectors[i])
    return out


@njit(cache=True, error_model="numpy")
def wrap_many(angles: np.ndarray) -> np.ndarray:
    out = np.empty_like(angles)
    for i in range(angles.shape[0]):
        out[i] = _wrap(angles[i])
    return out


@njit(cache=True, error_model="numpy")
def decide_many(params, st, theta, phi_prev, uniforms, F, q, eff, n: int, dt_s: float) -> None:
    """``n`` decisions of roll-out 0's guarded learner (``_guard_act``: observe, TD update, epsilon-greedy
    choice), each on its state moved on by ``dt_s`` (with 1 mm of energy height gained): what one
    control period costs the controller, for the benchmarks."""
    p = params[0]
    s = st[0]
    for _ in range(n):
        s.t_s += dt_s
        s.energy_height_m += 1e-3
        s.u_next = 0
        _guard_act(
            p, s, _borrowed(theta[0]), _borrowed(phi_prev[0]), _borrowed(F[0]), _borrowed(q[0]),
            _borrowed(eff[0]), _borrowed(uniforms[0]),
        )  # fmt: skip
