"""``reacharm stability`` end to end, and the energy / Lyapunov monitors (Section 3)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import reference_arm as ref
from reacharm import api, cli, simulate
from reacharm import compiler
from reacharm.analysis import feasibility, linear, lyapunov
from reacharm.analysis import stability as analysis
from reacharm.controllers import TaskSpaceController
from reacharm.engines.fmu_loop import FmuLoopEngine
from reacharm.engines.modelexchange import ModelExchange
from reacharm.engines import ArmModel
from reacharm.experiments.scenario import load

MIDDLE = [-0.40, 0.20]
SCENARIO = """\
name: stab_middle
description: middle-range reach (Table 3), two internal-force levels
controller:
  k: 10
  ke: [10, 25]
  zeta: 0
targets:
  points: {{middle: {target}}}
simulation: {{t_end: {t_end}, dt: 0.001, tolerance: 1.0e-6}}
"""


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scenarios") / "stab_middle.yaml"
    path.write_text(SCENARIO.format(target=MIDDLE, t_end=5.0))
    return path


@pytest.fixture(scope="module")
def cli_run(plant_fmu, scenario_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    rc = cli.main(["stability", str(scenario_file), "--out", str(out), "--fmu", str(plant_fmu)])
    return rc, out / "stab_middle"


def test_cli_writes_json_table_and_plots(cli_run, capsys):
    rc, d = cli_run
    assert rc == 0
    for name in ("stability.json", "stability.txt", "poles.png", "energy.png"):
        assert (d / name).is_file(), name
    assert (d / "poles.png").stat().st_size > 10_000
    doc = json.loads((d / "stability.json").read_text())
    assert doc["all_stable_on_manifold"] is True
    assert [r["id"] for r in doc["runs"]] == ["middle_k10_ke10_zeta0", "middle_k10_ke25_zeta0"]
    table = (d / "stability.txt").read_text()
    assert "middle_k10_ke25_zeta0" in table and "self-motion" in table


def test_json_holds_the_equilibrium_and_its_modes(cli_run):
    _, d = cli_run
    doc = json.loads((d / "stability.json").read_text())
    for run in doc["runs"]:
        assert run["status"] == "ok" and run["error"] is None
        theta = np.array(run["theta"])
        # the equilibrium is on the target: x(theta) by the independent model
        assert np.allclose(ref.end_point(theta), MIDDLE, atol=1e-9)
        ev = np.array(run["eigenvalues"])
        assert ev.shape == (6, 2)
        assert list(ev[:, 0]) == sorted(ev[:, 0])
        sm = run["self_motion_eigenvalue"]
        assert sm is not None and np.hypot(*sm) < 1e-6
        assert run["self_motion_angle_to_null_J_deg"] < 1e-3
        assert run["stable_on_manifold"] is True
        others = [l for l in ev if not np.allclose(l, sm)]
        assert len(others) == 5 and all(re < 0 for re, _ in others)
        slowest = max(re for re, _ in others)
        assert run["slowest_time_constant_s"] == pytest.approx(-1 / slowest)
        assert run["parameters"] == {}
        assert run["monitors"]["energy_monotone"]["value"] is True
        assert run["rest"]["converged"] and run["feasibility"]["feasible"]
    # ke = 25: a real slowest mode, a motion that keeps its sign pattern: the branch predicts the
    # decay, the averaged system (c = 1.25/b for all) does not
    run = doc["runs"][1]
    assert run["slowest_eigenvalue"][1] == 0.0
    assert run["branch"]["kept"] and run["branch"]["self_consistent"]
    assert run["prediction"]["model"] == "branch"
    c = run["comparison"]
    assert c["nonlinear_rate_per_s"] == pytest.approx(c["branch_rate_per_s"], rel=0.01)
    assert run["nonlinear_decay"]["r2"] > 0.999
    # the lengthening muscles of that cone damp with c = 2.25/b: faster than the average
    assert c["branch_rate_per_s"] > c["linear_rate_per_s"] * 1.005


def test_a_run_stopped_mid_reach_is_continued_to_its_equilibrium(plant_fmu, scenario_file):
    """Stopped at 0.3 s, mid-reach, the run is continued on the continuous closed loop to the
    equilibrium its trajectory converges to: the one the full run ends at (the python engine's
    hold makes the two trajectories differ by ~0.1 mm), reported with how far the run was."""
    with ArmModel(plant_fmu) as model:
        sc = load(scenario_file, model)
    full = dict(zip(["ke10", "ke25"], api.stability(sc, plant_fmu=plant_fmu, t_end=12.0)))
    sc.runs[:] = [dataclasses.replace(s, t_end=0.3) for s in sc.runs]
    for key, early in zip(["ke10", "ke25"], api.stability(sc, plant_fmu=plant_fmu)):
        assert early.status == "ok" and early.scenario == "stab_middle"
        rest = early.analysis["rest"]
        assert rest["continued_s"] > 2.0 and rest["run_end_error_m"] > 0.05
        assert rest["run_end_distance_rad"] > 0.2
        np.testing.assert_allclose(early.theta, full[key].theta, atol=2e-3)


def test_an_analysis_that_fails_is_reported_and_the_others_go_on(plant_fmu, scenario_file, tmp_path,
                                                                  monkeypatch):
    real = linear.find_equilibrium

    def failing(me, controller, target, theta, **kw):
        if controller.ke == 10.0:
            raise linear.EquilibriumError(f"{kw.get('label', '')}: Newton did not converge (test)")
        return real(me, controller, target, theta, **kw)

    monkeypatch.setattr(linear, "find_equilibrium", failing)
    entries = api.stability(scenario_file, plant_fmu=plant_fmu, jobs=1, out_dir=tmp_path)  # the patch is in this process
    bad, good = entries
    assert bad.status == "no equilibrium" and not bad.stable_on_manifold and bad.theta is None
    assert "middle_k10_ke10_zeta0" in bad.error and "did not converge" in bad.error
    assert good.status == "ok" and good.stable_on_manifold and good.series["E"].size <= 2000
    doc = json.loads((tmp_path / "stab_middle" / "stability.json").read_text())
    assert doc["runs"][0]["status"] == "no equilibrium"
    assert "eigenvalues" not in doc["runs"][0] and doc["all_stable_on_manifold"] is False
    assert "did not converge" in (tmp_path / "stab_middle" / "stability.txt").read_text()
    rc = cli.main(["stability", str(scenario_file), "--out", str(tmp_path), "--fmu", str(plant_fmu)])
    assert rc == 1


def test_a_t_end_off_the_step_grid_is_refused_before_anything_runs(plant_fmu, scenario_file, tmp_path, capsys):
    with pytest.raises(ValueError, match=r"t_end 2.0005: expected a whole number of steps dt = 0.001 s of .*stab_middle"):
        api.stability(scenario_file, plant_fmu=plant_fmu, t_end=2.0005, out_dir=tmp_path)
    rc = cli.main(["stability", str(scenario_file), "--out", str(tmp_path), "--fmu", str(plant_fmu), "--t-end", "2.0005"])
    assert rc == 2 and "whole number of steps" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_the_scenario_sets_the_stability_horizon_and_the_command_line_overrides_it(plant_fmu, tmp_path, capsys):
    """`stability: {t_end}` in the file is the horizon `reacharm stability` simulates (the same
    entries as `--t-end` with that value, recorded in stability.json); `--t-end` wins over it."""
    path = tmp_path / "stab_middle.yaml"
    path.write_text(SCENARIO.format(target=MIDDLE, t_end=1.0) + "stability: {t_end: 2.5}\n")
    with ArmModel(plant_fmu) as model:
        sc = load(path, model)
    assert sc.stability_t_end == 2.5 and sc.t_end == 1.0
    by_file = api.stability(sc, plant_fmu=plant_fmu, jobs=1, out_dir=tmp_path / "a")
    by_flag = api.stability(sc, plant_fmu=plant_fmu, jobs=1, t_end=2.5)
    assert [e.to_dict() for e in by_file] == [e.to_dict() for e in by_flag]
    assert json.loads((tmp_path / "a" / "stab_middle" / "stability.json").read_text())["t_end_override_s"] == 2.5
    shorter = api.stability(sc, plant_fmu=plant_fmu, jobs=1, t_end=1.5)
    assert [e.to_dict() for e in shorter] != [e.to_dict() for e in by_file]
    for bad, expected in (("{t_end: 2.0005}", "stability.t_end: expected a whole number of steps"),
                          ("{t_end: -1}", "stability.t_end"), ("{}", "stability"), ("{t_end: 2, dt: 1}", "dt")):
        path.write_text(SCENARIO.format(target=MIDDLE, t_end=1.0) + f"stability: {bad}\n")
        rc = cli.main(["stability", str(path), "--out", str(tmp_path / "b"), "--fmu", str(plant_fmu)])
        err = capsys.readouterr().err
        assert rc == 2 and expected in err and str(path) in err and "Traceback" not in err, err
    assert not (tmp_path / "b").exists()


def test_cli_bad_scenario_file(plant_fmu, tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\ncontroller: {k: 10}\n")
    assert cli.main(["stability", str(path), "--out", str(tmp_path), "--fmu", str(plant_fmu)]) == 2
    assert "bad.yaml" in capsys.readouterr().err


# ---------------------------------------------------------------------- the branch the motion stays in
BRANCH_RUNS = [([-0.20, 0.40], ke, 0.0) for ke in (10.0, 15.0, 20.0, 25.0, 30.0)] + [
    ([-0.40, 0.20], ke, 0.0) for ke in (5.0, 15.0, 25.0)] + [([-0.40, 0.20], 10.0, 1.0)]


@pytest.fixture(scope="module")
def long_runs(plant_fmu):
    """Runs long enough (20 s) for one mode to be left in the decay window, with their analyses."""
    out = []
    with ModelExchange(plant_fmu, instance_name="branch") as me:
        for target, ke, zeta in BRANCH_RUNS:
            # every step landing: the decay is measured far below the tolerance (as `stability` does)
            r = simulate(target, TaskSpaceController(k=10.0, ke=ke, zeta=zeta), fmu=plant_fmu, t_end=20.0,
                         outputs=lyapunov.OUTPUTS, run_id=f"{target[0]:g}_ke{ke:g}_zeta{zeta:g}", land=True)
            out.append((r, analysis.analyze(r, me)))
    return out


def test_the_reported_branch_reproduces_the_nonlinear_decay_where_the_motion_keeps_its_sign_pattern(long_runs):
    """The closed loop at rest is one linear system per sign pattern of W^T theta_dot: where the
    decaying motion stays in one cone and one mode is left, that cone's slowest mode is the
    nonlinear decay rate within 1 %, and the reported prediction is that branch."""
    checked = []
    for r, a in long_runs:
        # every run of the set is a stable equilibrium with its self-motion, filtered or not
        assert a.modes.self_motion is not None and a.modes.stable_on_manifold, (r.run_id, a.modes.notes)
        pred = a.prediction()
        if a.branch["kept"] and a.branch["self_consistent"] and a.decay["steady"]:
            assert pred["model"] == "branch", r.run_id
            assert abs(pred["relative_error"]) < 0.01, (r.run_id, pred)
            checked.append(r.run_id)
        # the flag is earned: the branch's pattern is that of the motion in the window, and the
        # velocity part of the branch's slowest mode has it too
        if a.branch["self_consistent"]:
            assert a.branch["slowest_mode_sign_pattern"] in (a.branch["sign_pattern"],
                                                             [-s for s in a.branch["sign_pattern"]])
    # the runs whose motion keeps one cone to the end: all but the two short-range ke = 10 and
    # middle-range ke = 5 (tests below), which oscillate through vm = 0
    assert checked == ["-0.2_ke15_zeta0", "-0.2_ke20_zeta0", "-0.2_ke25_zeta0", "-0.2_ke30_zeta0",
                       "-0.4_ke15_zeta0", "-0.4_ke25_zeta0", "-0.4_ke10_zeta1"]


def test_the_averaged_system_is_what_an_oscillating_slow_mode_follows(long_runs):
    """Middle range, ke = 5: the slowest mode oscillates through vm = 0, the describing-function
    (averaged) system predicts its envelope decay, within 3 %; its branch would be 16 % off."""
    r, a = next(x for x in long_runs if x[0].run_id == "-0.4_ke5_zeta0")
    assert a.modes.slowest_eigenvalue.imag != 0
    assert not a.branch["kept"] and a.branch["patterns_in_window"] > 2
    pred = a.prediction()
    assert pred["model"] == "averaged" and abs(pred["relative_error"]) < 0.03
    # where the motion does keep its pattern, the averaged system is off: short range, ke = 25
    r, a = next(x for x in long_runs if x[0].run_id == "-0.2_ke25_zeta0")
    lin = 1.0 / a.modes.slowest_time_constant_s
    assert abs(a.decay["rate_per_s"] / lin - 1) > 0.1


def test_an_unconverged_run_gets_the_equilibrium_its_trajectory_converges_to(plant_fmu):
    """Middle range, ke = 5, 8 s: still 4 mm from the target and moving. Newton from that state
    lands elsewhere on the self-motion manifold; the continued state is the trajectory's limit,
    the state of the same reach simulated by the python engine for 100 s."""
    c = TaskSpaceController(k=10.0, ke=5.0)
    with ModelExchange(plant_fmu, instance_name="limit") as me:
        r8 = simulate(MIDDLE, c, fmu=plant_fmu, t_end=8.0, outputs=lyapunov.OUTPUTS)
        a = analysis.analyze(r8, me)
        r100 = simulate(MIDDLE, c, fmu=plant_fmu, t_end=100.0)
        limit = linear.find_equilibrium(me, c, np.array(MIDDLE), r100.theta[-1])
        assert np.linalg.norm(r100.omega[-1]) < 1e-7
    assert a.rest["run_end_error_m"] > 3e-3
    np.testing.assert_allclose(a.equilibrium.theta, limit.theta, atol=2e-4)
    newton = np.radians(a.rest["newton_from_run_end_theta_deg"])
    assert np.linalg.norm(newton - limit.theta) > 0.02  # ~1.8 deg: the point the continuation corrects
    assert a.rest["run_end_distance_deg"] > 0.5
    np.testing.assert_allclose(np.degrees(a.equilibrium.theta), [143.6, 56.5, -153.5], atol=0.1)


def test_continuation_on_the_closed_loop_fmu_is_the_python_loop(plant_fmu):
    """Continuing a run to rest in ClosedLoopReach.fmu (l0 fixed, theta0/omega0 the start) ends
    where the plant's Model Exchange under the Python controller does."""
    c = TaskSpaceController(k=10.0, ke=20.0)
    r = simulate(MIDDLE, c, fmu=plant_fmu, t_end=1.0)
    state = np.concatenate([r.theta[-1], r.omega[-1]])
    with ModelExchange(plant_fmu, instance_name="cont") as me, \
            FmuLoopEngine(compiler.ensure_fmu("ClosedLoopReach"), plant_fmu) as eng:
        fixed = me.get_by_name([f"l0[{i}]" for i in range(1, 10)])
        a = linear.continue_to_rest(me, c, np.array(MIDDLE), state)
        b = linear.continue_on_engine(eng, c, np.array(MIDDLE), state, fixed)
    assert a["converged"] and b["converged"] and a["time_s"] == b["time_s"]
    np.testing.assert_allclose(b["state"][:3], a["state"][:3], atol=1e-7)


