"""SE(3) operators used by the GVS kinematics (numba-compiled, allocation-light).

Conventions (see ``docs/design/gvs-implementation-notes.md``): twists ``[omega; v]`` (angular first), wrenches
``[moment; force]``; ``ad_x = [[w^, 0], [v^, w^]]``; ``Ad_g = [[R, 0], [r^ R, R]]``.

The scalar coefficient functions of the exponential and of the tangent operator are
evaluated by a power series in ``theta^2`` below ``theta = 2`` and by their closed forms
above, so they are exact (to rounding) and smooth at ``theta = 0`` (straight rod).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from numba import njit

FM = {"contract", "reassoc", "arcp", "nsz"}  # fastmath without no-NaN/no-inf assumptions

SERIES_THRESHOLD = 2.0
_NTERMS = 16


def _series(kind: str) -> np.ndarray:
    """Coefficients a_k of f(t) = sum_k a_k t^(2k) for the functions below (exact)."""

    def c_coef(m):  # coefficient of t^m in cos t
        return Fraction(0) if m % 2 else Fraction((-1) ** (m // 2), math.factorial(m))

    def s_coef(m):
        return Fraction(0) if m % 2 == 0 else Fraction((-1) ** (m // 2), math.factorial(m))

    # numerator as dict power->Fraction, denominator power p, scale
    top = 2 * _NTERMS + 8
    def num(terms):
        out = [Fraction(0)] * (top + 8)
        for coef, tp, fn in terms:
            for m in range(top):
                if fn == "1":
                    v = Fraction(1) if m == 0 else Fraction(0)
                elif fn == "s":
                    v = s_coef(m)
                else:
                    v = c_coef(m)
                if v and m + tp < len(out):
                    out[m + tp] += coef * v
        return out

    table = {
        "a": ([(1, 0, "1"), (-1, 0, "c")], 2, Fraction(1)),
        "b": ([(1, 1, "1"), (-1, 0, "s")], 3, Fraction(1)),
        "f1": ([(4, 0, "1"), (-4, 0, "c"), (-1, 1, "s")], 2, Fraction(1, 2)),
        "f2": ([(4, 1, "1"), (-5, 0, "s"), (1, 1, "c")], 3, Fraction(1, 2)),
        "f3": ([(2, 0, "1"), (-2, 0, "c"), (-1, 1, "s")], 4, Fraction(1, 2)),
        "f4": ([(2, 1, "1"), (-3, 0, "s"), (1, 1, "c")], 5, Fraction(1, 2)),
    }
    terms, p, scale = table[kind]
    n = num([(Fraction(c), tp, fn) for c, tp, fn in terms])
    assert all(v == 0 for v in n[:p]), kind
    coeffs = [scale * n[p + 2 * k] for k in range(_NTERMS)]
    return np.array([float(c) for c in coeffs])


_SA, _SB = _series("a"), _series("b")
_SF = np.stack([_series(k) for k in ("f1", "f2", "f3", "f4")])


@njit(cache=True, inline="always", fastmath=FM)
def _poly(c, t2):
    acc = 0.0
    for k in range(c.shape[0] - 1, -1, -1):
        acc = acc * t2 + c[k]
    return acc


@njit(cache=True, inline="always", fastmath=FM)
def _dpoly_over_t(c, t2):
    """(d/dt sum c_k t^2k) / t = sum 2k c_k t^(2k-2)."""
    acc = 0.0
    for k in range(c.shape[0] - 1, 0, -1):
        acc = acc * t2 + 2.0 * k * c[k]
    return acc


@njit(cache=True, fastmath=FM)
def exp_coeffs(t):
    """``a = (1 - cos t)/t^2``, ``b = (t - sin t)/t^3``."""
    if t < SERIES_THRESHOLD:
        t2 = t * t
        return _poly(_SA, t2), _poly(_SB, t2)
    s, c = math.sin(t), math.cos(t)
    return (1.0 - c) / (t * t), (t - s) / (t * t * t)


@njit(cache=True, fastmath=FM)
def tangent_coeffs(t, out_f, out_g):
    """Coefficients ``f1..f4`` of ``T(Omega) = I + sum f_i ad^i`` and ``g_i = f_i'(t) / t``."""
    if t < SERIES_THRESHOLD:
        t2 = t * t
        for i in range(4):
            out_f[i] = _poly(_SF[i], t2)
            out_g[i] = _dpoly_over_t(_SF[i], t2)
        return
    s, c = math.sin(t), math.cos(t)
    t2 = t * t
    t3 = t2 * t
    t4 = t3 * t
    t5 = t4 * t
    t6 = t5 * t
    n1 = 4.0 - 4.0 * c - t * s
    d1 = 3.0 * s - t * c
    n2 = 4.0 * t - 5.0 * s + t * c
    d2 = 4.0 - 4.0 * c - t * s
    n3 = 2.0 - 2.0 * c - t * s
    d3 = s - t * c
    n4 = 2.0 * t - 3.0 * s + t * c
    d4 = 2.0 - 2.0 * c - t * s
    out_f[0] = n1 / (2.0 * t2)
    out_f[1] = n2 / (2.0 * t3)
    out_f[2] = n3 / (2.0 * t4)
    out_f[3] = n4 / (2.0 * t5)
    # f' = N'/(2 t^p) - p N / (2 t^(p+1)), then divide by t
    out_g[0] = (d1 / (2.0 * t2) - 2.0 * n1 / (2.0 * t3)) / t
    out_g[1] = (d2 / (2.0 * t3) - 3.0 * n2 / (2.0 * t4)) / t
    out_g[2] = (d3 / (2.0 * t4) - 4.0 * n3 / (2.0 * t5)) / t
    out_g[3] = (d4 / (2.0 * t5) - 5.0 * n4 / (2.0 * t6)) / t


