"""The range-of-motion metric and the default checks against the human arm: known answers on
synthetic angles, the limits read from the FMU with a run's overrides, flagged runs that still
pass, and the workspace figure's marks."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import reacharm as ra
from reacharm.experiments import range_of_motion as rom
from reacharm.experiments.checks import HUMAN_LIMITS, counts_toward_pass
from reacharm.experiments.scenario import TargetGrid
from reacharm.outputs import figures_workspace, tables
from test_scenario import BASE, error_of, load_text

DEG = math.pi / 180


def test_known_excursions_times_and_force_ratio():
    time = np.arange(11) * 0.1  # 0 ... 1 s
    theta = np.zeros((11, 3))
    theta[:, 0] = 10 * DEG  # inside throughout
    theta[3:6, 1] = -5 * DEG  # elbow below its 0 for three samples: 0.3 s
    theta[8:, 2] = np.array([75, 80, 72]) * DEG  # wrist above 70 from t = 0.8 to the end: 0.3 s
    F = np.full((11, 9), 10.0)
    F[4, 6] = 150.0  # muscle 7 over its Fmax of 100 N
    out = rom.range_of_motion(time, theta, F, np.array([-90, 0, -70]) * DEG, np.array([130, 130, 70]) * DEG,
                              np.full(9, 100.0))
    j = out["joints"]
    assert j["theta1"]["time_outside_s"] == 0 and j["theta1"]["max_excursion_deg"] == 0
    assert j["theta2"]["time_outside_s"] == pytest.approx(0.3) and j["theta2"]["max_excursion_deg"] == pytest.approx(5)
    assert j["theta3"]["time_outside_s"] == pytest.approx(0.3) and j["theta3"]["max_excursion_deg"] == pytest.approx(10)
    assert j["theta3"]["angle_max_deg"] == pytest.approx(80) and j["theta2"]["range_min_deg"] == pytest.approx(0)
    assert out["outside"] and out["worst_joint"] == "theta3" and out["max_excursion_deg"] == pytest.approx(10)
    assert out["time_outside_s"] == pytest.approx(0.6)  # the two joints are outside at different times
    assert out["max_force_muscle"] == 7 and out["max_force_ratio"] == pytest.approx(1.5) and out["over_Fmax"]
    inside = rom.range_of_motion(time, np.full((11, 3), 10 * DEG), F / 10, np.full(3, 0.0), np.full(3, 1.0),
                                 np.full(9, 100.0))
    assert not inside["outside"] and inside["worst_joint"] is None and inside["time_outside_s"] == 0
    assert inside["max_force_ratio"] == pytest.approx(0.15) and not inside["over_Fmax"]


def test_limits_come_from_the_fmu_with_the_run_overrides(plant_fmu):
    lim = rom.limits_of(str(plant_fmu), {})
    # Holzbaur et al. 2005 (docs/model.md, section 1.1): the FMU carries them, Python does not
    assert np.degrees(lim["thetaMin"]) == pytest.approx([-90, 0, -70])
    assert np.degrees(lim["thetaMax"]) == pytest.approx([130, 130, 70])
    assert lim["Fmax"][0] == pytest.approx(2412.97) and len(lim["Fmax"]) == 9
    over = rom.limits_of(str(plant_fmu), {"thetaMax[3]": 0.4, "Fmax[7]": 5.0})
    assert over["thetaMax"][2] == 0.4 and over["Fmax"][6] == 5.0 and over["thetaMax"][0] == lim["thetaMax"][0]
    assert rom.limits_of("", {}) is None  # a result without an FMU (built by hand): no metric
    with pytest.raises(ValueError, match=r"thetaMin\[2\] = 1 > thetaMax\[2\] = 0.5; Fmax\[4\] = 0 \(expected > 0 N\)"):
        rom.limits_of(str(plant_fmu), {"thetaMin[2]": 1.0, "thetaMax[2]": 0.5, "Fmax[4]": 0.0})


def test_every_scenario_has_the_flag_only_defaults_unless_turned_off(tmp_path):
    s = load_text(tmp_path, BASE)
    defaults = [c for c in s.checks if c.source.startswith("default.")]
    assert [c.kind for c in defaults] == list(HUMAN_LIMITS) and all(c.flags_only for c in defaults)
    assert all(c.applies(spec) for c in defaults for spec in s.runs)
    off = load_text(tmp_path, BASE + "checks:\n  - range_of_motion: false\n")
    assert [c.source for c in off.checks] == ["default.physiological_force"]
    only = load_text(tmp_path, BASE + "checks:\n  - where: {ke: 25}\n    range_of_motion: true\n"
                                      "  - physiological_force: false\n")
    assert [c.source for c in only.checks] == ["checks[0].range_of_motion"] and only.checks[0].flags_only


@pytest.mark.parametrize("text, path, expected", [
    ("checks:\n  - range_of_motion: 1\n", "checks[0].range_of_motion", "true or false"),
    ("checks:\n  - where: {ke: 25}\n    physiological_force: false\n", "checks[0].where", "no where with"),
])
def test_bad_human_limit_entries_are_refused(tmp_path, text, path, expected):
    err = error_of(tmp_path, BASE + text)
    assert err.path == path and expected in str(err)


@pytest.fixture(scope="module")
def flagged_and_clean():
    """Two 0.3 s reaches on the closed-loop FMU: one with the wrist's upper limit below its start
    angle (30 deg) and the wrist flexor's Fmax below its force, one with the FMU's limits."""
    doc = {"name": "rom", "controller": {"k": 10, "ke": 25}, "targets": {"points": {"short": [-0.2, 0.4]}},
           "simulation": {"t_end": 0.3}, "checks": [{"max_force": 1000}]}
    narrow = {**doc, "name": "narrow", "model": {"thetaMax[3]": 0.4, "Fmax[7]": 1.0}}
    return ra.run([narrow, doc], engine="fmu")


def test_a_run_outside_the_range_is_flagged_and_still_passes(flagged_and_clean):
    narrow, clean = (r.runs[0] for r in flagged_and_clean)
    by_kind = {c.check: c.to_dict() for c in narrow.checks}
    rng, force = by_kind["range_of_motion"], by_kind["physiological_force"]
    assert rng["passed"] is False and rng["status"] == "flagged" and not counts_toward_pass(rng)
    assert force["passed"] is False and force["muscle"] == 7 and not counts_toward_pass(force)
    assert by_kind["max_force"]["passed"] and narrow.passed
    theta3 = narrow.result.theta[:, 2]
    m = narrow.metrics.range_of_motion.joints["theta3"]
    # an independent count of the samples above 0.4 rad, one 1 ms step each
    assert m.time_outside_s == pytest.approx(np.sum(theta3 > 0.4) * 1e-3) and m.time_outside_s > 0
    assert m.max_excursion_deg == pytest.approx(np.degrees(theta3.max() - 0.4))
    assert force["value"] == pytest.approx(narrow.result.F[:, 6].max() / 1.0)
    line = tables.run_table([("narrow", narrow)]).splitlines()[-1]
    assert "pass (flag: default.range_of_motion,default.physiological_force)" in line


def test_a_run_inside_the_range_is_clean(flagged_and_clean):
    clean = flagged_and_clean[1].runs[0]
    m = clean.metrics.range_of_motion
    assert not m.outside and not m.over_Fmax and m.time_outside_s == 0
    assert all(c.passed for c in clean.checks) and clean.passed
    assert tables.run_table([("rom", clean)]).splitlines()[-1].endswith("pass")


def test_workspace_figure_marks_the_runs_outside(tmp_path, monkeypatch):
    figs = []
    monkeypatch.setattr(figures_workspace, "save_figure", lambda fig, path: figs.append(fig) or path)
    grid = TargetGrid(x=(0.0, 0.1), y=(0.3,), cells={"a": (0, 0), "b": (1, 0)})

    class Spec:
        def __init__(self, name):
            self.target_name, self.target, self.k, self.ke, self.zeta = name, (0.0, 0.3), 10.0, 20.0, 0.0

    def metrics(outside, over, limits=True):  # what the figure reads of a run's Metrics
        return SimpleNamespace(final_error_m=0.001, settling_time_s=SimpleNamespace(x=1.0, y=1.0),
                               range_of_motion=SimpleNamespace(outside=outside, over_Fmax=over) if limits else None)

    runs = [(Spec("a"), metrics(True, False)), (Spec("b"), metrics(False, True))]
    figures_workspace.plot_workspace_heatmap(grid, runs, tmp_path / "w.png")
    fig = figs[-1]
    for ax in fig.axes[:2]:  # settling time and final error: both rows carry the marks
        crossed = [p for p in ax.patches if p.get_hatch() == "xx"]
        assert {round(p.get_x(), 9) for p in crossed} == {-0.05} and crossed  # cell "a" only
        assert [tuple(line.get_xdata()) for line in ax.lines if line.get_marker() == "^"] == [(pytest.approx(0.1),)]
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("range of motion" in t for t in labels) and any("Fmax" in t for t in labels)
    # runs whose FMU declares no limits: no marks, and the legend does not claim any
    figures_workspace.plot_workspace_heatmap(grid, [(Spec("a"), metrics(True, False, limits=False))],
                                             tmp_path / "w.png")
    assert not any("range of motion" in t.get_text() for t in figs[-1].legends[0].get_texts())


def test_both_engines_read_the_same_limits_and_agree():
    """The middle-range reach at ke = 5 folds the wrist far past its range (docs/model.md 1.2):
    the python engine reads the limits from the arm FMU, the fmu engine from the closed-loop FMU."""
    doc = {"name": "mid", "controller": {"k": 10, "ke": 5}, "targets": {"points": {"middle": [-0.4, 0.2]}},
           "simulation": {"t_end": 5.0}}
    a, b = (ra.run(doc, engine=e).runs[0].metrics.range_of_motion for e in ("python", "fmu"))
    assert a.outside and b.outside and a.worst_joint == b.worst_joint == "theta3"
    for j in rom.JOINTS:
        ja, jb = a.joints[j], b.joints[j]
        assert (ja.range_min_deg, ja.range_max_deg) == (jb.range_min_deg, jb.range_max_deg)
        assert ja.max_excursion_deg == pytest.approx(jb.max_excursion_deg, abs=1.0)
        assert ja.time_outside_s == pytest.approx(jb.time_outside_s, abs=0.05)
    assert a.max_excursion_deg > 45  # the wrist below -70 deg by more than 45 deg
    assert a.max_force_ratio == pytest.approx(b.max_force_ratio, rel=0.01)


def test_the_report_lists_the_flags_beside_the_verdict(tmp_path):
    from reacharm.outputs import report

    doc = {"name": "narrow", "model": {"thetaMax[3]": 0.4}, "controller": {"k": 10, "ke": 25},
           "targets": {"points": {"short": [-0.2, 0.4]}}, "simulation": {"t_end": 0.3}}
    (result,) = ra.run(doc, engine="fmu", out_dir=tmp_path, plots=False)
    assert result.passed
    page = report.render(tmp_path)
    assert page.count('(flag: default.range_of_motion)</span>') == 1


def test_a_study_samples_the_flag_and_the_flag_fails_no_sample():
    """A study over the wrist's upper limit: below the start angle (0.4 rad < 30 deg) the run is
    flagged, above it clean; neither sample fails, and the study table has the metric."""
    doc = {"name": "rom_study", "controller": {"k": 10, "ke": 25}, "targets": {"points": {"short": [-0.2, 0.4]}},
           "simulation": {"t_end": 0.3}, "checks": [{"max_force": 1000}],
           "study": {"design": "grid", "parameters": {"thetaMax[3]": {"min": 0.4, "max": 2.0, "n": 2}},
                     "analyse": ["final_error_m"]}}
    result = ra.study(doc, engine="fmu", plots=False)
    narrow, wide = result.rows
    key = "short_k10_ke25_zeta0"
    assert narrow[f"{key}.default.range_of_motion.passed"] is False and narrow[f"{key}.range_of_motion.outside"]
    assert wide[f"{key}.default.range_of_motion.passed"] is True and not wide[f"{key}.range_of_motion.outside"]
    assert narrow[f"{key}.range_of_motion.joints.theta3.range_max_deg"] == pytest.approx(math.degrees(0.4))
    assert narrow["passed"] and wide["passed"]