def test_linearize_takes_any_run_id(plant_fmu):
    """Grid targets have ids like x-0.250_y0.400; python-control refuses '.' in system names."""
    r = simulate((-0.25, 0.40), TaskSpaceController(k=10.0, ke=20.0), fmu=plant_fmu, t_end=4.0,
                 run_id="x-0.250_y0.400_k10_ke20_zeta0")
    sys_ = api.linearize(r, plant_fmu=plant_fmu)
    assert "." not in sys_.name and sys_.nstates == 6


# ---------------------------------------------------------------------- Section 3: Eq. (23), (32)-(38)
@pytest.fixture(scope="module")
def continuous_run(plant_fmu):
    """Middle range, ke = 25, zeta = 0 on the continuous closed loop (the fmu engine), 4 s."""
    with FmuLoopEngine(compiler.ensure_fmu("ClosedLoopReach"), plant_fmu) as eng:
        return eng.run(MIDDLE, TaskSpaceController(k=10.0, ke=25.0), t_end=4.0, outputs=lyapunov.OUTPUTS)


def test_eq23_holds_along_the_run_with_h_as_derived(plant_fmu, continuous_run):
    """Eq. (23) is an identity of the closed loop (Eq. 16): dV/dt = -theta_dot' Dm theta_dot
    - beta k^2 |J' dx|^2 - beta k dx' J Dm theta_dot - beta k h. dV/dt from the run's samples
    (central differences), the rest from the FMU at each state: a wrong h, Dm or V fails it."""
    r = continuous_run
    k, beta = 10.0, 0.08
    V = lyapunov.lyapunov_V(r, beta)
    dV = (V[2:] - V[:-2]) / (2 * r.dt)
    assert not r.saturated[200:].any()
    worst, scale = 0.0, 0.0
    with ModelExchange(plant_fmu, instance_name="eq23") as me:
        for i in range(200, len(r.time) - 1, 97):
            state = np.concatenate([r.theta[i], r.omega[i]])
            pt = feasibility._point(me, state, r.abar[i])
            dx, w, J = pt["x"] - np.array(MIDDLE), r.omega[i], pt["J"]
            Dm = (pt["W"] * pt["damping"]) @ pt["W"].T
            h = feasibility.h_term(pt, w, dx)
            rhs = -w @ Dm @ w - beta * k ** 2 * (J.T @ dx) @ (J.T @ dx) - beta * k * dx @ J @ Dm @ w - beta * k * h
            worst, scale = max(worst, abs(dV[i - 1] - rhs)), max(scale, abs(rhs), abs(beta * k * h))
            assert abs(beta * k * h) > 1e-3 * abs(rhs) or abs(rhs) < 1e-6  # h matters where it is checked
    assert worst < 1e-4 * scale, (worst, scale)