@njit(cache=True, fastmath=FM)
def expmap(Om, R, r):
    """Closed-form SE(3) exponential of the twist ``Om`` (6,): writes rotation ``R`` (3,3)
    and translation ``r`` (3,)."""
    w0, w1, w2 = Om[0], Om[1], Om[2]
    v0, v1, v2 = Om[3], Om[4], Om[5]
    t = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    a, b = exp_coeffs(t)
    # W = w^ ; W^2 = w w^T - t^2 I
    # R = I + (sin t / t) W + a W^2 and r = (I + a W + b W^2) v, with W = w^ and
    # W^2 = w w^T - t^2 I (written out: no temporaries, no BLAS call)
    sinc = 1.0 - t * t * b  # sin t / t
    t2 = t * t
    w = (w0, w1, w2)
    v = (v0, v1, v2)
    wv = w0 * v0 + w1 * v1 + w2 * v2
    cx = (w1 * v2 - w2 * v1, w2 * v0 - w0 * v2, w0 * v1 - w1 * v0)  # W v
    for i in range(3):
        for j in range(3):
            W2ij = w[i] * w[j] - (t2 if i == j else 0.0)
            R[i, j] = (1.0 if i == j else 0.0) + a * W2ij
        r[i] = v[i] + a * cx[i] + b * (w[i] * wv - t2 * v[i])
    R[0, 1] -= sinc * w2
    R[0, 2] += sinc * w1
    R[1, 0] += sinc * w2
    R[1, 2] -= sinc * w0
    R[2, 0] -= sinc * w1
    R[2, 1] += sinc * w0
    return t


@njit(cache=True, fastmath=FM)
def ad_apply(x, Y, out):
    """``out = ad_x @ Y`` for ``Y`` of shape (6, n) (``out`` must not alias ``Y``)."""
    w0, w1, w2, v0, v1, v2 = x[0], x[1], x[2], x[3], x[4], x[5]
    for j in range(Y.shape[1]):
        a0, a1, a2, b0, b1, b2 = Y[0, j], Y[1, j], Y[2, j], Y[3, j], Y[4, j], Y[5, j]
        out[0, j] = w1 * a2 - w2 * a1
        out[1, j] = w2 * a0 - w0 * a2
        out[2, j] = w0 * a1 - w1 * a0
        out[3, j] = v1 * a2 - v2 * a1 + w1 * b2 - w2 * b1
        out[4, j] = v2 * a0 - v0 * a2 + w2 * b0 - w0 * b2
        out[5, j] = v0 * a1 - v1 * a0 + w0 * b1 - w1 * b0


@njit(cache=True, fastmath=FM)
def ad_vec(x, y, out):
    """``out = ad_x @ y`` for a 6-vector ``y``."""
    w0, w1, w2, v0, v1, v2 = x[0], x[1], x[2], x[3], x[4], x[5]
    a0, a1, a2, b0, b1, b2 = y[0], y[1], y[2], y[3], y[4], y[5]
    out[0] = w1 * a2 - w2 * a1
    out[1] = w2 * a0 - w0 * a2
    out[2] = w0 * a1 - w1 * a0
    out[3] = v1 * a2 - v2 * a1 + w1 * b2 - w2 * b1
    out[4] = v2 * a0 - v0 * a2 + w2 * b0 - w0 * b2
    out[5] = v0 * a1 - v1 * a0 + w0 * b1 - w1 * b0


@njit(cache=True, fastmath=FM)
def adT_apply(x, Y, out):
    """``out = ad_x^T @ Y`` for ``Y`` (6, n): top ``= -w^ a - v^ b``, bottom ``= -w^ b``."""
    w0, w1, w2, v0, v1, v2 = x[0], x[1], x[2], x[3], x[4], x[5]
    for j in range(Y.shape[1]):
        a0, a1, a2, b0, b1, b2 = Y[0, j], Y[1, j], Y[2, j], Y[3, j], Y[4, j], Y[5, j]
        out[0, j] = -(w1 * a2 - w2 * a1) - (v1 * b2 - v2 * b1)
        out[1, j] = -(w2 * a0 - w0 * a2) - (v2 * b0 - v0 * b2)
        out[2, j] = -(w0 * a1 - w1 * a0) - (v0 * b1 - v1 * b0)
        out[3, j] = -(w1 * b2 - w2 * b1)
        out[4, j] = -(w2 * b0 - w0 * b2)
        out[5, j] = -(w0 * b1 - w1 * b0)


@njit(cache=True, fastmath=FM)
def Adinv_apply(R, r, Y, out):
    """``out = Ad_g^-1 @ Y`` with ``g = (R, r)``: top ``R^T a``, bottom ``R^T (b - r^ a)``."""
    r0, r1, r2 = r[0], r[1], r[2]
    for j in range(Y.shape[1]):
        a0, a1, a2 = Y[0, j], Y[1, j], Y[2, j]
        b0 = Y[3, j] - (r1 * a2 - r2 * a1)
        b1 = Y[4, j] - (r2 * a0 - r0 * a2)
        b2 = Y[5, j] - (r0 * a1 - r1 * a0)
        for i in range(3):
            out[i, j] = R[0, i] * a0 + R[1, i] * a1 + R[2, i] * a2
            out[3 + i, j] = R[0, i] * b0 + R[1, i] * b1 + R[2, i] * b2
