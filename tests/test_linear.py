"""Linearisation of the arm FMU and of the closed reaching loop (reacharm.analysis.linear).

The plant's A, B, C, D come from the FMU's directional derivatives; here they are checked
against finite differences of the FMU's own derivatives and outputs, and against the
damping that the muscle law of Eq. (12)-(13) predicts at rest. The closed-loop eigenvalues
are checked against an independent computation: finite differences of the plain-numpy
closed loop (tests/reference_arm.py + bench/scipy_closed_loop.py).
"""

from __future__ import annotations

import sys
from pathlib import Path

import control
import numpy as np
import pytest

import reference_arm as ref
from reacharm import simulate
from reacharm.analysis import linear, modes
from reacharm.controllers import TaskSpaceController
from reacharm.engines.modelexchange import ModelExchange

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import scipy_closed_loop as bench  # noqa: E402

MIDDLE = np.array([-0.40, 0.20])


@pytest.fixture(scope="module")
def me(plant_fmu):
    with ModelExchange(plant_fmu) as model:
        yield model


@pytest.fixture(scope="module")
def reach25(plant_fmu, me):
    """Middle-range reach with k = 10, ke = 25 (Fig. 11), 4 s, and its refined equilibrium."""
    c = TaskSpaceController(k=10.0, ke=25.0, zeta=0.0)
    result = simulate(MIDDLE, c, fmu=plant_fmu, t_end=4.0, dt=1e-3)
    eq = linear.find_equilibrium(me, c, MIDDLE, result.theta[-1], label="ke25")
    return c, result, eq


def fd_plant(me, state, abar, outputs, h_x=1e-6, h_u=1e-3):
    """Central differences of the FMU's derivatives and outputs: A, B, C, D."""
    def f(s, u):
        dx = me.derivatives(s, u)
        y = me.outputs(s, u, outputs)
        return np.concatenate([dx, [y[n] for n in outputs]])

    nx = len(state)
    cols = []
    for j in range(nx):
        e = np.zeros(nx)
        e[j] = h_x
        cols.append((f(state + e, abar) - f(state - e, abar)) / (2 * h_x))
    for j in range(len(abar)):
        e = np.zeros(len(abar))
        e[j] = h_u
        cols.append((f(state, abar + e) - f(state, abar - e)) / (2 * h_u))
    M = np.column_stack(cols)
    return M[:nx, :nx], M[:nx, nx:], M[nx:, :nx], M[nx:, nx:]


def assert_close(a, b, rel, what):
    scale = max(np.max(np.abs(b)), 1e-12)
    err = np.max(np.abs(a - b))
    assert err <= rel * scale, f"{what}: max deviation {err:.3g} > {rel:g} x {scale:.3g}"


def test_plant_jacobians_match_finite_differences_while_moving(me):
    theta = np.asarray(ref.DEFAULTS["theta0"]) + np.array([0.2, -0.3, 0.25])
    omega = np.array([0.7, -0.4, 1.1])
    state = np.concatenate([theta, omega])
    vm = ref.moment_arms(theta).T @ omega
    assert np.min(np.abs(vm)) > 1e-3  # every muscle away from the kink at vm = 0
    abar = np.linspace(5.0, 30.0, 9)
    sys_ = linear.linearize_plant(me, state, abar)
    assert sys_.state_labels == list(linear.STATES)
    assert sys_.input_labels == list(linear.INPUTS)
    assert sys_.output_labels == list(linear.CONTROLLER_OUTPUTS)
    A, B, C, D = fd_plant(me, state, abar, linear.CONTROLLER_OUTPUTS)
    assert_close(sys_.A, A, 1e-6, "A")
    assert_close(sys_.B, B, 1e-6, "B")
    assert_close(sys_.C, C, 1e-6, "C")
    assert np.max(np.abs(sys_.D)) == 0.0 and np.max(np.abs(D)) < 1e-9  # x, v, J, W, p ignore abar