def test_eq38_rate_of_the_feasible_conditions_bounds_the_measured_decay(plant_fmu, continuous_run):
    """Eq. (33)-(35) hold along the run for some beta and gamma > 0; then Eq. (38), V(t) <= V(t0)
    exp(-gamma (t - t0)), holds on the measured V, and gamma is the paper's conservative rate:
    below the measured decay rate of V, and positive."""
    r = continuous_run
    with ModelExchange(plant_fmu, instance_name="eq38") as me:
        f = feasibility.evaluate(me, r)
    assert f["feasible"] and f["gamma_per_s"] > 0.01 and f["zeta0"] > 0
    assert f["min_eigenvalues"]["33"] > 0 and min(f["min_eigenvalues"].values()) > -1e-9
    V = lyapunov.lyapunov_V(r, f["beta"])
    t = r.time
    tail = (t >= f["from_s"]) & (V > 1e-9 * V[0])
    i0 = int(np.flatnonzero(tail)[0])
    assert np.all(V[tail] <= V[i0] * np.exp(-f["gamma_per_s"] * (t[tail] - t[i0])) * (1 + 1e-9))
    measured = feasibility.eq38_rate(r, f["beta"], f["from_s"])["rate_per_s"]
    assert f["gamma_per_s"] < measured


def test_feasibility_from_the_logged_outputs_is_the_fmu_evaluation(plant_fmu, continuous_run):
    """Read from the run's outputs with dp/dt and Jdot along the motion (dT/dtheta = dp/dt - tau,
    Lagrange), the quantities of Eq. (32)-(35) are those the FMU gives at each state (dT/dtheta
    as the gradient of Ekin), and so are zeta0, beta and gamma."""
    with FmuLoopEngine(compiler.ensure_fmu("ClosedLoopReach"), plant_fmu) as eng:
        logged = eng.run(MIDDLE, TaskSpaceController(k=10.0, ke=25.0), t_end=4.0, outputs=feasibility.RUN_OUTPUTS)
    idx = np.arange(150, len(logged.time) - 1, 173)
    with ModelExchange(plant_fmu, instance_name="logged") as me:
        pts = feasibility._run_points(me, logged, idx)
        for n, i in enumerate(idx):
            exact = feasibility._point(me, np.concatenate([logged.theta[i], logged.omega[i]]), logged.abar[i])
            for key in ("dT_dtheta", "Jdot", "J", "H", "momentum"):
                scale = np.abs(exact[key]).max() + 1e-12
                assert np.abs(pts[key][n] - exact[key]).max() < 1e-9 * scale, (key, i)
        a = feasibility.evaluate(me, continuous_run)  # logged no W or tau: the FMU evaluates each state
        b = feasibility.evaluate(me, logged)
    assert a["source"].startswith("the FMU") and b["source"].startswith("the run")
    for key in ("zeta0", "beta_max", "beta", "gamma_per_s"):
        assert b[key] == pytest.approx(a[key], rel=1e-9), (key, a[key], b[key])


