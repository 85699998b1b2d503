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