def test_plant_at_rest_averages_the_one_sided_derivatives(me):
    """At omega = 0 the averaged Jacobian equals central differences across the kink,
    and its damping block is the one-sided slope 1.25 abar/b + c0 of docs/model.md."""
    theta = np.asarray(ref.DEFAULTS["theta0"]) + np.array([-0.1, 0.15, 0.1])
    state = np.concatenate([theta, np.zeros(3)])
    abar = np.linspace(4.0, 28.0, 9)
    avg = linear.linearize_plant(me, state, abar)
    A, B, C, D = fd_plant(me, state, abar, linear.CONTROLLER_OUTPUTS)
    assert_close(avg.A, A, 1e-6, "A at rest")
    assert_close(avg.B, B, 1e-6, "B at rest")
    assert_close(avg.C, C, 1e-6, "C at rest")
    # both one-sided Jacobians of the plant agree for A and B (equal slopes on both sides)
    d = np.array([0.3, -0.8, 0.5])
    plus = linear.linearize_plant(me, state, abar, rest="one-sided", direction=d)
    minus = linear.linearize_plant(me, state, abar, rest="one-sided", direction=-d)
    assert_close(plus.A, minus.A, 1e-5, "A, one side against the other")
    assert_close(plus.B, minus.B, 1e-5, "B, one side against the other")
    # p = b/(b + |vm|): slopes -+1/b on the two sides, average 0
    ip = [linear.CONTROLLER_OUTPUTS.index(f"p[{i}]") for i in range(1, 10)]
    assert np.max(np.abs(plus.C[ip] + minus.C[ip])) < 1e-6
    assert np.max(np.abs(avg.C[ip])) < 1e-6
    # independent physics: d(omega_dot)/d(omega) = -H^-1 W diag(1.25 abar/b + c0) W^T
    H, W = ref.inertia_matrix(theta), ref.moment_arms(theta)
    b = 0.9 * np.asarray(ref.DEFAULTS["l0"])
    expected = -np.linalg.solve(H, (W * (1.25 * abar / b + ref.DEFAULTS["c0"])) @ W.T)
    assert_close(avg.A[3:, 3:], expected, 1e-6, "damping block at rest")
    assert_close(avg.B[3:], np.linalg.solve(H, W), 1e-6, "B at rest = H^-1 W")


def test_equilibrium_is_on_target_and_on_a_curve_of_equilibria(me, reach25):
    c, result, eq = reach25
    assert eq.error_m < 1e-9
    assert eq.residual < 1e-9
    assert eq.shift_rad < 0.05  # refined, not relocated
    assert not eq.saturated.any()
    # the equilibria form a curve along null(J): a step along it stays an equilibrium
    # to second order, a step across it does not
    J = ref.jacobian(eq.theta)
    n = np.linalg.svd(J)[2][-1]
    across = np.linalg.svd(J)[2][0]

    def accel(theta):
        s = np.concatenate([theta, np.zeros(3)])
        _, _, abar = linear.operating_point(me, c, MIDDLE, s)
        return np.linalg.norm(me.derivatives(s, abar)[3:])

    eps = 1e-3
    assert accel(eq.theta + eps * n) < 1e-3 * accel(eq.theta + eps * across)


@pytest.mark.parametrize("zeta", [0.0, 1.0])
def test_closed_loop_matches_numpy_reference(me, reach25, zeta):
    """At rest v = J omega = 0, so the damper of Eq. (43) leaves the equilibrium where it is but
    enters A through the velocity columns: zeta = 1 checks the controller's gain on v, which
    zeta = 0 multiplies by zero."""
    c, _, eq = reach25
    c = TaskSpaceController(k=c.k, ke=c.ke, zeta=zeta)
    cl = linear.linearize_closed_loop(me, c, MIDDLE, eq.state)
    assert cl.state_labels == list(linear.STATES)
    assert cl.input_labels == list(linear.TARGET_INPUTS) and cl.output_labels == ["x[1]", "x[2]"]
    # interconnect gives A + B K C
    assert_close(cl.A, linear.closed_loop_matrix(me, c, MIDDLE, eq.state, rest="average"), 1e-12,
                 "interconnect against A + B K C")

    # independent: central differences of the numpy closed loop; at omega = 0 a central
    # difference averages the two sides of the kink, as the FMU-side linearisation does
    def f(s):
        return ref.rhs(s, bench.controller(s[:3], s[3:], MIDDLE, k=c.k, ke=c.ke, zeta=c.zeta))

    s0 = eq.state
    h = 1e-7
    A_ref = np.column_stack([(f(s0 + h * e) - f(s0 - h * e)) / (2 * h) for e in np.eye(6)])
    lam = np.sort_complex(np.linalg.eigvals(cl.A))
    lam_ref = np.sort_complex(np.linalg.eigvals(A_ref))
    assert np.allclose(lam, lam_ref, rtol=1e-4, atol=1e-5), f"{lam} vs {lam_ref}"
    # every mode but the self-motion one decays
    assert np.all(np.real(lam[np.abs(lam) > 1e-6]) < 0)
    assert np.sum(np.abs(lam) < 1e-6) == 1


def test_self_motion_mode_lies_along_null_J(me, reach25):
    c, _, eq = reach25
    cl = linear.linearize_closed_loop(me, c, MIDDLE, eq.state)
    J = linear.split_outputs(linear.operating_point(me, c, MIDDLE, eq.state)[0])[2]
    m = modes.modes(cl, J)
    assert m.self_motion is not None, m.notes
    assert abs(m.self_motion_eigenvalue) < 1e-6
    assert m.self_motion_angle_deg < 1e-3
    v = m.eigenvectors[:, m.self_motion]
    assert np.linalg.norm(v[3:]) < 1e-6 * np.linalg.norm(v[:3])  # a rest direction: omega = 0
    n_ref = np.linalg.svd(ref.jacobian(eq.theta))[2][-1]  # null(J) of the independent model
    u = np.real(v[:3] * np.conj(v[np.argmax(np.abs(v[:3]))]))
    assert abs(u @ n_ref) / np.linalg.norm(u) > 1 - 1e-9
    assert m.stable_on_manifold
    assert all(lam.real < 0 for i, lam in enumerate(m.eigenvalues) if i != m.self_motion)
    assert list(np.real(m.eigenvalues)) == sorted(np.real(m.eigenvalues))
    # 1/|Re| of the slowest other mode
    assert m.slowest_time_constant_s == pytest.approx(-1.0 / m.slowest_eigenvalue.real)


