"""Figs. 24-27: reaches to the ring of targets A..H, with and without the virtual damper (Section 6).

The paper does not give its targets A..H; ours are a ring around the start
(scenarios/all_range.yaml). A statement about the paper's own targets is therefore "not
testable as published" where our ring cannot stand in for them, and the numbers say what our
ring shows.
"""

from __future__ import annotations

import numpy as np

from .. import paper_figures as pf
from . import data
from .data import PAPER_SCENARIOS, run_id
from .verdicts import EXCESSIVE_OVERSHOOT_M, NOT_TESTABLE, Claim, verdict

__all__ = ["RING", "draw_all_paths", "draw_all_speeds", "claims_fig24", "claims_fig25", "claims_fig26",
           "claims_fig27"]

ALL = PAPER_SCENARIOS[3]
RING = "ABCDEFGH"
EXTENSION = "FGH"  # the paper's targets "in the extension direction from the initial position"
DEPENDS = ("ring targets",)


def _ke(zeta: float) -> int:
    return 5 if zeta else 25  # Table 4's pair


def draw_all_paths(zeta: float, title: str):
    def draw(R, path):
        runs = [(t, data.series(R, ALL, run_id(t, _ke(zeta), zeta))["x"]) for t in RING]
        targets = {t: data.entry(R, ALL, run_id(t, _ke(zeta), zeta))["target"] for t in RING}
        pf.paths(path, runs, runs[0][1][0], targets, title)
    return draw


def draw_all_speeds(zeta: float, title: str):
    def draw(R, path):
        runs = []
        for t in RING:
            s = data.series(R, ALL, run_id(t, _ke(zeta), zeta))
            runs.append((t, s["time"], np.linalg.norm(s["v"], axis=1)))
        pf.curves(path, runs, "end-point speed |v| [m/s]", title)
    return draw


def _ring(R, zeta: float) -> dict[str, dict]:
    return {t: data.metrics(R, ALL, run_id(t, _ke(zeta), zeta)) for t in RING}


def _settle(m) -> float | None:
    ts = m["settling_time_s"]
    return None if ts["x"] is None or ts["y"] is None else max(ts["x"], ts["y"])


def _mm(v) -> str:
    return f"{v * 1e3:.1f}"


def _targets_mm(ms: dict, targets, metric: str) -> str:
    return ", ".join(f"{t} {_mm(ms[t][metric])} mm" for t in targets)


def claims_fig24(R) -> list[Claim]:
    d, s = _ring(R, 1), _ring(R, 0)
    t_end = float(data.series(R, ALL, run_id("A", 25, 0))["time"][-1])
    over = ", ".join(f"{t}: {_mm(s[t]['overshoot_m'])} -> {_mm(d[t]['overshoot_m'])}" for t in RING)
    excessive = [t for t in EXTENSION if s[t]["overshoot_m"] > EXCESSIVE_OVERSHOOT_M]
    nothing = [t for t in EXTENSION if t not in excessive]
    reduced = [t for t in excessive if d[t]["overshoot_m"] < s[t]["overshoot_m"]]
    if excessive:
        first = Claim("This excessive overshoot (of F, G, H without the damper) can be reduced by introducing a "
                      "virtual damper.",
                      f"overshoot without -> with the damper [mm]: {over}",
                      verdict(len(reduced) == len(excessive)),
                      "; ".join(p for p in (
                          f"reduced at {', '.join(reduced)}" if reduced else "",
                          f"not reduced at {', '.join(t for t in excessive if t not in reduced)}"
                          if len(reduced) < len(excessive) else "",
                          f"{', '.join(nothing)} had no excessive overshoot (> {EXCESSIVE_OVERSHOOT_M * 1e3:g} mm) "
                          f"to reduce" if nothing else "") if p), key="fig24.reduced", depends=DEPENDS)
    else:
        first = Claim("This excessive overshoot (of F, G, H without the damper) can be reduced by introducing a "
                      "virtual damper.", f"overshoot without -> with the damper [mm]: {over}", NOT_TESTABLE,
                      f"none of our F, G, H overshoots by more than {EXCESSIVE_OVERSHOOT_M * 1e3:g} mm without the "
                      f"damper: there is no excessive overshoot to reduce", key="fig24.reduced", depends=DEPENDS)
    new = [t for t in RING if d[t]["overshoot_m"] > EXCESSIVE_OVERSHOOT_M >= s[t]["overshoot_m"]]
    worst_d = max(RING, key=lambda t: d[t]["overshoot_m"])
    worst_s = max(RING, key=lambda t: s[t]["overshoot_m"])
    settled_d = [_settle(m) for m in d.values()]
    unsettled_s = [t for t in RING if _settle(s[t]) is None]
    return [
        first,
        Claim("... and the damper brings no excessive overshoot of its own (over every target of the ring).",
              f"largest overshoot with the damper {_mm(d[worst_d]['overshoot_m'])} mm ({worst_d}), without "
              f"{_mm(s[worst_s]['overshoot_m'])} mm ({worst_s})",
              verdict(not new),
              "" if not new else f"with the damper {_targets_mm(d, new, 'overshoot_m')} overshoot by more than "
                                 f"{EXCESSIVE_OVERSHOOT_M * 1e3:g} mm where the spring alone does not",
              key="fig24.no_new", depends=DEPENDS),
        Claim("Conclusion: with the damper the heterogeneity of convergence depending on the desired position is "
              "reduced.",
              (f"settling (later of x and y) with the damper: {sum(v is not None for v in settled_d)} of 8 within "
               f"{t_end:g} s" + (f", the latest {max(v for v in settled_d if v is not None):.2f} s" if any(
                   v is not None for v in settled_d) else "")
               + f"; without: {8 - len(unsettled_s)} of 8, {', '.join(unsettled_s) or 'none'} not settled"),
              verdict(all(v is not None for v in settled_d) and len(unsettled_s) > 0), key="fig24.heterogeneity",
              depends=DEPENDS),
    ]