# ---------------------------------------------------------------------- monitors
@pytest.mark.parametrize("ke, zeta", [(25.0, 0.0), (5.0, 1.0)])
def test_energy_and_lyapunov_function_decrease(plant_fmu, ke, zeta):
    r = simulate(MIDDLE, TaskSpaceController(k=10.0, ke=ke, zeta=zeta), fmu=plant_fmu, t_end=3.0, outputs=lyapunov.OUTPUTS)
    mon = lyapunov.along_run(r)
    s = mon["summary"]
    # Eq. (18)-(20): E never increases while no input saturates
    assert s["energy_monotone"]["value"] is True
    assert s["energy_monotone"]["intervals_checked"] > 0.5 * len(r.time)
    # E and V of Eq. (19), (29) from the FMU's outputs equal those of the independent numpy model
    # at the run's states, and Eq. (33) holds there with the chosen beta (V is positive definite)
    k, beta = 10.0, s["beta"]
    for i in range(0, len(r.time), 250):
        H, J = ref.inertia_matrix(r.theta[i]), ref.jacobian(r.theta[i])
        dx = ref.end_point(r.theta[i]) - np.array(MIDDLE)
        E = 0.5 * r.omega[i] @ H @ r.omega[i] + 0.5 * k * dx @ dx
        assert mon["E"][i] == pytest.approx(E, rel=1e-9, abs=1e-12)
        assert mon["V"][i] == pytest.approx(E + beta * k * dx @ J @ H @ r.omega[i], rel=1e-9, abs=1e-12)
        assert np.linalg.eigvalsh(np.eye(2) - beta ** 2 * k * J @ H @ J.T)[0] >= 0.75 - 1e-9
    assert s["V_positive"]
    # V differs from E by the cross term of Eq. (29), which vanishes at rest
    assert np.max(np.abs(mon["V"] - mon["E"])) > 1e-3 * mon["E"][0]
    assert mon["V"][0] == pytest.approx(mon["E"][0])
