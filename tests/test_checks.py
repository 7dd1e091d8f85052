"""The check kinds that hold the paper's prose claims: reading them from a scenario file and
evaluating them on metrics whose answers are known (no FMU needed)."""

from __future__ import annotations

import math
import textwrap

import pytest

from reacharm.experiments.records import Metrics
from test_scenario import BASE, error_of, load_text

SWEEP = BASE.replace("ke: 25", "ke: [5, 15, 25]")


ENERGY = {"value": True, "max_increase_J": 0.0, "tolerance_J": 1e-9, "tolerance_rule": "1e-9 J",
          "intervals_checked": 10, "intervals_total": 10, "E0_J": 1.0}


def metric_dict(**over):
    """The metrics block of summary.json, with the given values."""
    m = {"final_error_m": 0.0, "settling_time_s": {"x": 1.0, "y": 1.0}, "settling_band_m": {"x": 0.004, "y": 0.004},
         "settling_band_rule": {"x": "band", "y": "band"}, "speed_settling_time_s": 2.0,
         "speed_settling_threshold_mps": 0.02, "speed_peaks": 1, "overshoot_m": 0.0, "peak_speed_mps": 1.0,
         "max_path_deviation_m": 0.02, "path_deviation_m": {"left": 0.02, "right": 0.005}, "max_force_N": 10.0,
         "energy_monotone": ENERGY, "saturated_fraction": 0.0, "final_wrist_angle_deg": 30.0,
         "ellipsoid": {"minor_to_target_deg": 20.0, "major_to_shoulder_deg": 25.0, "axis_ratio": 3.0,
                       "major_Ns_per_m": {"start": 2.0, "at_peak_speed": 8.0, "end": 12.0}, "rule": "medians"}}
    m.update(over)
    return m


def metrics(**over) -> Metrics:
    """Typed metrics, as reach_metrics gives them, with the given values."""
    return Metrics.from_dict(metric_dict(**over))


def checks_of(tmp_path, text):
    s = load_text(tmp_path, SWEEP + textwrap.dedent(text))
    return s, {c.source: c for c in s.checks if not c.source.startswith("default.")}  # defaults: test_range_of_motion


def test_bounds_read_a_number_as_max_and_a_mapping_as_a_range(tmp_path):
    _, c = checks_of(tmp_path, """\
        checks:
          - claim: "Fig. 13: oscillatory"
            speed_peaks: {min: 4}
            speed_settling_time: 2.5
            path_deviation: {left: {min: 0.07}, right: 0.04}
            final_wrist_angle: {min: -90, max: 90}
            ellipsoid: {axis_ratio: {min: 3.0}, minor_to_target_deg: 40}
        """)
    assert c["checks[0].speed_peaks"].limit == {"min": 4.0}
    assert c["checks[0].speed_settling_time"].limit == {"max": 2.5}
    assert c["checks[0].path_deviation.left"].limit == {"min": 0.07}
    assert c["checks[0].path_deviation.right"].limit == {"max": 0.04}
    assert c["checks[0].final_wrist_angle"].limit == {"min": -90.0, "max": 90.0}
    assert c["checks[0].ellipsoid.axis_ratio"].limit == {"min": 3.0}
    assert all(ch.claim == "Fig. 13: oscillatory" for ch in c.values())


@pytest.mark.parametrize("text, path, expected", [
    ("checks:\n  - speed_peaks: {min: 1.5}\n", "checks[0].speed_peaks.min", "an integer >= 0"),
    ("checks:\n  - speed_settling_time: {min: 3, max: 2}\n", "checks[0].speed_settling_time.max", "a number >= min = 3"),
    ("checks:\n  - speed_settling_time: {}\n", "checks[0].speed_settling_time", "a range {min"),
    ("checks:\n  - path_deviation: {middle: 0.1}\n", "checks[0].path_deviation.middle", "one of the keys left, right, max"),
    ("checks:\n  - ellipsoid: {beauty: 1}\n", "checks[0].ellipsoid.beauty", "one of the keys minor_to_target_deg"),
    ("checks:\n  - claim: only a claim\n", "checks[0]", "at least one of the checks convergence"),
    ("checks:\n  - claim: 7\n    speed_peaks: 1\n", "checks[0].claim", "a string"),
])
def test_bad_check_fields_name_the_field(tmp_path, text, path, expected):
    err = error_of(tmp_path, SWEEP + text)
    assert err.path == path and expected in str(err)