def claims_fig25(R) -> list[Claim]:
    s = _ring(R, 0)
    shoulder = {t: float(np.linalg.norm(data.entry(R, ALL, run_id(t, 25, 0))["target"])) for t in EXTENSION}
    excessive = [t for t in RING if s[t]["overshoot_m"] > EXCESSIVE_OVERSHOOT_M]
    return [Claim("When the desired position is in the extension direction from the initial position (especially F, "
                  "G, H) there is excessive overshoot, which depends on the configuration of the muscles.",
                  f"our ring, overshoot: {_targets_mm(s, RING, 'overshoot_m')}; error left at t_end: "
                  f"{_targets_mm(s, EXTENSION, 'final_error_m')}",
                  NOT_TESTABLE,
                  f"the paper does not give its targets; on our ring (F, G, H at "
                  f"{', '.join(f'{shoulder[t]:.2f}' for t in EXTENSION)} m from the shoulder) the targets with an "
                  f"overshoot above {EXCESSIVE_OVERSHOOT_M * 1e3:g} mm are {', '.join(excessive) or 'none'}",
                  key="fig25", depends=DEPENDS)]


def claims_fig26(R) -> list[Claim]:
    d, s = _ring(R, 1), _ring(R, 0)
    pk = lambda ms: ", ".join(f"{t}: {ms[t]['speed_peaks']}" for t in RING)  # noqa: E731
    total_d, total_s = sum(m["speed_peaks"] for m in d.values()), sum(m["speed_peaks"] for m in s.values())
    more = [t for t in RING if d[t]["speed_peaks"] > s[t]["speed_peaks"]]
    fgh = all(d[t]["speed_peaks"] < s[t]["speed_peaks"] for t in EXTENSION)
    return [
        Claim("The velocity profiles become more smooth when a virtual spring-damper is used.",
              f"speed peaks with the damper {pk(d)} (total {total_d}); without {pk(s)} (total {total_s})",
              verdict(total_d < total_s),
              f"in total; {', '.join(more)} gain peaks with the damper" if more else "", key="fig26.total",
              depends=DEPENDS),
        Claim("In particular for F, G, H the oscillation is decreased.",
              "speed peaks F, G, H: " + ", ".join(str(s[t]["speed_peaks"]) for t in EXTENSION) + " without -> "
              + ", ".join(str(d[t]["speed_peaks"]) for t in EXTENSION) + " with the damper",
              verdict(fgh), key="fig26.fgh", depends=DEPENDS),
    ]


def claims_fig27(R) -> list[Claim]:
    s = _ring(R, 0)
    return [Claim("Without the damper the velocities of F, G, H oscillate (the oscillation Fig. 26 removes).",
                  "speed peaks F, G, H: " + ", ".join(str(s[t]["speed_peaks"]) for t in EXTENSION) + "; A..E: "
                  + ", ".join(str(s[t]["speed_peaks"]) for t in "ABCDE"),
                  verdict(all(s[t]["speed_peaks"] > 1 for t in EXTENSION)), key="fig27", depends=DEPENDS)]
