"""The cubic spiral: a curvature-continuous turn with zero curvature at both ends.

A cubic spiral turns the heading by ``alpha`` (rad) over an arc length ``L`` (m)
with ``theta(s) = alpha (3u^2 - 2u^3)``, ``u = s / L``; its curvature
``kappa(s) = 6 alpha s (L - s) / L^3`` peaks at ``3 alpha / (2 L)`` in the middle.
The shortest spiral allowed by a curvature bound ``kappa_max`` (1/m) has
``L = 3 |alpha| / (2 kappa_max)``.

Positions have no closed form (they are Fresnel-like integrals), so they are
computed here by Gauss-Legendre quadrature, vectorised over arrays of spirals
and of sample points. numpy provides the nodes (``numpy.polynomial.legendre``);
scipy is not part of the stack, hence the few lines of quadrature by hand.
Units: metres and radians throughout.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(32)
_GL_U = 0.5 * (_GL_NODES + 1.0)  # nodes on [0, 1]
_GL_W = 0.5 * _GL_WEIGHTS
_GL16_NODES, _GL16_WEIGHTS = np.polynomial.legendre.leggauss(16)
_GL16_U = 0.5 * (_GL16_NODES + 1.0)
_GL16_W = 0.5 * _GL16_WEIGHTS
_GL5_NODES, _GL5_WEIGHTS = np.polynomial.legendre.leggauss(6)
_GL5_U = 0.5 * (_GL5_NODES + 1.0)
_GL5_W = 0.5 * _GL5_WEIGHTS


def min_length(alpha, kappa_max: float):
    """Length (m) of the shortest cubic spiral turning by ``alpha`` (rad) under ``kappa_max`` (1/m)."""
    return 1.5 * np.abs(alpha) / kappa_max


def heading(alpha, length, s):
    """Heading change (rad) after arc length ``s`` along a spiral (``alpha``, ``length``)."""
    u = np.clip(np.asarray(s, float) / np.where(length > 0, length, 1.0), 0.0, 1.0)
    return alpha * u * u * (3.0 - 2.0 * u)


def curvature(alpha, length, s):
    """Curvature (1/m) at arc length ``s`` along a spiral (``alpha``, ``length``)."""
    length = np.asarray(length, float)
    s = np.asarray(s, float)
    return np.where(length > 0, 6.0 * alpha * s * (length - s) / np.where(length > 0, length, 1.0) ** 3, 0.0)


_TAYLOR_STEP = 1.0 / 256.0  #: rad between the expansion points of :func:`unit_integrals`
_TAYLOR_REACH = 2.5 * math.pi  #: rad: the expansions cover |alpha| up to this (quadrature beyond)
_TAYLOR_ORDER = 5


@lru_cache(maxsize=1)
def _taylor_table() -> tuple[np.ndarray, np.ndarray]:
    """Taylor coefficients (order + 1, P) of C and S at the expansion points ``-reach + k step``.

    ``d^k/da^k cos(a p) = p^k cos(a p + k pi / 2)``, so the k-th coefficient of C at ``a`` is
    ``int_0^1 p^k cos(a p + k pi / 2) du / k!`` (64-node quadrature, exact to rounding for these
    smooth integrands); with ``|h| <= step / 2`` the truncation is below ``h^6 / 720 < 1e-17``.
    """
    n_pts = int(math.ceil(2.0 * _TAYLOR_REACH / _TAYLOR_STEP)) + 1
    a = -_TAYLOR_REACH + _TAYLOR_STEP * np.arange(n_pts)
    x, w = np.polynomial.legendre.leggauss(64)
    u, w = 0.5 * (x + 1.0), 0.5 * w
    p = u * u * (3.0 - 2.0 * u)
    cs, ss = [], []
    for k in range(_TAYLOR_ORDER + 1):
        ph = a[:, None] * p[None, :] + k * math.pi / 2.0
        f = p ** k * w / math.factorial(k)
        cs.append(np.cos(ph) @ f)
        ss.append(np.sin(ph) @ f)
    return np.array(cs), np.array(ss)


def unit_integrals(alpha) -> tuple[np.ndarray, np.ndarray]:
    """``C(alpha) = int_0^1 cos(alpha(3u^2-2u^3)) du`` and the matching sine integral (arrays).

    The end point of a spiral of length ``L`` starting at the origin with heading 0
    is ``L * (C, S)``. Accurate to ~1e-15 for ``|alpha| <= 2.5 pi``: a degree-5 Taylor expansion about
    the nearest of points 1/256 rad apart (:func:`_taylor_table`), a few multiplications instead of a
    32-node quadrature per value (the root search evaluates millions); beyond, the quadrature.
    """
    a = np.asarray(alpha, float)
    tc, ts = _taylor_table()
    k = np.rint((a + _TAYLOR_REACH) / _TAYLOR_STEP).astype(np.int64)
    if k.size and (k.min() < 0 or k.max() >= tc.shape[1]):
        return _quadrature_integrals(a)
    h = a - (k * _TAYLOR_STEP - _TAYLOR_REACH)
    c, s = tc[_TAYLOR_ORDER][k], ts[_TAYLOR_ORDER][k]
    for i in range(_TAYLOR_ORDER - 1, -1, -1):
        c = c * h + tc[i][k]
        s = s * h + ts[i][k]
    return c, s


def _quadrature_integrals(alpha) -> tuple[np.ndarray, np.ndarray]:
    """:func:`unit_integrals` by 32-node quadrature (accurate to ~1e-12 for ``|alpha| <= 2 pi``)."""
    a = np.asarray(alpha, float)[..., None]
    th = a * _GL_U * _GL_U * (3.0 - 2.0 * _GL_U)
    return (np.cos(th) @ _GL_W), (np.sin(th) @ _GL_W)


def end_offset(alpha, length) -> tuple[np.ndarray, np.ndarray]:
    """End point (m) of spirals from the origin at heading 0: arrays ``(x, y)``."""
    c, s = unit_integrals(alpha)
    length = np.asarray(length, float)
    return length * c, length * s


def points_at(alpha, length, s) -> tuple[np.ndarray, np.ndarray]:
    """Positions (m) at arc lengths ``s`` along spirals (``alpha`` rad, ``length`` m) from the origin at
    heading 0, arrays of one shape (``alpha = 0``: a straight line). 16-node quadrature over ``[0, s]``
    for ``|alpha| <= 4`` (32-node beyond), accurate to ~1e-12 m for ``|alpha| <= 2 pi``: a few points of many spirals at once without sampling them."""
    a, ln, s = (np.asarray(v, float)[..., None] for v in (alpha, length, s))
    # 16 nodes are as accurate as 32 (~1e-14 m on 40 m) up to the planner's largest turn, 1.25 pi
    nodes, weights = (_GL16_U, _GL16_W) if a.size and np.abs(a).max() <= 4.0 else (_GL_U, _GL_W)
    u = s * nodes / np.where(ln > 0, ln, 1.0)
    th = a * u * u * (3.0 - 2.0 * u)
    return s[..., 0] * (np.cos(th) @ weights), s[..., 0] * (np.sin(th) @ weights)


def sample(alpha: float, length: float, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points ``(x, y, heading)`` at increasing arc lengths ``s`` (m) of one spiral from the origin, heading 0.

    Positions are integrated interval by interval (6-node Gauss-Legendre on each
    stretch between consecutive ``s``) and accumulated, so the last point agrees with
    :func:`end_offset` to well below a millimetre.
    """
    s = np.asarray(s, float)
    if length <= 0:
        z = np.zeros_like(s)
        return z, z.copy(), z.copy()
    s0 = np.concatenate([[0.0], s[:-1]])
    mids = s0[:, None] + (s - s0)[:, None] * _GL5_U[None, :]
    th = heading(alpha, length, mids)
    w = (s - s0)[:, None] * _GL5_W[None, :]
    dx = (np.cos(th) * w).sum(axis=1)
    dy = (np.sin(th) * w).sum(axis=1)
    return np.cumsum(dx), np.cumsum(dy), heading(alpha, length, s)


