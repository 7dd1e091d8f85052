"""The reach metrics on constructed trajectories whose answers are known by hand.

Each case is built so that a plausible wrong definition gives a different number: a 3 %
instead of a 2 % band, the first entry into the band instead of the last exit from it, the
distance from the start-target segment instead of the perpendicular distance from the line,
a band that jumps where the 1 mm floor takes over.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from reacharm.experiments import metrics

DT = 1e-3


def times(t_end):
    return np.arange(round(t_end / DT) + 1) * DT


# ---------------------------------------------------------------------- settling time
def test_exponential_approach_settles_where_the_2_percent_band_is_left():
    """y = 1 - exp(-t/tau) from 0 to 1: |y - 1| = exp(-t/tau) <= 0.02 from tau ln 50 on."""
    tau = 0.5
    t = times(4.0)
    s = metrics.settling_time(t, 1.0 - np.exp(-t / tau), 1.0)
    assert s["band_m"] == pytest.approx(0.02)
    # the first sample at or after tau ln 50 = 1.956 s (a 3 % band: tau ln 33.3 = 1.753 s)
    assert s["value"] == pytest.approx(math.ceil(tau * math.log(50.0) / DT) * DT, abs=1e-12)
    assert s["status"] == "settled"


def test_settling_is_the_last_exit_not_the_first_entry():
    """In the band at 1 s, out again (2 mm past the target) from 2 to 3 s, in for good from 3 s."""
    t = times(5.0)
    y = np.where(t < 1.0, 0.0, 0.3)
    y = np.where((t >= 2.0) & (t < 3.0), 0.302, y)
    s = metrics.settling_time(t, y, 0.3)
    assert s["band_m"] == pytest.approx(0.006)  # 2 % of 0.3 m: the 2 mm excursion stays inside
    assert s["value"] == pytest.approx(1.0)
    y = np.where((t >= 2.0) & (t < 3.0), 0.31, y)  # 10 mm past the target: outside the 6 mm band
    assert metrics.settling_time(t, y, 0.3)["value"] == pytest.approx(3.0)


@pytest.mark.parametrize("displacement, band", [
    (0.4, 0.008),      # middle range, x: 2 %
    (0.2, 0.004),      # short range: 2 %
    (0.05, 0.001),     # where 2 % and the floor meet
    (0.049, 0.001),    # just below: the floor, no jump to another rule
    (0.0009, 0.001),   # a coordinate that barely moves
    (0.0, 0.001),
])
def test_band_is_two_percent_with_a_one_millimetre_floor(displacement, band):
    t = times(1.0)
    y = np.full_like(t, 0.1 + displacement)
    y[0] = 0.1
    s = metrics.settling_time(t, y, 0.1 + displacement)
    assert s["band_m"] == pytest.approx(band, rel=1e-12)
    assert s["band_rule"] == "max(2 % of |x_d - x(0)|, 1 mm)"


def test_band_is_continuous_in_the_displacement():
    t = times(0.01)
    bands = [metrics.settling_time(t, np.linspace(0.0, d, len(t)), d)["band_m"]
             for d in np.linspace(0.0, 0.1, 2001)]
    assert np.max(np.abs(np.diff(bands))) <= 0.02 * 0.1 / 2000 + 1e-15


def test_entering_the_band_at_the_last_sample_is_not_settled():
    t = times(2.0)
    y = np.zeros_like(t)
    y[-1] = 0.2  # at the target only at t_end
    s = metrics.settling_time(t, y, 0.2)
    assert s["value"] is None and s["status"] == "not settled within t_end"
    y[-2] = 0.2  # two samples inside: settled at t_end - dt
    assert metrics.settling_time(t, y, 0.2)["value"] == pytest.approx(2.0 - DT)
    y[:] = 0.0  # never inside
    assert metrics.settling_time(t, y, 0.2)["value"] is None


def test_a_coordinate_that_never_leaves_its_band_settles_at_once():
    t = times(1.0)
    assert metrics.settling_time(t, np.full_like(t, 0.5), 0.5)["value"] == 0.0


# ---------------------------------------------------------------------- speed
def test_speed_settling_time_is_the_last_time_above_two_percent_of_the_peak():
    """|v| = 2 t exp(1 - 2 t) peaks at 1 m/s (t = 0.5 s); it falls below 0.02 m/s for good
    where 2 t exp(1 - 2 t) = 0.02, found here by bisection on the formula."""
    t = times(6.0)
    speed = 2 * t * np.exp(1 - 2 * t)
    lo, hi = 0.5, 6.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if 2 * mid * math.exp(1 - 2 * mid) > 0.02 else (lo, mid)
    s = metrics.speed_settling_time(t, speed)
    assert s["threshold_mps"] == pytest.approx(0.02, rel=1e-6)
    assert s["value"] == pytest.approx(math.ceil(hi / DT) * DT, abs=1e-12)
    # a 5 % threshold would settle at 3.07 s instead of 3.54 s
    assert s["value"] > metrics.speed_settling_time(t, speed, fraction=0.05)["value"] + 0.4


def test_speed_settling_of_a_run_still_moving_at_the_end_is_none():
    t = times(1.0)
    assert metrics.speed_settling_time(t, 0.1 + t)["value"] is None


def bells(t, centres, heights, width=0.4):
    """Sum of raised-cosine bells (each 0 outside centre +- width/2)."""
    out = np.zeros_like(t)
    for c, h in zip(centres, heights):
        u = np.clip((t - c) / width, -0.5, 0.5)
        out += h * np.cos(np.pi * u) ** 2
    return out


def test_speed_peaks_count_reversals_not_ripple():
    t = times(4.0)
    one = bells(t, [0.5], [1.0])
    assert metrics.speed_peaks(one) == 1
    # an overshoot and a return: the speed passes through zero between two bells
    assert metrics.speed_peaks(bells(t, [0.5, 1.2, 1.9], [1.0, 0.4, 0.1])) == 3
    # a ripple 3 % of the peak on the bell's flank is not a peak (5 % prominence)
    ripple = one + 0.03 * np.sin(2 * np.pi * t / 0.05) * (np.abs(t - 0.5) < 0.2)
    assert metrics.speed_peaks(ripple) == 1
    # a second bell 4 % high is not one either, at 6 % it is
    assert metrics.speed_peaks(bells(t, [0.5, 1.5], [1.0, 0.04])) == 1
    assert metrics.speed_peaks(bells(t, [0.5, 1.5], [1.0, 0.06])) == 2


# ---------------------------------------------------------------------- path
def rotate(points, angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.asarray(points) @ np.array([[c, s], [-s, c]])


@pytest.mark.parametrize("angle", [0.0, 0.7, -2.3, math.pi])
def test_path_deviation_is_perpendicular_per_side_and_overshoot_along_the_line(angle):
    """Start (0, 0), target (1, 0): out to 0.1 m left of the line, past the target to
    (1.2, -0.05), back to the target. By hand: left 0.1, right 0.05, overshoot 0.2.
    The distance from the segment would be 0.206 m (at (1.2, -0.05)); rotating the whole
    reach leaves every number unchanged."""
    corners = np.array([[0.0, 0.0], [0.5, 0.1], [1.2, -0.05], [1.0, 0.0]])
    s = np.linspace(0.0, 3.0, 3001)
    path = np.array([np.interp(s, [0, 1, 2, 3], corners[:, i]) for i in (0, 1)]).T
    path, target = rotate(path, angle), rotate([[1.0, 0.0]], angle)[0]
    dev = metrics.path_deviation(path, target)
    assert dev["left"] == pytest.approx(0.1, abs=1e-12)
    assert dev["right"] == pytest.approx(0.05, abs=1e-12)
    assert dev["max"] == pytest.approx(0.1, abs=1e-12)
    assert metrics.overshoot(path, target) == pytest.approx(0.2, abs=1e-12)


def test_left_is_counter_clockwise_from_the_reach_direction():
    # reaching along +y, a detour to -x is on the left
    path = np.array([[0.0, 0.0], [-0.03, 0.5], [0.0, 1.0]])
    dev = metrics.path_deviation(path, np.array([0.0, 1.0]))
    assert (dev["left"], dev["right"]) == (pytest.approx(0.03), 0.0)


def test_reach_metrics_report_both_sides_and_the_wrist():
    """The short-range reach (0, 0.6) -> (-0.2, 0.4) m runs along (-1, -1)/sqrt 2; its left is
    (1, -1)/sqrt 2. A bump of 1 cm along (1, -1)/sqrt 2 half-way is 10 mm on the left, a bump
    along the line itself is no deviation at all."""
    t = times(1.0)
    x = np.column_stack([np.linspace(0.0, -0.2, len(t)), np.linspace(0.6, 0.4, len(t))])
    v = np.zeros_like(x)
    v[:, 0] = 1.0
    theta = np.zeros((len(t), 3))
    theta[-1, 2] = math.radians(-30.0)

    def of(path):
        return metrics.reach_metrics(t, path, v, np.ones((len(t), 9)), np.zeros(len(t)),
                                     np.zeros(len(t), bool), [-0.2, 0.4], theta=theta)

    along = x.copy()
    along[500] += 0.01 * np.array([-1.0, -1.0]) / math.sqrt(2)
    assert of(along).max_path_deviation_m == pytest.approx(0.0, abs=1e-15)
    bump = x.copy()
    bump[500] += 0.01 * np.array([1.0, -1.0]) / math.sqrt(2)
    m = of(bump)
    assert m.path_deviation_m.left == pytest.approx(0.01, rel=1e-12)
    assert m.path_deviation_m.right == pytest.approx(0.0, abs=1e-15)
    assert m.max_path_deviation_m == m.path_deviation_m.left
    assert m.final_wrist_angle_deg == pytest.approx(-30.0)
    assert m.speed_peaks == 1 and m.peak_speed_mps == 1.0


def test_prominent_peaks_are_scipys_find_peaks():
    """The numpy peak finder behind speed_peaks gives scipy.signal.find_peaks' peaks: noise,
    plateaus (a flat top counts once, at its middle), integer steps and decaying oscillations."""
    from scipy.signal import find_peaks

    from reacharm.experiments.metrics import prominent_peaks

    rng = np.random.default_rng(7)
    for trial in range(1200):
        n = int(rng.integers(3, 300))
        kind = trial % 4
        if kind == 0:
            x = rng.standard_normal(n)
        elif kind == 1:
            x = np.round(rng.standard_normal(n), 1)
        elif kind == 2:
            t = np.linspace(0, 3, n)
            x = np.abs(np.sin(rng.uniform(1, 30) * t)) * np.exp(-t) + 1e-3 * rng.standard_normal(n)
        else:
            x = rng.integers(0, 3, n).astype(float)
        h = rng.uniform(0, 1.5) * max(float(np.ptp(x)), 0.1)
        np.testing.assert_array_equal(prominent_peaks(x, h), find_peaks(x, prominence=h)[0], err_msg=str(trial))
