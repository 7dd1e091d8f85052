"""The damping ellipse's orientation (Section 5) on ellipses built by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reacharm.analysis import ellipsoid


def D_of(major, minor, angle):
    """Symmetric D with semi-axes major, minor, the major axis at ``angle`` from +x."""
    c, s = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s], [s, c]])
    return R @ np.diag([major, minor]) @ R.T


def test_minor_axis_toward_the_target_and_major_axis_toward_the_shoulder():
    # end point (0.3, 0.4): the shoulder lies along 233.13 deg, i.e. the axis 53.13 deg; the
    # target (0.3, 0.1) straight below (270 deg, the axis 90 deg)
    x = np.array([[0.3, 0.4]])
    o = ellipsoid.orientation(x, D_of(5.0, 1.0, math.atan2(0.4, 0.3))[None], [0.3, 0.1])
    assert o["major"][0] == pytest.approx(5.0) and o["minor"][0] == pytest.approx(1.0)
    assert o["angle_to_shoulder_deg"][0] == pytest.approx(0.0, abs=1e-9)
    # the minor axis is at 53.13 + 90 = 143.13 deg, 53.13 deg from the vertical line to the target
    assert o["angle_minor_to_target_deg"][0] == pytest.approx(math.degrees(math.atan2(0.4, 0.3)), abs=1e-9)
    # turn the ellipse so its minor axis points at the target: 0 deg, whichever way the axis is read
    for a in (0.0, math.pi):
        o = ellipsoid.orientation(x, D_of(5.0, 1.0, a)[None], [0.3, 0.1])
        assert o["angle_minor_to_target_deg"][0] == pytest.approx(0.0, abs=1e-9)
        assert o["angle_to_shoulder_deg"][0] == pytest.approx(math.degrees(math.atan2(0.4, 0.3)), abs=1e-9)


def test_summary_reports_medians_while_moving():
    n = 101
    t = np.linspace(0.0, 1.0, n)
    speed = np.sin(np.pi * t)  # >= 10 % of the peak for t in [0.032, 0.968]
    x = np.column_stack([np.linspace(0.0, -0.2, n), np.linspace(0.6, 0.4, n)])
    angles = np.where(t < 0.5, 0.0, math.pi / 2)
    D = np.array([D_of(4.0, 2.0, a) for a in angles])
    ell = {"time": t, "x": x, "speed": speed, "D": D, **ellipsoid.orientation(x, D, [-0.2, 0.4])}
    s = ellipsoid.summary(ell)
    assert s["axis_ratio"]["start"] == pytest.approx(2.0)
    assert s["moving"]["samples"] == int(np.sum(speed >= 0.1))
    # the reach runs along 225 deg: the minor axis (90 deg, then 180 deg) is 45 deg off it both ways
    assert s["moving"]["median_angle_minor_to_target_deg"] == pytest.approx(45.0)