def _rest_loop(stiffness, damping):
    """theta_dot = omega, omega_dot = -K theta - D omega: a linear closed loop with named states."""
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.asarray(stiffness), -np.asarray(damping)]])
    return control.ss(A, np.zeros((6, 2)), np.zeros((2, 6)), 0, states=list(linear.STATES))


def test_a_zero_mode_off_null_J_is_not_taken_for_the_self_motion():
    """A zero eigenvalue is the self-motion only when its eigenvector's theta part lies along
    null(J); one across it is a posture the controller does not hold: neither self-motion nor stable."""
    J = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # null(J) = e3
    D = np.diag([3.0, 4.0, 5.0])
    along = modes.modes(_rest_loop(np.diag([2.0, 3.0, 0.0]), D), J)  # no stiffness along e3
    assert along.self_motion is not None and along.self_motion_angle_deg < 1e-9
    assert along.stable_on_manifold
    across = modes.modes(_rest_loop(np.diag([0.0, 3.0, 2.0]), D), J)  # no stiffness along e1
    assert abs(across.eigenvalues[across.candidate]) < 1e-12
    assert across.candidate_angle_deg == pytest.approx(90.0)
    assert across.self_motion is None and not across.stable_on_manifold
    assert "90.00 deg from null(J)" in across.notes[0]


class AntiSpring:
    """Eq. (14) with the spring reversed, K = -k I: it pushes the end point off the target."""

    def __init__(self, base: TaskSpaceController):
        self.base = base

    def unsaturated(self, x, v, J, W, p, target):
        return self.base.unsaturated(2 * np.asarray(target) - x, -v, J, W, p, target)


def test_reversed_spring_is_reported_unstable(me, reach25):
    c, _, eq = reach25
    anti = AntiSpring(c)  # same equilibrium (dx = 0), opposite stiffness
    cl = linear.linearize_closed_loop(me, anti, MIDDLE, eq.state)
    J = linear.split_outputs(linear.operating_point(me, anti, MIDDLE, eq.state)[0])[2]
    m = modes.modes(cl, J)
    assert not m.stable_on_manifold
    assert max(lam.real for lam in m.eigenvalues) > 0.5
    assert m.self_motion is not None  # the self-motion is still there: x does not see it


def test_controller_gain_is_zero_for_saturated_inputs(me, reach25):
    c, _, eq = reach25
    # the start of the reach: the spring term (|dx| = 0.57 m) drives some inputs negative
    s = np.concatenate([ref.DEFAULTS["theta0"], np.zeros(3)])
    y, a, _ = linear.operating_point(me, c, MIDDLE, s)
    assert (a < 0).any() and (a > 0).any()
    K = linear.linearize_controller(c, y, MIDDLE)
    assert K.nstates == 0
    assert np.all(K.D[a < 0] == 0.0)
    assert np.all(np.abs(K.D[a > 0]).max(axis=1) > 0)


def test_newton_refuses_a_run_that_has_not_come_to_rest(plant_fmu, me):
    c = TaskSpaceController(k=10.0, ke=25.0)
    result = simulate(MIDDLE, c, fmu=plant_fmu, t_end=0.3)  # mid-reach
    with pytest.raises(linear.EquilibriumError, match="run 'early'.*had not come to rest"):
        linear.find_equilibrium(me, c, MIDDLE, result.theta[-1], label="run 'early'")


def test_nonlinear_decay_recovers_a_known_rate():
    t = np.arange(0.0, 8.0, 1e-3)
    target = np.array([0.1, 0.2])
    # a real mode: |x - xd| = 0.02 exp(-0.7 t)
    x = target + 0.02 * np.exp(-0.7 * t)[:, None] * np.array([0.6, 0.8])
    d = modes.nonlinear_decay(t, x, target)
    assert d["rate_per_s"] == pytest.approx(0.7, rel=1e-6)
    assert d["method"] == "all samples" and d["r2"] > 0.999
    # a lightly damped oscillation in one coordinate: fitted through the envelope
    t = np.arange(0.0, 12.0, 1e-3)
    x = target + np.column_stack([0.02 * np.exp(-0.3 * t) * np.cos(2.3 * t), 0.0 * t])
    d = modes.nonlinear_decay(t, x, target)
    assert d["method"].startswith("envelope")
    assert d["rate_per_s"] == pytest.approx(0.3, rel=0.02)
    # the window ends where the error reaches the noise floor
    x = target + 1e-3 * np.exp(-3.0 * t)[:, None] * np.array([1.0, 0.0])
    d = modes.nonlinear_decay(t, x, target, floor=1e-8)
    assert d["window_s"][1] < 4.0
    assert d["rate_per_s"] == pytest.approx(3.0, rel=1e-6)