def sample_uniform(alpha: float, length: float, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`sample` at the ``n`` equal steps ``s_j = length j / n`` (j = 1..n): the same 6-node rule on each
    step, written for equal steps (a few array operations per spiral; the oracle samples hundreds of
    thousands). Agrees with :func:`sample` to ~1e-14 m."""
    if length <= 0:
        z = np.zeros(n)
        return z, z.copy(), z.copy()
    u = (np.arange(n)[:, None] + _GL5_U[None, :]) / n  # the rule's nodes, as fractions of the length
    th = alpha * u * u * (3.0 - 2.0 * u)
    w = _GL5_W * (length / n)
    uj = np.arange(1, n + 1) / n
    return np.cumsum(np.cos(th) @ w), np.cumsum(np.sin(th) @ w), alpha * uj * uj * (3.0 - 2.0 * uj)


def reference_end(alpha: float, length: float, n: int = 200000) -> tuple[float, float]:
    """A slow fine reference for the end point (trapezoid rule on ``n`` steps), for tests."""
    u = np.linspace(0.0, 1.0, n + 1)
    th = alpha * u * u * (3.0 - 2.0 * u)
    return float(length * np.trapezoid(np.cos(th), u)), float(length * np.trapezoid(np.sin(th), u))


def peak_curvature(alpha: float, length: float) -> float:
    """Largest |curvature| (1/m) of a spiral: ``3 |alpha| / (2 L)``."""
    return 1.5 * abs(alpha) / length if length > 0 else (0.0 if alpha == 0 else math.inf)
