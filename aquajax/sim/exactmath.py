"""``exp`` and ``log`` of float32 arrays that give each element the same bits whatever the batch.

XLA:CPU replaces ``exp`` and ``log`` of a vector of 1, 2, 4, 8 or 16 floats by its own inlined
polynomials (Cephes' expf and logf), but leaves a vector of another width (a batch of 5 runs, or
the 3, 5 or 6 runs left after the full vectors of a batch of 11, 13 or 14) to the C library's
``expf``/``logf``, which round differently in about one value in ten (by one ulp). Which width a
fusion uses depends on the batch's size, its split over devices and the fusion itself, so a run's
exploration probability and growth step, and after enough episodes its whole trajectory, depended
on the batch it trained in. These functions are those polynomials written out in elementwise
arithmetic (+, -, *, floor, integer shifts, bit casts: exact in any vector width, and XLA:CPU does
not contract them into fused multiply-adds), so they give the bits XLA's own ``exp``/``log`` give
for the widths it expands, for every width. Derivatives are those of ``exp`` and ``log``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

Array = jax.Array


def _f32(bits: int) -> np.float32:
    return np.array(bits, np.uint32).view(np.float32)[()]


_LOG2E = _f32(0x3FB8AA3B)  # 1.44269502
_LN2_HI = _f32(0x3F318000)  # 0.693359375
_LN2_LO = _f32(0xB95E8083)  # -2.12194440e-4
_EXP_POLY = [_f32(b) for b in (0x39506967, 0x3AB743CE, 0x3C088908, 0x3D2AA9C1, 0x3E2AAAAA)]
_LOG_POLY = [[_f32(b) for b in row] for row in (
    (0x3D9021BB, 0xBDEBD1B8, 0x3DEF251A),  # 7.0376836e-2, -1.1514610e-1, 1.1676999e-1
    (0xBDFE5D4F, 0x3E11E9BF, 0xBE2AAE50),  # -1.2420141e-1, 1.4249323e-1, -1.6668057e-1
    (0x3E4CCEAC, 0xBE7FFFFC, 0x3EAAAAAA),  # 2.0000715e-1, -2.4999994e-1, 3.3333331e-1
)]
_SQRT_HALF = _f32(0x3F3504F3)
_MIN_NORMAL = _f32(0x00800000)


def _float32(x) -> Array | None:
    x = jnp.asarray(x)
    return x if x.dtype == jnp.float32 else None


@jax.custom_jvp
def exp(x: Array) -> Array:
    """``jnp.exp`` for float32 ``x`` (other dtypes: ``jnp.exp``), the same bits in any batch."""
    x32 = _float32(x)
    if x32 is None:
        return jnp.exp(x)
    x = jnp.minimum(jnp.maximum(x32, np.float32(-87.8)), np.float32(88.8))
    n = jnp.floor(x * _LOG2E + np.float32(0.5))
    n = jnp.minimum(jnp.maximum(n, np.float32(-127.0)), np.float32(127.0))
    r = (x - _LN2_HI * n) - _LN2_LO * n
    p = _EXP_POLY[0] * r
    for c in _EXP_POLY[1:]:
        p = (c + p) * r
    p = np.float32(0.5) + p
    y = np.float32(1.0) + (r + p * (r * r))
    scale = jax.lax.bitcast_convert_type(jax.lax.shift_left(n.astype(jnp.int32) + 127, 23), jnp.float32)
    return y * scale


@exp.defjvp
def _exp_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    y = exp(x)
    return y, y * dx


@jax.custom_jvp
def log(x: Array) -> Array:
    """``jnp.log`` for float32 ``x`` (other dtypes: ``jnp.log``), the same bits in any batch
    (0: -inf, inf: inf, below 0 or NaN: NaN)."""
    x32 = _float32(x)
    if x32 is None:
        return jnp.log(x)
    i32 = lambda v: jax.lax.bitcast_convert_type(v, jnp.int32)  # noqa: E731
    f32 = lambda v: jax.lax.bitcast_convert_type(v, jnp.float32)  # noqa: E731
    bits = i32(jnp.maximum(x32, _MIN_NORMAL))
    e = np.float32(1.0) + (jax.lax.shift_right_logical(bits, 23) - 127).astype(jnp.float32)
    m = f32((bits & np.int32(-2139095041)) | np.int32(0x3F000000))  # mantissa in [0.5, 1)
    small = m < _SQRT_HALF
    e = e - jnp.where(small, np.float32(1.0), np.float32(0.0))
    u = (m - np.float32(1.0)) + jnp.where(small, m, np.float32(0.0))
    z = u * u
    u3 = z * u
    a, b, c = (row[0] * u for row in _LOG_POLY)
    a, b, c = ((row[1] + t) * u for row, t in zip(_LOG_POLY, (a, b, c), strict=True))
    a, b, c = (row[2] + t for row, t in zip(_LOG_POLY, (a, b, c), strict=True))
    y = (c + (b + a * u3) * u3) * u3
    y = ((u - np.float32(0.5) * z) + (y + _LN2_LO * e)) + _LN2_HI * e
    y = jnp.where(x32 > 0, y, np.float32(np.nan))
    y = jnp.where(x32 == 0, np.float32(-np.inf), y)
    return jnp.where(x32 == np.inf, np.float32(np.inf), y)


@log.defjvp
def _log_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    return log(x), dx / x