def test_bounded_checks_pass_and_fail_at_their_limits(tmp_path):
    _, c = checks_of(tmp_path, """\
        checks:
          - speed_peaks: {min: 4}
            speed_settling_time: {min: 2.7, max: 3.1}
            path_deviation: {left: {min: 0.07}}
            ellipsoid: {growth_to_peak_speed: {min: 3.0}}
        """)
    peaks, settle = c["checks[0].speed_peaks"], c["checks[0].speed_settling_time"]
    assert peaks.evaluate(None, metrics(speed_peaks=4)).passed is True
    assert peaks.evaluate(None, metrics(speed_peaks=3)).passed is False
    assert settle.evaluate(None, metrics(speed_settling_time_s=2.95)).passed is True
    assert settle.evaluate(None, metrics(speed_settling_time_s=3.2)).passed is False
    assert settle.evaluate(None, metrics(speed_settling_time_s=2.6)).passed is False
    # not settled within t_end is later than any max: it fails a max and would pass a min alone
    assert settle.evaluate(None, metrics(speed_settling_time_s=None)).passed is False
    left = c["checks[0].path_deviation.left"]
    assert left.evaluate(None, metrics(path_deviation_m={"left": 0.08, "right": 0.0})).passed is True
    assert left.evaluate(None, metrics(path_deviation_m={"left": 0.0, "right": 0.08})).passed is False
    growth = c["checks[0].ellipsoid.growth_to_peak_speed"]
    out = growth.evaluate(None, metrics())
    assert out.value == pytest.approx(4.0) and out.passed is True
    # a run without an ellipsoid cannot pass an ellipsoid check
    out = growth.evaluate(None, metrics(ellipsoid=None))
    assert out.passed is False and "ellipsoids" in out.notes["why"]


def test_not_settled_passes_a_lower_bound(tmp_path):
    _, c = checks_of(tmp_path, "checks:\n  - speed_settling_time: {min: 6.0}\n")
    ch = c["checks[0].speed_settling_time"]
    assert ch.evaluate(None, metrics(speed_settling_time_s=None)).passed is True
    assert ch.evaluate(None, metrics(speed_settling_time_s=5.9)).passed is False


def test_compare_the_smallest_of_a_sweep(tmp_path):
    s, _ = checks_of(tmp_path, """\
        compare:
          - {metric: settling_time_x, less: {ke: 15}, than: {ke: [5, 25]}, description: "Fig. 8: fastest x"}
        """)
    cmp_ = s.comparisons[0]
    ids = {r.ke: r.run_id for r in s.runs}
    assert [(a.ke, b.ke) for a, b in cmp_.pairs(s.runs)] == [(15.0, 5.0), (15.0, 25.0)]
    by_id = {ids[5.0]: metrics(settling_time_s={"x": 2.0, "y": 1}), ids[15.0]: metrics(settling_time_s={"x": 1.5, "y": 1}),
             ids[25.0]: metrics(settling_time_s={"x": None, "y": 1})}
    out = cmp_.evaluate(by_id, s.runs)
    assert [o.passed for o in out] == [True, True]  # 1.5 < 2.0; a run not settled is later still
    by_id[ids[25.0]] = metrics(settling_time_s={"x": 1.4, "y": 1})
    assert [o.passed for o in cmp_.evaluate(by_id, s.runs)] == [True, False]
    by_id[ids[25.0]] = None  # a run that failed proves nothing
    assert [o.passed for o in cmp_.evaluate(by_id, s.runs)] == [True, False]
    by_id[ids[15.0]] = metrics(settling_time_s={"x": None, "y": 1})
    assert not any(o.passed for o in cmp_.evaluate(by_id, s.runs))


