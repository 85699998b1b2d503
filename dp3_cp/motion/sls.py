"""Spiral - line - spiral words between two poses, for many start poses at once.

A word in one gear (a curvature-continuous analogue of a Dubins word, as in the
planner of Liang et al. 2005): the first spiral turns by ``a1``, the line runs
straight, the second spiral turns by ``a2 = dtheta - a1`` (``dtheta`` the heading
change with 0 or +-1 extra full turn); the spirals have ``scale`` times the minimal
length ``3 |a| / (2 kappa_max)``. For a given ``a1`` the end headings agree by
construction and the line's direction is fixed, so the position matches when the
residual is parallel to the line: a 1-D root search on ``a1`` (grid bracketing on
tabulated spiral integrals, then secant refinement on the exact integrals), keeping
roots with a line of length >= 0. Written by hand in numpy: no library of the stack
solves many small transcendental root problems at once.

Everything here is deterministic: fixed grids, fixed orders. Lengths in metres,
angles in radians.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from . import path as pth
from . import spiral
from .path import Segment

if TYPE_CHECKING:
    from .planner import PlannerParams

TWO_PI = 2.0 * math.pi


@lru_cache(maxsize=1)
def _integral_table() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a = np.linspace(-2.5 * math.pi, 2.5 * math.pi, 20001)
    c, s = spiral.unit_integrals(a)
    return a, c, s


@lru_cache(maxsize=8)
def _grid_terms(max_turn: float, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """cos, sin and ``G(a) = |a| (cos a S(a) - sin a C(a))`` (exact quadrature) on the bracketing grid."""
    grid = np.arange(-max_turn, max_turn + 1e-12, step)
    c, s = spiral.unit_integrals(grid)
    cg, sg = np.cos(grid), np.sin(grid)
    return cg, sg, np.abs(grid) * (cg * s - sg * c)


@lru_cache(maxsize=1)
def _h_values() -> np.ndarray:
    a, _, s = _integral_table()
    return np.abs(a) * s


def _h_table(alpha: np.ndarray) -> np.ndarray:
    """``H(a) = |a| S(a)`` linearly interpolated on the table (for bracketing roots only)."""
    a, h = _integral_table()[0], _h_values()
    u = (np.asarray(alpha, float) - a[0]) * ((len(a) - 1) / (a[-1] - a[0]))
    i = np.clip(u.astype(np.int64), 0, len(a) - 2)
    w = u - i
    return h[i] + w * (h[i + 1] - h[i])


def _residual(alpha1, delta, rx, ry, k1, k2):
    """Cross product of the line direction with the residual vector, and the line length (exact quadrature)."""
    c1, s1 = spiral.unit_integrals(alpha1)
    ca, sa = np.cos(alpha1), np.sin(alpha1)
    a2 = delta - alpha1
    c2, s2 = spiral.unit_integrals(a2)
    l1, l2 = k1 * np.abs(alpha1), k2 * np.abs(a2)
    e1x, e1y = l1 * c1, l1 * s1
    e2x, e2y = l2 * c2, l2 * s2
    qx = rx - e1x - (ca * e2x - sa * e2y)
    qy = ry - e1y - (sa * e2x + ca * e2y)
    return -qx * sa + qy * ca, qx * ca + qy * sa


BRACKET_ROWS = 1024  #: rows of the tabulated residual handled at once (arrays that stay in the CPU's cache)


def _brackets(RX: np.ndarray, RY: np.ndarray, cosg: np.ndarray, sing: np.ndarray, shared: np.ndarray,
              inv: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray, np.ndarray]:
    """The grid intervals where the tabulated residual ``f = RY cos g - RX sin g - shared[inv]`` changes sign
    or is zero at the first point: ``((f at the left point, f at the right one), row, left grid index)``,
    rows in order and grid points in order within a row, in blocks of :data:`BRACKET_ROWS` rows."""
    n, w = len(RX), len(cosg)
    rows, cols, flo, fhi = [], [], [], []
    for a in range(0, n, BRACKET_ROWS):
        b = min(n, a + BRACKET_ROWS)
        f = RY[a:b, None] * cosg[None, :]
        f -= RX[a:b, None] * sing[None, :]
        f -= shared[inv[a:b]]
        # a sign change between two grid points (sign bits differ, the second not zero), or a zero on
        # the first of them (f is finite: the residual of finite poses on a bounded grid)
        zero, neg = f == 0.0, np.signbit(f)
        brk = ((neg[:, :-1] != neg[:, 1:]) & ~zero[:, 1:]) | zero[:, :-1]
        flat = np.flatnonzero(brk)
        r, c = flat // (w - 1), flat % (w - 1)
        rows.append(r + a)
        cols.append(c)
        flo.append(f[r, c])
        fhi.append(f[r, c + 1])
    cat = (lambda xs, dt: np.concatenate(xs) if xs else np.zeros(0, dt))
    return (cat(flo, float), cat(fhi, float)), cat(rows, np.int64), cat(cols, np.int64)


@dataclass(frozen=True)
class SlsSolutions:
    """Spiral-line-spiral solutions as arrays: start index, turn angles (rad), lengths (m)."""

    k: np.ndarray
    a1: np.ndarray
    l1: np.ndarray
    d: np.ndarray
    a2: np.ndarray
    l2: np.ndarray
    q: np.ndarray  #: index of the spiral scale pair (-1: the exact straight line)

    def segments(self, j: int, gear: int) -> tuple[Segment, ...]:
        return pth.clean((Segment(gear, float(self.a1[j]), float(self.l1[j])),
                          Segment(gear, 0.0, float(self.d[j])),
                          Segment(gear, float(self.a2[j]), float(self.l2[j]))))

    @property
    def length(self) -> np.ndarray:
        return self.l1 + self.d + self.l2


def solve_sls(starts: np.ndarray, goal, gears: np.ndarray, kappa_max: float,
              params: "PlannerParams") -> SlsSolutions:
    """All spiral-line-spiral words from each start pose ``starts[k]`` (K, 3) to ``goal`` in ``gears[k]``.

    ``goal``: one pose (x, y, heading) or one per row (K, 3). Vectorised over (start, gear) rows,
    spiral scales, heading windings and the bracketing grid; each turn is limited to
    ``params.max_turn`` rad. ``k`` of the result indexes the rows; every row's solutions are the ones
    it has alone (element-wise arithmetic), in the same order (lines first, then roots, rows in order).
    """
    starts = np.atleast_2d(np.asarray(starts, float))
    gears = np.asarray(gears)
    g = np.asarray(goal, float)
    gx, gy, gh = (g[..., 0], g[..., 1], g[..., 2])
    dx, dy = gx - starts[:, 0], gy - starts[:, 1]
    c, s = np.cos(starts[:, 2]), np.sin(starts[:, 2])
    rx = gears * (c * dx + s * dy)  # reverse: a forward word between the poses turned by pi
    ry = gears * (-s * dx + c * dy)
    rth = (gh - starts[:, 2] + math.pi) % TWO_PI - math.pi
    parts: list[tuple[np.ndarray, ...]] = []
    line = np.flatnonzero((np.abs(ry) < 1e-7) & (np.abs(rth) < 1e-9) & (rx > 1e-9))
    if len(line):  # the straight line, exactly
        z = np.zeros(len(line))
        parts.append((line, z, z, rx[line], z, z, -np.ones(len(line))))
    kk = 1.5 / kappa_max
    mt = params.max_turn
    grid = np.arange(-mt, mt + 1e-12, params.grid_step)
    nk, ns = len(starts), len(params.spiral_scales)
    # rows: (start k, scale pair q, winding m)
    sc = np.array(params.spiral_scales, float)
    K = np.repeat(np.arange(nk), ns * 3)
    Q = np.tile(np.repeat(np.arange(ns), 3), nk)
    M = np.tile(np.array([-1.0, 0.0, 1.0]), nk * ns)
    D = rth[K] + TWO_PI * M
    k1, k2 = kk * sc[Q, 0], kk * sc[Q, 1]
    RX, RY = rx[K], ry[K]
    # the tabulated residual on the whole grid (rows, grid), in blocks of rows: with the line's direction
    # u = (cos a1, sin a1), cross(u, q) = RY cos a1 - RX sin a1 - k1 G(a1) - k2 H(D - a1), where
    # G(a) = |a| (cos a S(a) - sin a C(a)) (exact on the grid) and H(a) = |a| S(a) (interpolated); the
    # last two terms depend on the row only through (D, scale pair), shared by the rows of prefixes
    # that end on one heading. Grid points where the second turn exceeds max_turn are left out.
    cosg, sing, gg = _grid_terms(mt, params.grid_step)
    ud, inv_d = np.unique(D, return_inverse=True)  # the distinct (D, scale pair) keys, in (D, Q) order
    uk, inv = np.unique(inv_d.ravel() * ns + Q, return_inverse=True)
    inv = inv.ravel()
    uq = uk % ns
    shared = (kk * sc[uq, 0])[:, None] * gg[None, :] + \
        (kk * sc[uq, 1])[:, None] * _h_table(ud[uk // ns][:, None] - grid[None, :])
    f_all, ir, ia = _brackets(RX, RY, cosg, sing, shared, inv)  # row-major: rows in order, then grid points
    # both grid points must keep the second turn within max_turn
    inside = (np.abs(D[ir] - grid[ia]) <= mt) & (np.abs(D[ir] - grid[ia + 1]) <= mt)
    ir, ia = ir[inside], ia[inside]
    if len(ir):
        lo, hi = grid[ia], grid[ia + 1]
        flo, fhi = f_all[0][inside], f_all[1][inside]
        dl, rxx, ryy, q1, q2 = D[ir], RX[ir], RY[ir], k1[ir], k2[ir]
        # linear interpolation of the tabulated residual, then secant steps on the exact one
        # (each root iterated until it has converged)
        x0 = np.where(fhi != flo, lo - flo * (hi - lo) / np.where(fhi != flo, fhi - flo, 1.0), 0.5 * (lo + hi))
        f0, d0 = _residual(x0, dl, rxx, ryy, q1, q2)
        x1 = np.clip(x0 + 1e-4, lo, hi)
        x1 = np.where(x1 == x0, x0 - 1e-4, x1)
        f1, d1 = _residual(x1, dl, rxx, ryy, q1, q2)
        act = np.flatnonzero(~(np.abs(f1) < 1e-10))
        for _ in range(8):
            if not len(act):
                break
            den = f1[act] - f0[act]
            x2 = np.where(den != 0, x1[act] - f1[act] * (x1[act] - x0[act]) / np.where(den != 0, den, 1.0),
                          x1[act])
            x2 = np.clip(x2, lo[act], hi[act])
            x0[act], f0[act], d0[act] = x1[act], f1[act], d1[act]
            x1[act] = x2
            f1[act], d1[act] = _residual(x2, dl[act], rxx[act], ryy[act], q1[act], q2[act])
            act = act[~(np.abs(f1[act]) < 1e-10)]
        pick = np.abs(f0) < np.abs(f1)
        a1 = np.where(pick, x0, x1)
        fres, d = np.where(pick, f0, f1), np.where(pick, d0, d1)
        ok = (np.abs(fres) < 1e-7) & (d > -1e-7)
        a1, a2 = a1[ok], dl[ok] - a1[ok]
        parts.append((K[ir][ok], a1, q1[ok] * np.abs(a1), np.maximum(d[ok], 0.0), a2, q2[ok] * np.abs(a2),
                      Q[ir][ok].astype(float)))
    if not parts:
        e = np.zeros(0)
        return SlsSolutions(np.zeros(0, int), e, e, e, e, e, np.zeros(0, int))
    cols = [np.concatenate([p[i] for p in parts]) for i in range(7)]
    return SlsSolutions(cols[0].astype(int), *cols[1:6], cols[6].astype(int))
