"""Scenario files: schema errors name file, field path and expectation; sweeps expand right.

No FMU needed: the FMU's parameter table is stood in for by the reference model's defaults
under their FMI names, and the start point by the reference model's forward kinematics.
"""

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

import reference_arm as ra
from reacharm.experiments.scenario import ScenarioError, from_dict, load

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def fmi_parameters() -> dict[str, float]:
    out = {}
    for name, value in ra.DEFAULTS.items():
        if np.ndim(value):
            out.update({f"{name}[{i + 1}]": float(v) for i, v in enumerate(value)})
        else:
            out[name] = float(value)
    return out


PARAMS = fmi_parameters()
PARAMS["l0Scale"] = 1.0  # the FMUs' knob on the rest lengths (the reference model takes l0 itself)


class ReferenceModel:
    """What the loader asks of the arm, answered by the independent reference model."""

    parameter_defaults = PARAMS

    def reach(self, overrides):
        values = {**PARAMS, **overrides}
        return sum(values[f"L[{i}]"] for i in (1, 2, 3))

    def start_point(self, overrides):
        values = {**PARAMS, **overrides}
        theta = [values[f"theta0[{i}]"] for i in (1, 2, 3)]
        return ra.end_point(theta, ra.params(L=[values[f"L[{i}]"] for i in (1, 2, 3)]))


MODEL = ReferenceModel()


BASE = """\
name: demo
description: a test scenario
controller:
  k: 10
  ke: 25
targets:
  points: {short: [-0.2, 0.4]}
simulation:
  t_end: 1.0
"""


