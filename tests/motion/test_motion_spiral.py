"""The cubic-spiral primitive: end points, curvature, sampling."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings, strategies as st

from dp3_cp.motion import spiral


@settings(max_examples=40, deadline=None)
@given(alpha=st.floats(-2 * math.pi, 2 * math.pi), length=st.floats(0.5, 60.0))
def test_end_point_matches_fine_reference(alpha, length):
    x, y = spiral.end_offset(alpha, length)
    rx, ry = spiral.reference_end(alpha, length)
    assert math.hypot(float(x) - rx, float(y) - ry) < 1e-3


@settings(max_examples=40, deadline=None)
@given(alpha=st.floats(-2 * math.pi, 2 * math.pi).filter(lambda a: abs(a) > 1e-3), kmax=st.floats(0.05, 0.3))
def test_minimal_spiral_reaches_the_curvature_bound(alpha, kmax):
    length = float(spiral.min_length(alpha, kmax))
    s = np.linspace(0, length, 2001)
    k = spiral.curvature(alpha, length, s)
    assert np.max(np.abs(k)) <= kmax * (1 + 1e-9)
    assert abs(np.max(np.abs(k)) - kmax) < 1e-6 * kmax
    assert abs(spiral.peak_curvature(alpha, length) - kmax) < 1e-9
    assert k[0] == 0.0 and abs(k[-1]) < 1e-12  # curvature-continuous ends
    assert abs(float(spiral.heading(alpha, length, length)) - alpha) < 1e-12


def test_sampled_points_agree_with_end_point_and_heading():
    alpha, length = 1.7, 23.0
    s = np.linspace(0.25, length, 92)
    x, y, h = spiral.sample(alpha, length, s)
    ex, ey = spiral.end_offset(alpha, length)
    assert math.hypot(x[-1] - float(ex), y[-1] - float(ey)) < 1e-9
    assert abs(h[-1] - alpha) < 1e-12
    # the heading is the direction of travel
    chord = np.arctan2(np.diff(y), np.diff(x))
    mid = 0.5 * (h[1:] + h[:-1])
    assert np.max(np.abs(chord - mid)) < 1e-3


def _reference_integrals(alpha: np.ndarray, nodes: int = 96) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(nodes)
    u, w = 0.5 * (x + 1.0), 0.5 * w
    th = alpha[:, None] * (u * u * (3.0 - 2.0 * u))[None, :]
    return np.cos(th) @ w, np.sin(th) @ w


def test_unit_integrals_from_taylor_expansions_agree_with_a_fine_quadrature():
    """The expansions (every 1/256 rad up to 2.5 pi) give the integrals to rounding; beyond their reach the
    quadrature takes over; scalars stay scalars."""
    rng = np.random.default_rng(3)
    a = np.concatenate([rng.uniform(-2.5 * math.pi, 2.5 * math.pi, 20000), [0.0, 1 / 512, -2.5 * math.pi]])
    c, s = spiral.unit_integrals(a)
    rc, rs = _reference_integrals(a)
    assert np.abs(c - rc).max() < 1e-14 and np.abs(s - rs).max() < 1e-14
    far = np.array([0.3, 9.0])  # one value beyond the expansions' reach: all by quadrature
    c, s = spiral.unit_integrals(far)
    rc, rs = _reference_integrals(far)
    assert np.abs(c - rc).max() < 1e-11 and np.abs(s - rs).max() < 1e-11
    c0, s0 = spiral.unit_integrals(0.7)
    assert np.ndim(c0) == 0 and abs(float(c0) - _reference_integrals(np.array([0.7]))[0][0]) < 1e-15
    assert spiral.unit_integrals(np.zeros((2, 3)))[0].shape == (2, 3)


def test_points_along_a_spiral_with_16_nodes_up_to_the_largest_turn():
    """points_at: 16 nodes up to |alpha| = 4 rad (the planner turns at most 1.25 pi), as exact as 32 there;
    32 beyond."""
    rng = np.random.default_rng(4)
    for top in (1.25 * math.pi, 2.0 * math.pi):
        a = rng.uniform(-top, top, 5000)
        ln = rng.uniform(0.5, 40.0, 5000)
        s = ln * rng.uniform(0.0, 1.0, 5000)
        x, y = spiral.points_at(a, ln, s)
        x_, w = np.polynomial.legendre.leggauss(96)
        u = s[:, None] * (0.5 * (x_ + 1.0))[None, :] / ln[:, None]
        th = a[:, None] * u * u * (3.0 - 2.0 * u)
        rx, ry = s * (np.cos(th) @ (0.5 * w)), s * (np.sin(th) @ (0.5 * w))
        assert np.abs(x - rx).max() < 1e-11 and np.abs(y - ry).max() < 1e-11
