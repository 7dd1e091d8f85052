"""Single reaches: the stick figures (Figs. 4, 5, 10, 11, 20, 21) and the muscle forces (Figs. 22, 23)."""

from __future__ import annotations

import numpy as np

from .. import paper_figures as pf
from . import data
from .data import PAPER_SCENARIOS, run_id
from .verdicts import (CONVERGED_M, REDUCED_FACTOR, STRAIGHT_FRACTION, WRIST_RANGE_DEG, Claim, verdict)

__all__ = ["draw_stick", "draw_forces", "claims_fig4", "claims_fig5", "claims_fig10", "claims_fig11",
           "claims_fig20", "claims_fig21", "claims_forces", "STICK_TIMES"]

SHORT, MIDDLE, DAMPER = PAPER_SCENARIOS[:3]
STICK_TIMES = (0.0, 0.2, 0.4, 0.7, 1.0, 1.5)


def draw_stick(scenario: str, rid: str, title: str):
    def draw(R, path):
        s = data.series(R, scenario, rid)
        t = s["time"]
        instants = [x for x in STICK_TIMES if x < t[-1]] + [float(t[-1])]
        snaps = []
        for ti in instants:
            i = int(np.argmin(np.abs(t - ti)))
            snaps.append({"time": float(t[i]), **R.geometry(s["theta"][i])})
        pf.stick_figure(path, s["x"], data.entry(R, scenario, rid)["target"], snaps, title)
    return draw


def _reach(R, scenario: str, rid: str) -> float:
    s = data.series(R, scenario, rid)
    return float(np.linalg.norm(np.asarray(data.entry(R, scenario, rid)["target"]) - s["x"][0]))


def _converges(R, scenario, rid, m) -> tuple[bool, str]:
    t_end = data.series(R, scenario, rid)["time"][-1]
    return m["final_error_m"] < CONVERGED_M, f"final error {m['final_error_m'] * 1e3:.2f} mm at t = {t_end:g} s"


def claims_fig4(R) -> list[Claim]:
    rid = run_id("short", 5, 0)
    m5, m25 = data.metrics(R, SHORT, rid), data.metrics(R, SHORT, run_id("short", 25, 0))
    reach = _reach(R, SHORT, rid)
    d5, d25 = m5["max_path_deviation_m"], m25["max_path_deviation_m"]
    conv, text = _converges(R, SHORT, rid, m5)
    return [
        Claim("The end-point trajectory moves along a very winding path ...",
              f"largest perpendicular deviation from the straight line {d5 * 1e3:.1f} mm ({d5 / reach:.0%} of the "
              f"{reach * 1e3:.0f} mm reach; ke = 25: {d25 * 1e3:.1f} mm); overshoot {m5['overshoot_m'] * 1e3:.1f} mm",
              verdict(d5 > STRAIGHT_FRACTION * reach), key="fig4.winding"),
        Claim("... even though it converges to the desired point.", text, verdict(conv), key="fig4.converges"),
    ]


def claims_fig5(R) -> list[Claim]:
    rid = run_id("short", 25, 0)
    m = data.metrics(R, SHORT, rid)
    reach = _reach(R, SHORT, rid)
    d = m["max_path_deviation_m"]
    conv, text = _converges(R, SHORT, rid, m)
    side = "left" if m["path_deviation_m"]["left"] >= m["path_deviation_m"]["right"] else "right"
    return [
        Claim("In contrast to Fig. 4, the end point converges to the desired point smoothly ...",
              f"{m['speed_peaks']} speed peak(s), overshoot {m['overshoot_m'] * 1e3:.1f} mm, {text}",
              verdict(m["speed_peaks"] == 1 and conv), key="fig5.smooth"),
        Claim("... and its trajectory is close to a straight line.",
              f"largest perpendicular deviation {d * 1e3:.1f} mm ({d / reach:.1%} of the reach), mostly on the "
              f"{side} of the line", verdict(d < STRAIGHT_FRACTION * reach), key="fig5.straight"),
    ]


def claims_fig10(R) -> list[Claim]:
    m = data.metrics(R, MIDDLE, run_id("middle", 5, 0))
    short = data.metrics(R, SHORT, run_id("short", 5, 0))
    wrist = m["final_wrist_angle_deg"]
    start = float(np.degrees(data.series(R, MIDDLE, run_id("middle", 5, 0))["theta"][0, 2]))
    return [
        Claim("The trajectory of the end point is not smooth and describes a more winding route than that of the "
              "short-range reaching ...",
              f"deviation {m['max_path_deviation_m'] * 1e3:.1f} mm (short range, ke = 5: "
              f"{short['max_path_deviation_m'] * 1e3:.1f} mm); {m['speed_peaks']} speed peaks",
              verdict(m["max_path_deviation_m"] > short["max_path_deviation_m"] and m["speed_peaks"] > 1),
              key="fig10.winding"),
        Claim("... and the final posture of the arm seems to be impossible for a real human.",
              f"final wrist angle {wrist:.1f} deg (start: {start:.1f} deg)",
              verdict(abs(wrist) > WRIST_RANGE_DEG),
              f"|{wrist:.1f}| deg {'exceeds' if abs(wrist) > WRIST_RANGE_DEG else 'is within'} the "
              f"{WRIST_RANGE_DEG:g} deg a human wrist flexes or extends", key="fig10.posture"),
    ]