def write(tmp_path, text, name="s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def load_text(tmp_path, text):
    return load(write(tmp_path, text), MODEL)


def own_checks(s, spec):
    """The checks of run ``spec`` the file names (not the defaults every run has: test_range_of_motion)."""
    return [c for c in s.checks_for(spec) if not c.source.startswith("default.")]


def error_of(tmp_path, text) -> ScenarioError:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load(path, MODEL)
    err = info.value
    assert str(err).startswith(f"{path}: {err.path}: ")
    return err


# ---------------------------------------------------------------------- schema errors
def test_minimal_scenario_loads(tmp_path):
    s = load_text(tmp_path, BASE)
    assert [r.run_id for r in s.runs] == ["short_k10_ke25_zeta0"]
    r = s.runs[0]
    assert (r.dt, r.t_end, r.tolerance, r.zeta) == (1e-3, 1.0, 1e-6, 0.0)


def test_unknown_key_is_named_with_its_path(tmp_path):
    err = error_of(tmp_path, BASE.replace("  ke: 25", "  ke: 25\n  kee: 3"))
    assert err.path == "controller.kee"
    assert "expected one of the keys k, ke, zeta, targets" in str(err)
    assert "unknown key 'kee'" in str(err)
    err = error_of(tmp_path, BASE + "colour: red\n")
    assert err.path == "colour"


def test_wrong_type_in_a_sweep_names_the_element(tmp_path):
    err = error_of(tmp_path, BASE.replace("ke: 25", "ke: [5, 10, x]"))
    assert str(err).endswith("controller.ke[2]: expected a number >= 0, got 'x'")
    err = error_of(tmp_path, BASE.replace("k: 10", "k: ten"))
    assert err.path == "controller.k" and "expected a number > 0, got 'ten'" in str(err)
    err = error_of(tmp_path, BASE.replace("k: 10", "k: true"))
    assert err.path == "controller.k"
    err = error_of(tmp_path, BASE.replace("ke: 25", "ke: [[1, 2, 3]]"))
    assert err.path == "controller.ke[0]" and "9 numbers" in str(err)


@pytest.mark.parametrize("field,value", [("dt", 0), ("dt", -0.001), ("t_end", 0), ("t_end", -2)])
def test_non_positive_dt_or_t_end(tmp_path, field, value):
    text = BASE.replace("  t_end: 1.0", "  t_end: 1.0\n  dt: 0.001") if field == "dt" else BASE
    text = text.replace(f"{field}: 0.001" if field == "dt" else "t_end: 1.0", f"{field}: {value}")
    err = error_of(tmp_path, text)
    assert err.path == f"simulation.{field}"
    assert f"expected a number > 0, got {value}" in str(err)


def test_t_end_must_be_whole_steps(tmp_path):
    err = error_of(tmp_path, BASE.replace("t_end: 1.0", "t_end: 1.0005\n  dt: 0.001"))
    assert err.path == "simulation.t_end" and "whole number of steps" in str(err)


def test_target_out_of_reach(tmp_path):
    err = error_of(tmp_path, BASE.replace("[-0.2, 0.4]", "[0.6, 0.5]"))
    assert err.path == "targets.points.short"
    assert "within reach (|x_d| < L1 + L2 + L3 = 0.730 m, by at least 1e-06 m" in str(err)
    # the reach follows the model overrides
    err = error_of(tmp_path, BASE + "model:\n  L: [0.2, 0.1, 0.1]\n")
    assert "0.400 m" in str(err)
    # a generated ring is checked too, target by target
    err = error_of(tmp_path, BASE.replace("points: {short: [-0.2, 0.4]}", "ring: {n: 4, radius: 0.2}"))
    assert err.path == "targets.ring.labels[1]" and "got [" in str(err)


def test_unknown_fmu_parameter(tmp_path):
    err = error_of(tmp_path, BASE + "model:\n  r10: 0.05\n")
    assert err.path == "model.r10"
    assert "expected an FMU parameter name" in str(err) and "unknown key 'r10'" in str(err)
    err = error_of(tmp_path, BASE + "model:\n  l0: [0.1, 0.2]\n")
    assert err.path == "model.l0" and "a list of 9 numbers" in str(err)


def test_other_errors_name_their_fields(tmp_path):
    cases = {
        "controller.zeta": BASE.replace("ke: 25", "ke: 25\n  zeta: -1"),
        "simulation.tolerance": BASE + "  tolerance: 0\n",
        "targets.points.short[1]": BASE.replace("[-0.2, 0.4]", "[-0.2, y]"),
        "checks[0].overshoot": BASE + "checks:\n  - overshoot: big\n",
        "checks[1]": BASE + "checks:\n  - overshoot: 0.1\n  - where: {ke: 25}\n",
        "checks.settling_time.z": BASE + "checks:\n  settling_time: {z: 1}\n",
        "checks[0].where.target": BASE + "checks:\n  - where: {target: far}\n    max_force: 10\n",
        "compare[0].metric": BASE + "compare:\n  - {metric: beauty, less: {}, than: {}}\n",
        "name": BASE.replace("name: demo", "name: 'a b'"),
        "controller.k": BASE.replace("  k: 10\n", ""),
    }
    for path, text in cases.items():
        assert error_of(tmp_path, text).path == path


def test_invalid_yaml_names_the_line(tmp_path):
    err = error_of(tmp_path, BASE + "checks: [\n")
    assert err.path.startswith("line ")


def test_yaml_exponent_without_dot_is_a_number(tmp_path):
    s = load_text(tmp_path, BASE + "  tolerance: 1e-8\n")
    assert s.tolerance == 1e-8


# ---------------------------------------------------------------------- expansion
def test_sweep_grid_is_the_cartesian_product(tmp_path):
    s = load_text(tmp_path, BASE.replace("ke: 25", "ke: [5, 10, 15]\n  zeta: [0, 1]").replace(
        "{short: [-0.2, 0.4]}", "{short: [-0.2, 0.4], middle: [-0.4, 0.2]}"))
    got = [(r.target_name, r.k, r.ke, r.zeta) for r in s.runs]
    want = [(t, 10.0, ke, z) for t in ("short", "middle") for ke in (5.0, 10.0, 15.0) for z in (0.0, 1.0)]
    assert got == want
    assert len({r.run_id for r in s.runs}) == 12
    assert s.runs[0].target == (-0.2, 0.4)


def test_groups_restrict_targets_and_duplicates_run_once(tmp_path):
    text = BASE.replace("""controller:
  k: 10
  ke: 25
""", """controller:
  - {k: 10, ke: [5, 25], zeta: 1}
  - {k: 10, ke: 25, zeta: 0, targets: middle}
  - {k: 10, ke: 5, zeta: 1}
""").replace("{short: [-0.2, 0.4]}", "{short: [-0.2, 0.4], middle: [-0.4, 0.2]}")
    s = load_text(tmp_path, text)
    assert [r.run_id for r in s.runs] == [
        "short_k10_ke5_zeta1", "short_k10_ke25_zeta1", "middle_k10_ke5_zeta1", "middle_k10_ke25_zeta1",
        "middle_k10_ke25_zeta0"]


def test_ke_vector_and_theta0_in_degrees(tmp_path):
    s = load_text(tmp_path, BASE.replace("ke: 25", "ke: [[1, 2, 3, 4, 5, 6, 7, 8, 9], 4]")
                  + "model:\n  theta0: [50, 60, 20]\n  'L[3]': 0.16\n  c0: 0.3\n")
    assert s.runs[0].ke == tuple(float(i) for i in range(1, 10)) and s.runs[1].ke == 4.0
    assert s.runs[0].controller().ke_vector[8] == 9.0
    p = s.runs[0].parameters
    assert math.isclose(p["theta0[2]"], math.radians(60)) and p["L[3]"] == 0.16 and p["c0"] == 0.3


def test_ring_around_the_start(tmp_path):
    s = load_text(tmp_path, BASE.replace("points: {short: [-0.2, 0.4]}",
                                         "ring: {n: 8, radius: 0.1, start_angle_deg: 180}"))
    assert list(s.targets) == list("ABCDEFGH")
    pts = np.array(list(s.targets.values()))
    start = MODEL.start_point({})
    np.testing.assert_allclose(np.linalg.norm(pts - start, axis=1), 0.1, atol=1e-12)
    np.testing.assert_allclose(s.targets["A"], start + [-0.1, 0.0], atol=1e-12)
    np.testing.assert_allclose(s.targets["C"], start + [0.0, -0.1], atol=1e-12)


GRID = "grid: {x: {min: -0.4, max: 0.4, n: 5}, y: {min: 0.0, max: 0.4, n: 3}, radius: {min: 0.25, max: 0.45}}"


def test_grid_targets_inside_a_ring_around_the_shoulder(tmp_path):
    s = load_text(tmp_path, BASE.replace("points: {short: [-0.2, 0.4]}", GRID))
    xs, ys = (-0.4, -0.2, 0.0, 0.2, 0.4), (0.0, 0.2, 0.4)
    kept = [(x, y) for y in ys for x in xs if 0.25 <= math.hypot(x, y) <= 0.45]
    assert list(s.targets.values()) == kept and len(kept) == 9
    assert s.grid.x == xs and s.grid.y == ys
    assert s.targets["x-0.200_y0.400"] == (-0.2, 0.4) and s.grid.cells["x-0.200_y0.400"] == (1, 2)
    assert s.grid.cells["x0.000_y0.400"] == (2, 2)  # no "-0.000"
    assert [r.run_id for r in s.runs][:2] == ["x-0.400_y0.000_k10_ke25_zeta0", "x0.400_y0.000_k10_ke25_zeta0"]
    assert load_text(tmp_path, BASE).grid is None


def test_grid_errors_name_their_fields(tmp_path):
    def grid_error(grid):
        return error_of(tmp_path, BASE.replace("points: {short: [-0.2, 0.4]}", grid))

    err = grid_error("grid: {x: {min: -0.4, max: 0.4, n: 5}, y: {min: 0.0, max: 0.7, n: 3}}")
    assert err.path == "targets.grid" and "within reach" in str(err)  # (0.4, 0.7) is beyond 0.73 m
    err = grid_error("grid: {x: {min: 0.4, max: -0.4, n: 5}, y: {min: 0.1, max: 0.2, n: 2}}")
    assert err.path == "targets.grid.x.max" and "a number > min = 0.4" in str(err)
    err = grid_error("grid: {x: {min: 0.1, max: 0.2, n: 0}, y: {min: 0.1, max: 0.2, n: 2}}")
    assert err.path == "targets.grid.x.n"
    err = grid_error("grid: {x: {min: 0.1, max: 0.2, n: 2}}")
    assert err.path == "targets.grid.y" and "missing required field" in str(err)
    err = grid_error("grid: {x: {min: 0.1, max: 0.2, n: 2}, y: {min: 0.1, max: 0.2, n: 2}, radius: {min: 0.6}}")
    assert err.path == "targets.grid.radius" and "keep at least one grid point" in str(err)
    err = grid_error("grid: {x: {min: 0.1, max: 0.2, n: 2}, y: {min: 0.1, max: 0.2, n: 2}, radius: {r: 1}}")
    assert err.path == "targets.grid.radius.r"


def test_where_selects_by_target_coordinates(tmp_path):
    s = load_text(tmp_path, BASE.replace("points: {short: [-0.2, 0.4]}", GRID) + textwrap.dedent("""        checks:
          - where: {target_x: {max: 0.0}, target_y: {min: 0.1}}
            max_force: 50
        """))
    selected = [r.target for r in s.runs if own_checks(s, r)]
    assert selected == [(-0.4, 0.2), (-0.2, 0.2), (-0.2, 0.4), (0.0, 0.4)]
    assert s.checks[0].where.describe() == {"target_x": {"min": -math.inf, "max": 0.0},
                                            "target_y": {"min": 0.1, "max": math.inf}}
    err = error_of(tmp_path, BASE + "checks:\n  - where: {target_x: {max: 0, min: 0.1}}\n    max_force: 1\n")
    assert err.path == "checks[0].where.target_x.max"
    err = error_of(tmp_path, BASE + "checks:\n  - where: {target_y: 0.1}\n    max_force: 1\n")
    assert err.path == "checks[0].where.target_y" and "a mapping" in str(err)


def test_outputs_switch_the_monitors(tmp_path):
    s = load_text(tmp_path, BASE)
    assert (s.ellipsoids, s.lyapunov) == (False, True)
    s = load_text(tmp_path, BASE + "outputs: {ellipsoids: true, lyapunov: false}\n")
    assert (s.ellipsoids, s.lyapunov) == (True, False)
    err = error_of(tmp_path, BASE + "outputs: {lyapunov: no-thanks}\n")
    assert err.path == "outputs.lyapunov" and "true or false" in str(err)


def test_plots_select_the_runs_with_figures_of_their_own(tmp_path):
    sweep = BASE.replace("ke: 25", "ke: [5, 25]")
    s = load_text(tmp_path, sweep)
    assert all(s.plotted(kind, r) for kind in ("runs", "ellipsoids") for r in s.runs)  # default: every run
    s = load_text(tmp_path, sweep + "outputs: {ellipsoids: true}\nplots: {runs: {ke: 5}, ellipsoids: false}\n")
    assert [s.plotted("runs", r) for r in s.runs] == [True, False]
    assert not any(s.plotted("ellipsoids", r) for r in s.runs)
    cases = {
        "plots.stick": sweep + "plots: {stick: true}\n",
        "plots.runs": sweep + "plots: {runs: 3}\n",
        "plots.runs.colour": sweep + "plots: {runs: {colour: red}}\n",
        "plots.ellipsoids": sweep + "plots: {ellipsoids: {ke: 5}}\n",  # no ellipsoids computed
        "plots": sweep + "plots: [runs]\n",
    }
    for path, text in cases.items():
        assert error_of(tmp_path, text).path == path, path
    err = error_of(tmp_path, sweep + "plots: {runs: {ke: 7}}\n")
    assert err.path == "plots.runs" and "matched none" in str(err) and "short_k10_ke5_zeta0" in str(err)
    assert "outputs: {ellipsoids: true}" in str(error_of(tmp_path, cases["plots.ellipsoids"]))


def test_checks_select_runs_with_where(tmp_path):
    s = load_text(tmp_path, BASE.replace("ke: 25", "ke: [5, 25]") + textwrap.dedent("""\
        checks:
          - energy_monotone: true
          - where: {ke: 25}
            settling_time: {x: 2.0, y: 2.5}
            convergence: {tol: 0.002, after: 0.8}
        """))
    kinds = [[c.kind for c in own_checks(s, r)] for r in s.runs]
    assert kinds[0] == ["energy_monotone"]
    assert kinds[1] == ["energy_monotone", "settling_time.x", "settling_time.y", "convergence"]


def test_compare_needs_one_run_per_target(tmp_path):
    base = BASE.replace("ke: 25", "ke: [5, 25]\n  zeta: [0, 1]")
    ok = base + "compare:\n  - {metric: max_force_N, less: {ke: 5, zeta: 1}, than: {ke: 25, zeta: 0}}\n"
    s = load_text(tmp_path, ok)
    pairs = s.comparisons[0].pairs(s.runs)
    assert [(a.run_id, b.run_id) for a, b in pairs] == [("short_k10_ke5_zeta1", "short_k10_ke25_zeta0")]
    err = error_of(tmp_path, base + "compare:\n  - {metric: max_force_N, less: {ke: 5}, than: {ke: 25, zeta: 0}}\n")
    assert err.path == "compare[0].less" and "exactly one run per target" in str(err)


def test_shipped_scenarios_are_valid():
    files = sorted(SCENARIOS.glob("*.yaml"))
    assert {f.name for f in files} >= {"paper_short_range.yaml", "paper_middle_range.yaml",
                                       "paper_virtual_damper.yaml", "all_range.yaml", "quick.yaml"}
    for f in files:
        s = load(f, MODEL)
        assert s.runs and (s.checks or s.study and s.comparisons), f"{f.name} has no runs or no checks"
        assert s.name == f.stem


def test_a_scenario_built_in_code_is_the_same_as_its_file(tmp_path):
    """from_dict takes the parsed document; errors name the given source."""
    import yaml

    in_code = from_dict(yaml.safe_load(BASE), source="demo-in-code", model=MODEL)
    on_disk = load_text(tmp_path, BASE)
    assert [r.describe() for r in in_code.runs] == [r.describe() for r in on_disk.runs]
    with pytest.raises(ScenarioError) as info:
        from_dict({**yaml.safe_load(BASE), "controller": {"k": -1}}, source="demo-in-code", model=MODEL)
    assert str(info.value) == "demo-in-code: controller.k: expected a number > 0, got -1"


def test_ke_defaults_to_the_controllers_default(tmp_path):
    """No ke: the same 25 N as the Python and the Modelica controller."""
    from reacharm.controllers import DEFAULT_KE, TaskSpaceController

    s = load_text(tmp_path, BASE.replace("  ke: 25\n", ""))
    assert s.runs[0].ke == DEFAULT_KE == TaskSpaceController().ke
    text = (Path(__file__).resolve().parents[1] / "modelica" / "ReachingArm" / "Controllers"
            / "TaskSpaceController.mo").read_text()
    assert f"ke[9](each unit = \"N\") = {{{', '.join(['25'] * 9)}}}" in text
