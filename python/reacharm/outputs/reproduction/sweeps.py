"""Figs. 6-9 and 12-15: the ke sweeps of Section 4 (paths, speed, x and y transients).

Each claim is a function of the sweep's run metrics (``holds``), so that the same test of
the paper's statement runs on the default results, on every sample of a study and on the
calibrated results; the numbers and the reason are built from the metrics on the page.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .. import paper_figures as pf
from . import data
from .data import PAPER_SCENARIOS, run_id
from .verdicts import (KES, TIME_RTOL, Claim, Missing, about, fastest, fmt, listing, monotone_decreasing,
                       verdict)

__all__ = ["sweep_of", "draw_paths", "draw_curves", "claims_fig6", "claims_fig7", "claims_settling",
           "claims_fig12", "claims_fig13"]

SHORT, MIDDLE = PAPER_SCENARIOS[0], PAPER_SCENARIOS[1]
SETTLING_DEPENDS = ("l0Scale", "settling_fraction")  # what the paper leaves open that settling hangs on
SHAPE_DEPENDS = ("l0Scale",)


def sweep_of(M: Mapping[str, Mapping], target: str, zeta: float = 0.0) -> dict[int, Mapping]:
    """The metrics of the ke sweep to ``target`` from run metrics by id (Missing if a run is absent)."""
    out = {}
    for ke in KES:
        rid = run_id(target, ke, zeta)
        if M.get(rid) is None:
            raise Missing(f"no metrics of run {rid}")
        out[ke] = M[rid]
    return out


def _reach(R, scenario: str, target: str) -> float:
    s = data.series(R, scenario, run_id(target, 5, 0))
    return float(np.linalg.norm(np.asarray(data.entry(R, scenario, run_id(target, 5, 0))["target"]) - s["x"][0]))


# ---------------------------------------------------------------------- figures
def draw_paths(scenario: str, target: str, title: str):
    def draw(R, path):
        runs = [(f"ke = {ke}", data.series(R, scenario, run_id(target, ke, 0))["x"]) for ke in KES]
        t = data.entry(R, scenario, run_id(target, 5, 0))["target"]
        pf.paths(path, runs, runs[0][1][0], {target: t}, title)
    return draw


def draw_curves(scenario: str, target: str, what: str, title: str):
    def draw(R, path):
        runs, marks = [], []
        hline = None
        for ke in KES:
            rid = run_id(target, ke, 0)
            s, m = data.series(R, scenario, rid), data.metrics(R, scenario, rid)
            if what == "speed":
                y, mark, ylabel = np.linalg.norm(s["v"], axis=1), m["speed_settling_time_s"], "end-point speed |v| [m/s]"
            else:
                axis = 0 if what == "x" else 1
                y, mark = s["x"][:, axis], m["settling_time_s"][what]
                ylabel, hline = f"end-point {what} [m]", data.entry(R, scenario, rid)["target"][axis]
            runs.append((f"ke = {ke}", s["time"], y))
            marks.append(mark)
        pf.curves(path, runs, ylabel, title + "\n(dots: settling time, docs/model.md)", hline=hline, marks=marks)
    return draw


# ---------------------------------------------------------------------- paths (Figs. 6, 12)
def _deviations(sw) -> list[float]:
    return [sw[ke]["max_path_deviation_m"] for ke in KES]


def _straightening_reason(sw) -> str:
    """Where the straightening stops, and to which side of the line the path then bends."""
    dev = _deviations(sw)
    i = int(np.argmin(dev))
    if i == len(KES) - 1:
        return ""
    last = sw[KES[-1]]["path_deviation_m"]
    first = sw[KES[0]]["path_deviation_m"]
    side = lambda d: "left" if d["left"] >= d["right"] else "right"  # noqa: E731
    turn = (f"; at ke = {KES[0]} the path bends to the {side(first)} of the line, at ke = {KES[-1]} to the "
            f"{side(last)}" if side(first) != side(last) else "")
    return (f"the deviation falls to {dev[i] * 1e3:.1f} mm at ke = {KES[i]}, then rises again to "
            f"{dev[-1] * 1e3:.1f} mm at ke = {KES[-1]}{turn}")


def _paths_hold(target):
    return lambda M: monotone_decreasing(_deviations(sweep_of(M, target)))


def claims_fig6(R) -> list[Claim]:
    sw = sweep_of(data.by_id(R, SHORT), "short")
    dev = _deviations(sw)
    sides = ", ".join(f"{ke}: {sw[ke]['path_deviation_m']['left'] * 1e3:.1f} / "
                      f"{sw[ke]['path_deviation_m']['right'] * 1e3:.1f}" for ke in KES)
    ok = monotone_decreasing(dev)
    return [Claim("These trajectories are made close to a straight line by increasing the internal force "
                  "coefficient ke.",
                  f"largest perpendicular deviation [mm] by ke: {listing(dict(zip(KES, dev)), 1, 1e3)}; left / "
                  f"right of the line [mm]: {sides}",
                  verdict(ok), "" if ok else _straightening_reason(sw), key="fig6", depends=SHAPE_DEPENDS,
                  holds=_paths_hold("short"), scenario=SHORT)]


def claims_fig12(R) -> list[Claim]:
    sw = sweep_of(data.by_id(R, MIDDLE), "middle")
    dev = _deviations(sw)
    peaks = [sw[ke]["speed_peaks"] for ke in KES]
    ok_dev = monotone_decreasing(dev)
    ok_peaks = all(b <= a for a, b in zip(peaks, peaks[1:]))

    def holds(M):
        s = sweep_of(M, "middle")
        p = [s[ke]["speed_peaks"] for ke in KES]
        return monotone_decreasing(_deviations(s)) and all(b <= a for a, b in zip(p, p[1:]))

    why = [] if ok_dev else [_straightening_reason(sw)]
    if not ok_peaks:
        rises = [f"{a} -> {b} peaks from ke = {k0} to {k1}" for (k0, a), (k1, b) in
                 zip(zip(KES, peaks), zip(KES[1:], peaks[1:])) if b > a]
        why.append("the number of speed peaks grows: " + ", ".join(rises))
    return [Claim("Like the short-range movements, the end-point trajectories become smooth and close to straight "
                  "lines as ke increases.",
                  f"deviation [mm] by ke: {listing(dict(zip(KES, dev)), 1, 1e3)}; speed peaks: "
                  f"{listing(dict(zip(KES, peaks)), 0)}",
                  verdict(ok_dev and ok_peaks), "; ".join(why), key="fig12", depends=SHAPE_DEPENDS, holds=holds, scenario=MIDDLE)]


# ---------------------------------------------------------------------- speed (Figs. 7, 13)
def _smoothed_by_ke(sw) -> bool:
    """"Made smooth by increasing ke": the smallest ke is not smooth (more than one speed peak),
    the largest is (exactly one)."""
    return sw[KES[0]]["speed_peaks"] > 1 and sw[KES[-1]]["speed_peaks"] == 1


def claims_fig7(R) -> list[Claim]:
    sw = sweep_of(data.by_id(R, SHORT), "short")
    peaks = {ke: sw[ke]["speed_peaks"] for ke in KES}
    ok = _smoothed_by_ke(sw)
    smooth = [ke for ke in KES if peaks[ke] == 1]
    reason = ""
    if not ok:
        if len(smooth) == len(KES):
            reason = (f"by the one-peak rule all {len(KES)} profiles are smooth already at ke = {KES[0]}: there is "
                      f"no oscillation for a larger ke to remove (peak speed falls from "
                      f"{sw[KES[0]]['peak_speed_mps']:.2f} to {sw[KES[-1]]['peak_speed_mps']:.2f} m/s)")
        else:
            reason = f"speed peaks by ke: {listing(peaks, 0)}"
    return [Claim("The velocity profiles are made smooth by increasing the internal force coefficient ke.",
                  f"speed peaks by ke: {listing(peaks, 0)}; peak speed [m/s]: "
                  f"{listing({ke: sw[ke]['peak_speed_mps'] for ke in KES})}",
                  verdict(ok), reason, key="fig7", depends=SHAPE_DEPENDS,
                  holds=lambda M: _smoothed_by_ke(sweep_of(M, "short")), scenario=SHORT)]


def claims_fig13(R) -> list[Claim]:
    sw = sweep_of(data.by_id(R, MIDDLE), "middle")
    ts = {ke: sw[ke]["speed_settling_time_s"] for ke in KES}
    slow, fast = (5, 10), (25, 30)

    def oscillatory(s):
        return all(s[ke]["speed_peaks"] > 1 for ke in slow)

    def slow_settling(s):  # None: still moving at t_end, later than 3 s
        return all(s[ke]["speed_settling_time_s"] is None or s[ke]["speed_settling_time_s"] > 3.0 for ke in slow)

    def smooth(s):
        return all(s[ke]["speed_peaks"] == 1 for ke in fast)

    def fast_settling(s):
        return all(about(s[ke]["speed_settling_time_s"], 1.5) for ke in fast)

    def off(keys, paper, test):
        bad = [f"ke = {ke}: {fmt(ts[ke])} s" for ke in keys if not test(ts[ke])]
        return f"{', '.join(bad)} against {paper}" if bad else ""

    mid = lambda f: (lambda M: f(sweep_of(M, "middle")))  # noqa: E731
    return [
        Claim("The velocity profiles when ke = 5 and ke = 10 are oscillatory ...",
              f"speed peaks: ke = 5: {sw[5]['speed_peaks']}, ke = 10: {sw[10]['speed_peaks']}",
              verdict(oscillatory(sw)), key="fig13.oscillatory", depends=SHAPE_DEPENDS, holds=mid(oscillatory), scenario=MIDDLE),
        Claim("... and each settling time is more than 3.0 s.",
              f"speed settling time (|v| below 2 % of its peak for good): ke = 5: {fmt(ts[5])} s, "
              f"ke = 10: {fmt(ts[10])} s",
              verdict(slow_settling(sw)), off(slow, "more than 3.0 s", lambda t: t is None or t > 3.0),
              key="fig13.slow", depends=SETTLING_DEPENDS, holds=mid(slow_settling), scenario=MIDDLE),
        Claim("However, those in the case of ke = 25 and ke = 30 are smooth ...",
              f"speed peaks: ke = 25: {sw[25]['speed_peaks']}, ke = 30: {sw[30]['speed_peaks']}",
              verdict(smooth(sw)), key="fig13.smooth", depends=SHAPE_DEPENDS, holds=mid(smooth), scenario=MIDDLE),
        Claim("... and also each settling time is about 1.5 s.",
              f"speed settling time: ke = 25: {fmt(ts[25])} s, ke = 30: {fmt(ts[30])} s",
              verdict(fast_settling(sw)),
              off(fast, f"1.5 s +- {TIME_RTOL:.0%}", lambda t: about(t, 1.5)),
              key="fig13.fast", depends=SETTLING_DEPENDS, holds=mid(fast_settling), scenario=MIDDLE),
    ]


# ---------------------------------------------------------------------- settling (Figs. 8, 9, 14, 15)
def claims_settling(scenario: str, target: str, axis: str, paper_ke: int, paper_s: float, key: str):
    """"The shortest settling time of the end-point <axis>-position is about <paper_s> s when ke = <paper_ke>"."""
    def times(s):
        return {ke: s[ke]["settling_time_s"][axis] for ke in KES}

    def at_ke(M):
        return fastest(times(sweep_of(M, target)))[0] == paper_ke

    def in_time(M):
        return about(fastest(times(sweep_of(M, target)))[1], paper_s)

    def claims(R) -> list[Claim]:
        sw = sweep_of(data.by_id(R, scenario), target)
        t = times(sw)
        ke, ts = fastest(t)
        band = sw[paper_ke]["settling_band_m"][axis]
        numbers = f"settling time of {axis} [s] by ke: {listing(t)} (band {band * 1e3:.1f} mm)"
        if ke is None:
            return [Claim(f"The shortest settling time of the end-point {axis}-position is at ke = {paper_ke} ...",
                          numbers, verdict(False), f"no ke settles within t_end", key=f"{key}.ke",
                          depends=SETTLING_DEPENDS, holds=at_ke, scenario=scenario)]
        at = t[paper_ke]
        later = (f"ours is fastest at ke = {ke} ({fmt(ts)} s); ke = {paper_ke} settles at {fmt(at)} s"
                 + (f", {at / ts:.1f} x later" if at is not None and ts else ""))
        return [
            Claim(f"The shortest settling time of the end-point {axis}-position is at ke = {paper_ke} ...",
                  numbers + f"; fastest at ke = {ke}", verdict(ke == paper_ke), "" if ke == paper_ke else later,
                  key=f"{key}.ke", depends=SETTLING_DEPENDS, holds=at_ke, scenario=scenario),
            Claim(f"... and it is about {paper_s:g} s.",
                  f"our shortest: {fmt(ts)} s (ke = {ke})", verdict(about(ts, paper_s)),
                  "" if about(ts, paper_s) else f"{fmt(ts)} s is {abs(ts - paper_s) / paper_s:.0%} from "
                                                f"{paper_s:g} s (reproduced within {TIME_RTOL:.0%})",
                  key=f"{key}.time", depends=SETTLING_DEPENDS, holds=in_time, scenario=scenario),
        ]
    return claims
