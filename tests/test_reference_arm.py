"""Self-consistency checks of the pure-numpy reference model (no FMU needed)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))

import reference_arm as ra  # noqa: E402

PRM = ra.DEFAULTS
TH0 = PRM["theta0"]
RNG = np.random.default_rng(20240611)
# a few generic postures (away from the degenerate theta_i = 0 configurations)
POSTURES = [TH0] + [TH0 + RNG.uniform(-0.6, 0.6, 3) for _ in range(4)]
VELOCITIES = [RNG.normal(0.0, 2.0, 3) for _ in range(len(POSTURES))]


def _fd(fun, theta, h=1e-6):
    """Central finite-difference derivative of fun (vector valued) wrt theta: (n, 3)."""
    cols = []
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        cols.append((fun(theta + e) - fun(theta - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def test_initial_end_point():
    assert np.allclose(ra.end_point(TH0, PRM), [0.0, 0.60], atol=1e-4, rtol=0)


def test_rest_lengths_are_initial_lengths():
    assert np.allclose(ra.muscle_lengths(TH0, PRM), PRM["l0"], atol=1e-4, rtol=0)


def test_params_copy_and_override():
    p = ra.params(c0=0.0, l0=np.ones(9))
    assert p["c0"] == 0.0 and np.all(p["l0"] == 1.0)
    assert PRM["c0"] == 0.2 and PRM["l0"][0] == pytest.approx(0.12215, abs=5e-6)
    p["L"][0] = 99.0
    assert PRM["L"][0] == pytest.approx(0.31)
    with pytest.raises(KeyError):
        ra.params(nonsense=1.0)


@pytest.mark.parametrize("theta", POSTURES)
def test_jacobian_matches_finite_differences(theta):
    J = ra.jacobian(theta, PRM)
    assert J.shape == (2, 3)
    assert np.allclose(J, _fd(lambda t: ra.end_point(t, PRM), theta), atol=1e-8, rtol=0)


@pytest.mark.parametrize("theta", POSTURES)
def test_moment_arms_match_finite_differences(theta):
    W = ra.moment_arms(theta, PRM)
    assert W.shape == (3, 9)
    dl = _fd(lambda t: ra.muscle_lengths(t, PRM), theta)  # (9, 3)
    assert np.allclose(W, -dl.T, atol=1e-9, rtol=0)
    # structure: mono-articular muscles act on one joint, bi-articular on two
    nz = (np.abs(W) > 0).T.tolist()  # per muscle: which joints it spans
    assert nz == [[True, False, False], [True, False, False],  # l1, l2 shoulder
                  [False, True, False], [False, True, False],  # l3, l4 elbow
                  [True, True, False], [True, True, False],  # l5, l6 shoulder + elbow
                  [False, False, True], [False, False, True],  # l7, l8 wrist
                  [False, True, True]]  # l9 elbow + wrist
    assert np.linalg.matrix_rank(W) == 3


@pytest.mark.parametrize("theta", POSTURES)
def test_inertia_symmetric_positive_definite(theta):
    H = ra.inertia_matrix(theta, PRM)
    assert np.allclose(H, H.T, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(H) > 0)
    # wrist diagonal term is configuration independent: m3 lg3^2 + Ic3
    assert H[2, 2] == pytest.approx(PRM["m"][2] * PRM["lg"][2] ** 2 + PRM["Ic"][2])


@pytest.mark.parametrize("theta, omega", list(zip(POSTURES, VELOCITIES)))
def test_coriolis_consistent_with_lagrange(theta, omega):
    h = 1e-6
    c = ra.coriolis(theta, omega, PRM)
    # Hdot along omega by finite differences
    Hdot = (ra.inertia_matrix(theta + h * omega, PRM)
            - ra.inertia_matrix(theta - h * omega, PRM)) / (2 * h)
    # (Hdot/2 + S) with S skew: omega^T c = 1/2 omega^T Hdot omega
    assert omega @ c == pytest.approx(0.5 * omega @ Hdot @ omega, rel=1e-7, abs=1e-10)
    # full Lagrange form: c = Hdot omega - 1/2 d/dtheta (omega^T H omega)
    dT = _fd(lambda t: np.atleast_1d(omega @ ra.inertia_matrix(t, PRM) @ omega), theta)[0]
    assert np.allclose(c, Hdot @ omega - 0.5 * dT, rtol=1e-7, atol=1e-9)
    # quadratic in omega
    assert np.allclose(ra.coriolis(theta, 2 * omega, PRM), 4 * c, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("theta, omega", list(zip(POSTURES, VELOCITIES)))
def test_power_balance(theta, omega):
    abar = RNG.uniform(-5.0, 30.0, 9)
    out = ra.outputs(theta, omega, abar, PRM)
    assert out["tau"] @ omega == pytest.approx(out["F"] @ out["vm"], rel=1e-12, abs=1e-14)
    assert np.allclose(out["vm"], out["W"].T @ omega)
    assert np.allclose(out["v"], out["J"] @ omega)
    assert out["Ekin"] == pytest.approx(ra.kinetic_energy(theta, omega, PRM))
    assert set(out) == {"x", "v", "J", "W", "p", "lm", "vm", "F", "tau", "Ekin"}


def test_p_in_unit_interval():
    vm = np.concatenate([np.linspace(-50, 50, 201), [0.0]])
    for v in vm:
        _, p = ra.muscle_force(np.full(9, 10.0), np.full(9, v), PRM)
        assert np.all(p > 0) and np.all(p <= 1)
    _, p = ra.muscle_force(np.full(9, 10.0), np.zeros(9), PRM)
    assert np.all(p == 1.0)


def test_force_law_saturation_and_isometric():
    F, _ = ra.muscle_force(np.array([-3.0, 0.0, 7.0] * 3), np.zeros(9), PRM)
    assert np.allclose(F, [0.0, 0.0, 7.0] * 3)
    # lengthening (vm < 0) resists more than shortening (Mashima)
    Fs, _ = ra.muscle_force(np.full(9, 10.0), np.full(9, 0.05), PRM)
    Fl, _ = ra.muscle_force(np.full(9, 10.0), np.full(9, -0.05), PRM)
    assert np.all(Fl > 10.0) and np.all(Fs < 10.0)


@pytest.mark.parametrize("abar", [0.0, 5.0, 25.0])
def test_force_law_continuity_at_zero_velocity(abar):
    a = np.full(9, abar)
    b = 0.9 * PRM["l0"]
    bound = 2.25 * abar / b + PRM["c0"] + 1.0  # bound on |dF/dvm| near vm = 0
    F0, _ = ra.muscle_force(a, np.zeros(9), PRM)
    assert np.allclose(F0, abar)
    for eps in (1e-6, 1e-9):
        Fp, _ = ra.muscle_force(a, np.full(9, eps), PRM)
        Fm, _ = ra.muscle_force(a, np.full(9, -eps), PRM)
        assert np.all(np.abs(Fp - F0) <= bound * eps)
        assert np.all(np.abs(Fm - F0) <= bound * eps)
    # both one-sided slopes equal -(1.25 abar / b + c0) (docs/model.md)
    eps = 1e-7
    Fp, _ = ra.muscle_force(a, np.full(9, eps), PRM)
    Fm, _ = ra.muscle_force(a, np.full(9, -eps), PRM)
    slope = -(1.25 * abar / b + PRM["c0"])
    assert np.allclose((Fp - F0) / eps, slope, rtol=1e-5)
    assert np.allclose((F0 - Fm) / eps, slope, rtol=1e-5)


def test_free_motion_conserves_kinetic_energy():
    prm = ra.params(c0=0.0)
    y0 = np.concatenate([TH0, [1.5, -2.0, 3.0]])
    zero = np.zeros(9)
    sol = solve_ivp(lambda t, y: ra.rhs(y, zero, prm), (0.0, 2.0), y0,
                    method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
    assert sol.success
    E0 = ra.kinetic_energy(y0[:3], y0[3:], prm)
    E = np.array([ra.kinetic_energy(y[:3], y[3:], prm) for y in sol.y.T])
    assert np.max(np.abs(E - E0)) / E0 < 1e-8
    # the motion is non-trivial (the configuration really changes)
    assert np.linalg.norm(sol.y[:3, -1] - TH0) > 0.5


def test_damped_motion_dissipates():
    """With abar >= 0 and c0 > 0 the muscles only dissipate: dEkin/dt = F.vm <= 0 at abar=0."""
    y0 = np.concatenate([TH0, [1.0, -1.0, 2.0]])
    zero = np.zeros(9)
    sol = solve_ivp(lambda t, y: ra.rhs(y, zero, PRM), (0.0, 1.0), y0,
                    rtol=1e-10, atol=1e-12, t_eval=np.linspace(0, 1, 101))
    E = np.array([ra.kinetic_energy(y[:3], y[3:], PRM) for y in sol.y.T])
    assert np.all(np.diff(E) <= 1e-12)
    assert E[-1] < E[0]


def _mass_centres(theta):
    """Mass-centre positions written directly from the geometry (3, 2)."""
    L, lg = PRM["L"], PRM["lg"]
    phi = np.cumsum(theta)
    e = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    return np.array([lg[0] * e[0],
                     L[0] * e[0] + lg[1] * e[1],
                     L[0] * e[0] + L[1] * e[1] + lg[2] * e[2]])


@pytest.mark.parametrize("theta, omega", list(zip(POSTURES, VELOCITIES)))
def test_inertia_matches_kinetic_energy_of_links(theta, omega):
    h = 1e-6
    vc = (_mass_centres(theta + h * omega) - _mass_centres(theta - h * omega)) / (2 * h)
    phid = np.cumsum(omega)
    T = 0.5 * np.sum(PRM["m"] * np.sum(vc ** 2, axis=1)) + 0.5 * np.sum(PRM["Ic"] * phid ** 2)
    assert ra.kinetic_energy(theta, omega, PRM) == pytest.approx(T, rel=1e-8)
    # end point of the last link agrees with Eq. (5)
    c3 = _mass_centres(theta)[2]
    phi3 = np.sum(theta)
    tip = c3 + (PRM["L"][2] - PRM["lg"][2]) * np.array([np.cos(phi3), np.sin(phi3)])
    assert np.allclose(tip, ra.end_point(theta, PRM), atol=1e-15)