def claims_fig11(R) -> list[Claim]:
    rid = run_id("middle", 25, 0)
    m = data.metrics(R, MIDDLE, rid)
    reach = _reach(R, MIDDLE, rid)
    d = m["max_path_deviation_m"]
    conv, text = _converges(R, MIDDLE, rid, m)
    return [
        Claim("The end point converges to the desired point smoothly ...",
              f"{m['speed_peaks']} speed peak(s), overshoot {m['overshoot_m'] * 1e3:.1f} mm, {text}",
              verdict(m["speed_peaks"] == 1 and conv), key="fig11.smooth"),
        Claim("... and its trajectory becomes a quasi-straight line even though ||dx|| <= 0.6 m.",
              f"deviation {d * 1e3:.1f} mm over a {reach * 1e3:.0f} mm reach ({d / reach:.1%})",
              verdict(d < STRAIGHT_FRACTION * reach), key="fig11.straight"),
    ]


def claims_fig20(R) -> list[Claim]:
    rid = run_id("middle", 5, 1)
    md, ms = data.metrics(R, DAMPER, rid), data.metrics(R, DAMPER, run_id("middle", 25, 0))
    wd, ws = md["final_wrist_angle_deg"], ms["final_wrist_angle_deg"]
    conv, text = _converges(R, DAMPER, rid, md)
    return [
        Claim("With the virtual spring-damper (ke = 5, zeta = 1) the end point converges to the desired point "
              "smoothly.",
              f"{md['speed_peaks']} speed peak(s), {text}, overshoot {md['overshoot_m'] * 1e3:.1f} mm",
              verdict(md["speed_peaks"] == 1 and conv), key="fig20.smooth"),
        Claim("The final orientation of the wrist joint with the virtual spring-damper is more natural than "
              "without one (Fig. 21).",
              f"final wrist angle {wd:.1f} deg with the damper, {ws:.1f} deg without",
              verdict(abs(wd) < abs(ws)),
              f"'more natural' read as less bent from a straight wrist: |{wd:.1f}| "
              f"{'<' if abs(wd) < abs(ws) else '>='} |{ws:.1f}| deg", key="fig20.wrist"),
    ]


def claims_fig21(R) -> list[Claim]:
    rid = run_id("middle", 25, 0)
    m = data.metrics(R, DAMPER, rid)
    conv, text = _converges(R, DAMPER, rid, m)
    return [Claim("With only the virtual spring (ke = 25, zeta = 0) the end point converges to the desired point "
                  "smoothly.", f"{m['speed_peaks']} speed peak(s), {text}",
                  verdict(m["speed_peaks"] == 1 and conv), key="fig21.smooth")]


def draw_forces(rid: str, title: str):
    def draw(R, path):
        s = data.series(R, DAMPER, rid)
        runs = [(pf.MUSCLES[m], s["time"], s["F"][:, m]) for m in range(9)]
        pf.curves(path, runs, "muscle force F [N]", title, colors=pf.MUSCLE_COLORS, legend_title="muscle")
    return draw


def claims_forces(R) -> list[Claim]:
    d, s = data.series(R, DAMPER, run_id("middle", 5, 1)), data.series(R, DAMPER, run_id("middle", 25, 0))
    md, ms = data.metrics(R, DAMPER, run_id("middle", 5, 1)), data.metrics(R, DAMPER, run_id("middle", 25, 0))
    same = data.metrics(R, DAMPER, run_id("middle", 25, 1))["max_force_N"]
    ratio = md["max_force_N"] / ms["max_force_N"]
    return [Claim("The output forces with a virtual spring-damper are obviously reduced compared with those "
                  "without one, even though both end points converge smoothly.",
                  f"largest force {md['max_force_N']:.1f} N against {ms['max_force_N']:.1f} N ({ratio:.0%}); mean "
                  f"force {float(d['F'].mean()):.1f} N against {float(s['F'].mean()):.1f} N",
                  verdict(ratio < REDUCED_FACTOR),
                  f"Table 4 pairs the damper with ke = 5 and the spring alone with ke = 25; at the same ke = 25 "
                  f"the damper gives a largest force of {same:.1f} N ({same / ms['max_force_N']:.0%} of "
                  f"{ms['max_force_N']:.1f} N)", key="forces")]
