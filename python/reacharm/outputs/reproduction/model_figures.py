"""Figures of the model itself: the muscle model (Figs. 2, 3) and the schematics (Figs. 16, 19)."""

from __future__ import annotations

import numpy as np

from .. import paper_figures as pf
from . import data
from .data import PAPER_SCENARIOS, run_id
from .verdicts import NOT_COMPARABLE, Claim, verdict

__all__ = ["draw_fig2", "claims_fig2", "draw_fig3", "claims_fig3", "draw_fig19", "claims_illustration"]

DAMPER = PAPER_SCENARIOS[2]


def _fig2_data(R):
    from ...analysis import muscle

    b = muscle.rate_constant(R.me)
    vm = np.linspace(-b, b, 81)
    fv = muscle.force_velocity(R.me, [5.0, 10.0, 20.0, 40.0], vm)
    return b, vm, fv


def draw_fig2(R, path):
    b, vm, fv = _fig2_data(R)
    pf.force_velocity(path, fv["vm"], fv["abar"], fv["F"], b,
                      "Fig. 2 (ours): force-velocity curve of Eq. (12), muscle 1, from the FMU")


def claims_fig2(R) -> list[Claim]:
    from ...analysis import muscle

    b, vm, fv = _fig2_data(R)
    F = fv["F"]
    decreasing = bool(np.all(np.diff(F, axis=1) < 0))
    half = muscle.force_velocity(R.me, [20.0], [-0.5 * b, 0.0, 0.5 * b])["F"][0]
    p = fv["p"]
    return [
        Claim("The contractile force reduces gradually as the contractile (shortening) velocity increases, "
              "and vice versa.",
              f"abar = 20 N: F = {half[0]:.1f} / {half[1]:.1f} / {half[2]:.1f} N at v_m = -b/2, 0, +b/2; "
              f"F strictly decreasing in v_m for abar = 5, 10, 20, 40 N: {'yes' if decreasing else 'no'}",
              verdict(decreasing), "evaluated on the FMU's output F over -b <= v_m <= b"),
        Claim("A skeletal muscle exerts more tensile force in the lengthening phase than in the shortening phase "
              "(Mashima et al. 1972).",
              f"F(-b/2) / F(+b/2) = {half[0] / half[2]:.2f} at abar = 20 N",
              verdict(half[0] > half[2])),
        Claim("0 < p <= 1 as long as the contractile velocity is bounded.",
              f"p from {p.min():.3f} (|v_m| = b) to {p.max():.3f} (v_m = 0)",
              verdict(bool(p.min() > 0 and p.max() <= 1 + 1e-12))),
    ]


def _fig3_data(R):
    from ...analysis import muscle

    return muscle.saturation(R.me, np.linspace(-20.0, 20.0, 81))


def draw_fig3(R, path):
    s = _fig3_data(R)
    pf.saturation(path, s["abar"], s["F"], "Fig. 3 (ours): saturation of the input, muscle 1, from the FMU")


def claims_fig3(R) -> list[Claim]:
    s = _fig3_data(R)
    dev = float(np.max(np.abs(s["F"] - np.maximum(s["abar"], 0.0))))
    neg = s["abar"] < 0
    c0_only = bool(np.allclose(s["damping"][neg], s["damping"][neg][0]))
    return [Claim("The control signal abar is a saturated function that keeps a semi-positive value, so that "
                  "A(abar) is positive semi-definite.",
                  f"muscle force at rest against max(0, abar) for -20 <= abar <= 20 N: largest difference "
                  f"{dev:.1e} N; damping for abar < 0: {s['damping'][neg][0]:.3f} N s/m (c0 alone: "
                  f"{'yes' if c0_only else 'no'})",
                  verdict(dev < 1e-9 and c0_only))]


def claims_illustration(what: str):
    def claims(R) -> list[Claim]:
        return [Claim(f"An illustration of {what}; no measurable statement.", "-", NOT_COMPARABLE,
                      "a schematic: ours is drawn from one of our runs for orientation only")]
    return claims


def draw_fig19(R, path):
    rid = run_id("middle", 5, 1)
    s = data.series(R, DAMPER, rid)
    pf.spring_damper(path, R.geometry(s["theta"][0])["joints"], data.entry(R, DAMPER, rid)["target"],
                     "Fig. 19 (ours): virtual spring-damper")
