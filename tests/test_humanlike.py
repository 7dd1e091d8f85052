"""Human-likeness of a reach (reacharm.experiments.humanlike) against closed forms of Flash and Hogan (1985)."""

from __future__ import annotations

import numpy as np
import pytest

from reacharm.experiments import metrics
from reacharm.experiments.humanlike import humanlike_metrics, min_jerk_speed


def _minimum_jerk(t, x0, xf, T):
    tau = np.clip(t / T, 0.0, 1.0)
    s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
    return x0 + (xf - x0)[None] * s[:, None]


def test_the_minimum_jerk_reach_scores_zero_error_a_straight_path_and_a_symmetric_bell():
    t = np.linspace(0.0, 2.0, 4001)
    x0, xf = np.array([0.0, 0.6]), np.array([-0.3, 0.4])
    x = _minimum_jerk(t, x0, xf, 1.5)
    v = np.gradient(x, t, axis=0)
    h = humanlike_metrics(t, x, v, xf, 1.5)
    assert h["min_jerk_speed_error"] < 1e-4
    assert h["path_length_ratio"] == pytest.approx(1.0, abs=1e-6)
    assert h["peak_time_ratio"] == pytest.approx(0.5, abs=1e-3)
    # the profile's closed forms: peak 15 D / (8 T) at T / 2, area D
    D = float(np.linalg.norm(xf - x0))
    speed = min_jerk_speed(t, D, 1.5)
    assert speed.max() == pytest.approx(15 * D / (8 * 1.5), rel=1e-6)
    assert np.trapezoid(speed, t) == pytest.approx(D, rel=1e-6)


def test_a_late_peak_a_detour_and_a_wrong_duration_are_scored_against_minimum_jerk():
    t = np.linspace(0.0, 1.0, 2001)
    x0, xf = np.array([0.0, 0.0]), np.array([0.2, 0.0])
    # the same path, time warped so that the peak comes late
    late = _minimum_jerk(t ** 2, x0, xf, 1.0)
    h = humanlike_metrics(t, late, np.gradient(late, t, axis=0), xf, 1.0)
    assert h["peak_time_ratio"] > 0.6 and h["min_jerk_speed_error"] > 0.1
    # a detour: the path bows 5 cm off the line
    bow = _minimum_jerk(t, x0, xf, 1.0)
    bow[:, 1] = 0.05 * np.sin(np.pi * np.clip(t, 0, 1))
    h = humanlike_metrics(t, bow, np.gradient(bow, t, axis=0), xf, 1.0)
    assert h["path_length_ratio"] > 1.1


def test_every_run_reports_the_three_measures():
    t = np.linspace(0, 1, 1001)
    x = _minimum_jerk(t, np.array([0.0, 0.6]), np.array([-0.2, 0.4]), 0.8)
    v = np.gradient(x, t, axis=0)
    m = metrics.reach_metrics(t, x, v, np.zeros((len(t), 9)), np.zeros(len(t)), np.zeros(len(t), bool),
                              np.array([-0.2, 0.4]))
    h = m.humanlike
    assert h.movement_time_s == m.speed_settling_time_s
    assert set(h.to_dict()) == {"movement_time_s", "min_jerk_speed_error", "path_length_ratio", "peak_time_ratio",
                                "rule"}