def test_comparable_names_reach_nested_and_derived_metrics(tmp_path):
    s, _ = checks_of(tmp_path, """\
        compare:
          - {metric: final_wrist_angle_abs_deg, less: {ke: 5}, than: {ke: 25}}
          - {metric: path_deviation_right_m, less: {ke: 5}, than: {ke: 25}}
          - {metric: ellipsoid_major_at_peak_speed_Ns_per_m, less: {ke: 5}, than: {ke: 25}}
        """)
    ids = {r.ke: r.run_id for r in s.runs}
    by_id = {ids[5.0]: metrics(final_wrist_angle_deg=-20.0, path_deviation_m={"left": 0.1, "right": 0.001}),
             ids[15.0]: metrics(), ids[25.0]: metrics(final_wrist_angle_deg=25.0)}
    values = [c.evaluate(by_id, s.runs)[0] for c in s.comparisons]
    assert [v.less_value for v in values] == [20.0, 0.001, 8.0]
    assert [v.than_value for v in values] == [25.0, 0.005, 8.0]
    assert [v.passed for v in values] == [True, True, False]
    assert math.isclose(values[0].less_value, 20.0)


class _Reach:
    """The samples a convergence check reads: |x - x_d| = 0.01 m until t = 1 s, then 0.001 m."""

    time = [0.0, 0.5, 1.0, 1.5, 2.0]
    target = [0.0, 0.0]
    x = [[0.01, 0.0], [0.01, 0.0], [0.001, 0.0], [0.001, 0.0], [0.001, 0.0]]


# one case per check kind: the entry, metrics just inside its limit, metrics just outside it
# (each 10 % from the limit, so a limit scaled or a comparison reversed fails one of the two)
@pytest.mark.parametrize("entry, source, passing, failing", [
    ("convergence: {tol: 0.005, after: 1.1}", "convergence", {}, {}),
    ("settling_time: {x: 2.0}", "settling_time.x",
     {"settling_time_s": {"x": 1.8, "y": 9.0}}, {"settling_time_s": {"x": 2.2, "y": 0.1}}),
    ("overshoot: 0.01", "overshoot", {"overshoot_m": 0.009}, {"overshoot_m": 0.011}),
    ("max_force: 100", "max_force", {"max_force_N": 90.0}, {"max_force_N": 110.0}),
    ("speed_settling_time: 2.0", "speed_settling_time", {"speed_settling_time_s": 1.8},
     {"speed_settling_time_s": 2.2}),
    ("speed_peaks: 3", "speed_peaks", {"speed_peaks": 3}, {"speed_peaks": 4}),
    ("path_deviation: {right: 0.01}", "path_deviation.right", {"path_deviation_m": {"left": 0.5, "right": 0.009}},
     {"path_deviation_m": {"left": 0.0, "right": 0.011}}),
    ("path_deviation: 0.05", "path_deviation.max", {"max_path_deviation_m": 0.045}, {"max_path_deviation_m": 0.055}),
    ("final_wrist_angle: {min: -50, max: 50}", "final_wrist_angle", {"final_wrist_angle_deg": -45.0},
     {"final_wrist_angle_deg": -55.0}),
    ("energy_monotone: true", "energy_monotone", {"energy_monotone": ENERGY},
     {"energy_monotone": {**ENERGY, "max_increase_J": 0.02, "value": False}}),
    ("ellipsoid: {axis_ratio: {min: 2.0}}", "ellipsoid.axis_ratio", {},
     {"ellipsoid": {**metric_dict()["ellipsoid"], "axis_ratio": 1.8}}),
    ("ellipsoid: {minor_to_target_deg: 22}", "ellipsoid.minor_to_target_deg", {},
     {"ellipsoid": {**metric_dict()["ellipsoid"], "minor_to_target_deg": 24.2}}),
])
def test_every_check_kind_fails_a_run_that_violates_it(tmp_path, entry, source, passing, failing):
    _, c = checks_of(tmp_path, f"checks:\n  - {entry}\n")
    check = c[f"checks[0].{source}"]
    if check.kind == "convergence":  # reads the samples: the same run, asked to converge earlier
        late = checks_of(tmp_path, "checks:\n  - convergence: {tol: 0.005, after: 0.9}\n")[1]
        good, bad = check.evaluate(_Reach, metrics()), late["checks[0].convergence"].evaluate(_Reach, metrics())
        assert good.value == bad.value == 1.0
    else:
        good, bad = check.evaluate(None, metrics(**passing)), check.evaluate(None, metrics(**failing))
    assert (good.passed, good.status) == (True, "pass"), good
    assert (bad.passed, bad.status) == (False, "fail"), bad
    assert good.to_dict()["status"] == "pass" and bad.to_dict()["passed"] is False
