"""The dynamic damping ellipsoid of Section 5 (reacharm.analysis.ellipsoid).

D = (J^T)^+ W P (A C + C0) W^T J^+ (Eq. 41, sign as in docs/model.md) computed from the FMU's
outputs along a run, checked against the independent numpy model, for symmetry and
positive definiteness, and against the paper's description of Figs. 17-18.
"""

from __future__ import annotations

import csv
import gzip

import numpy as np
import pytest

import reference_arm as ref
from reacharm.analysis import ellipsoid
from reacharm.outputs import figures, results
from reacharm.controllers import TaskSpaceController
from reacharm.engines.cosim import CosimEngine

MIDDLE = np.array([-0.40, 0.20])


@pytest.fixture(scope="module")
def runs(plant_fmu):
    """Middle-range reaches with ke = 25 (Fig. 17) and ke = 5 (Fig. 18), and their ellipsoids."""
    out = {}
    with CosimEngine(plant_fmu) as plant:
        for ke in (25.0, 5.0):
            r = plant.run(MIDDLE, TaskSpaceController(k=10.0, ke=ke), t_end=3.0, dt=1e-3, run_id=f"ke{ke:g}",
                          outputs=ellipsoid.OUTPUTS)
            out[ke] = (r, ellipsoid.along_run(r, stride=5))
    return out


def reference_D(theta, omega, abar, prm=ref.DEFAULTS):
    """Eq. (41) with the reference model's J, W, p, vm: the damping of Eq. (39) seen at the hand."""
    J, W = ref.jacobian(theta, prm), ref.moment_arms(theta, prm)
    vm = W.T @ omega
    b = 0.9 * np.asarray(prm["l0"])
    p = b / (b + np.abs(vm))
    c = np.where(vm >= 0, 0.25 / b, 2.25 / b)
    B = W @ np.diag(p * (np.maximum(abar, 0) * c + prm["c0"])) @ W.T
    Jp = np.linalg.pinv(J)
    return np.linalg.pinv(J.T) @ B @ Jp


def test_damping_matrix_matches_the_reference_model_along_a_run(runs):
    r, ell = runs[25.0]
    for k in range(0, len(ell["time"]), 37):
        i = int(round(ell["time"][k] / r.dt))
        D_ref = reference_D(r.theta[i], r.omega[i], r.abar[i])
        assert np.allclose(ell["D"][k], D_ref, rtol=1e-8, atol=1e-10), f"t = {ell['time'][k]:.3f} s"


def test_damping_matrix_is_symmetric_positive_definite(runs):
    for ke, (_, ell) in runs.items():
        D = ell["D"]
        assert np.allclose(D, np.transpose(D, (0, 2, 1)), rtol=0, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(D)[:, 0] > 0), f"ke = {ke}: D not positive definite"
        assert np.all(ell["minor"] > 0) and np.all(ell["major"] >= ell["minor"])
    # and at random postures, velocities and inputs (some clamped at 0), from the FMU's D
    from reacharm.engines.modelexchange import ModelExchange

    rng = np.random.default_rng(4)
    with ModelExchange(runs[25.0][0].fmu) as me:
        names = ["D[1,1]", "D[1,2]", "D[2,1]", "D[2,2]"]
        for _ in range(20):
            theta = np.asarray(ref.DEFAULTS["theta0"]) + rng.uniform(-0.5, 0.5, 3)
            omega = rng.uniform(-2, 2, 3)
            abar = rng.uniform(-10, 40, 9)
            D = np.array(list(me.outputs(np.r_[theta, omega], abar, names).values())).reshape(2, 2)
            assert np.allclose(D, D.T) and np.linalg.eigvalsh(D)[0] > 0
            assert np.allclose(D, reference_D(theta, omega, abar), rtol=1e-9, atol=1e-12)


def test_ellipse_axes_of_a_known_matrix():
    a, b, phi = 7.0, 2.0, np.radians(35.0)
    R = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    major, minor, angle = ellipsoid.ellipse_axes(R @ np.diag([a, b]) @ R.T)
    assert (major, minor) == pytest.approx((a, b))
    assert angle == pytest.approx(phi)
    # the ellipse of Eq. (42) is {D u: |u| <= 1}: the damping force for a unit velocity
    # along the major axis has length `major`
    assert np.linalg.norm(R @ np.diag([a, b]) @ R.T @ np.array([np.cos(phi), np.sin(phi)])) == pytest.approx(a)


def test_figs_17_18_shape_over_the_reach(runs):
    """ke = 25: during the fast part of the reach the long axis points at the shoulder and
    the ellipse is smaller than once the arm has stopped; ke = 5 gives smaller ellipses."""
    _, e25 = runs[25.0]
    fast = e25["speed"] >= 0.8 * e25["speed"].max()
    assert fast.sum() > 10
    assert np.all(e25["angle_to_shoulder_deg"][fast] < 20.0)
    assert np.max(e25["major"][fast]) < 0.7 * e25["major"][-1]
    s = ellipsoid.summary(e25)
    assert s["major_Ns_per_m"]["at_peak_speed"] < s["major_Ns_per_m"]["end"]
    _, e5 = runs[5.0]
    assert np.max(e5["major"]) < 0.5 * np.max(e25["major"])


def test_csv_and_demo_plot(runs, tmp_path):
    _, ell = runs[25.0]
    path = results.write_ellipsoid_csv(tmp_path / "ke25.csv.gz", ell)
    with gzip.open(path, "rt") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == results.ELLIPSOID_COLUMNS
    assert len(rows) == len(ell["time"]) + 1
    assert float(rows[-1][6]) == pytest.approx(ell["major"][-1], rel=1e-5)  # 6 significant digits
    back = results.load_run(path)  # D is stored once per pair and read back whole, symmetric
    assert back["D"].shape == (len(ell["time"]), 2, 2)
    np.testing.assert_allclose(back["D"], ell["D"], rtol=1e-5, atol=1e-9)
    np.testing.assert_array_equal(back["D"][:, 0, 1], back["D"][:, 1, 0])
    npz = tmp_path / f"ke25{results.ELLIPSOID_SUFFIX}"  # the default format: the same columns, float32
    npz.write_bytes(results.render_ellipsoid(ell))
    again = results.load_run(npz)
    assert set(back) <= set(again) and again["D"].shape == back["D"].shape
    for key in back:
        np.testing.assert_allclose(again[key], back[key], rtol=1e-5, atol=1e-9, err_msg=key)
    np.testing.assert_allclose(again["D"], ell["D"], rtol=2 ** -24, atol=1e-30)  # float32 of the values
    png = figures.plot_ellipsoids({f"ke={ke:g}": e for ke, (_, e) in runs.items()}, tmp_path / "demo.png",
                                    targets={f"ke={ke:g}": MIDDLE for ke in runs}, title="middle range")
    assert png.stat().st_size > 10_000
