"""The rules that write each generated block of the docs from a results directory.

Every number a block quotes is read from ``<scenario>/summary.json`` or
``<scenario>/stability.json``, and every sentence that states a result picks its words from
those values (which targets overshoot, which ke is fastest, whether most targets settle);
:mod:`reacharm.outputs.docblocks` puts the text into the docs.
"""

from __future__ import annotations

import json
import math
import re
import statistics
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

__all__ = ["BLOCKS", "Block", "MissingResults", "Results"]

KES = (5, 10, 15, 20, 25, 30)
RING = "ABCDEFGH"


class MissingResults(LookupError):
    """A block needs a scenario the results directory does not hold."""


class Results:
    """summary.json and stability.json of each scenario in ``directory``, read on demand."""

    def __init__(self, directory):
        self.dir = Path(directory)
        if not self.dir.is_dir():
            raise FileNotFoundError(f"{self.dir}: no such results directory")
        self._cache: dict[Path, dict] = {}
        self._figures = None  # the reproduction's figures, evaluated once for every block that quotes them

    def _json(self, scenario: str, name: str) -> dict:
        path = self.dir / scenario / name
        if path not in self._cache:
            if not path.is_file():
                raise MissingResults(f"{path} is missing")
            try:
                self._cache[path] = json.loads(path.read_text())
            except json.JSONDecodeError as e:
                raise ValueError(f"{path}: not valid JSON ({e})") from None
        return self._cache[path]

    def targets(self, scenario: str) -> dict[str, list[float]]:
        return self._json(scenario, "summary.json")["targets"]

    def figures(self, fmu=None):
        """reacharm reproduce's figures with their evaluated claims (Figs. 2, 3 read ``fmu``)."""
        from . import reproduction

        if self._figures is None:
            try:
                self._figures = reproduction.evaluate(reproduction.Results(self.dir, fmu=fmu))
            except FileNotFoundError as e:
                raise MissingResults(str(e)) from None
        return self._figures

    def runs(self, scenario: str) -> dict[str, dict]:
        return {r["id"]: r for r in self._json(scenario, "summary.json")["runs"]}

    def metrics(self, scenario: str, rid: str) -> dict:
        run = self.runs(scenario).get(rid)
        if run is None or run.get("metrics") is None:
            raise ValueError(f"{self.dir / scenario / 'summary.json'}: run {rid!r} has no metrics")
        return run["metrics"]

    def stability(self, scenario: str) -> dict[str, dict]:
        return {r["id"]: r for r in self._json(scenario, "stability.json")["runs"]}


def rid(target: str, ke, zeta=0, k=10) -> str:
    return f"{target}_k{k:g}_ke{ke:g}_zeta{zeta:g}"


# ---------------------------------------------------------------------- formatting
def mm(v, digits=1) -> str:
    return f"{v * 1e3:.{digits}f}"


def secs(v) -> str:
    return "not settled" if v is None else f"{v:.2f}"


def settle(m) -> float | None:
    """The later of the x and y settling times, None if either has not settled."""
    t = m["settling_time_s"]
    return None if t["x"] is None or t["y"] is None else max(t["x"], t["y"])


def words(items) -> str:
    items = list(items)
    if len(items) <= 1:
        return "".join(items) or "none"
    return ", ".join(items[:-1]) + " and " + items[-1]


def pct(v, digits=1) -> str:
    return f"{100 * v:.{digits}f} %"


def signed_pct(v) -> str:
    """+0.07 %, -13.35 %; 0.00 % without a sign when it rounds to zero."""
    text = f"{100 * v:+.2f}"
    return ("0.00" if float(text) == 0 else text) + " %"


def sci(v) -> str:
    """One significant digit, exponents without padding: 2e-5, 0.09."""
    text = f"{v:.1g}"
    return re.sub(r"e([+-])0*(\d)", lambda m: "e" + ("-" if m[1] == "-" else "") + m[2], text)


def table(head, rows) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def bold_min(values: dict, fmt) -> dict:
    """Each value formatted, the smallest one (None: not settled) in bold."""
    finite = {k: v for k, v in values.items() if v is not None}
    best = min(finite, key=finite.get) if finite else None
    return {k: (f"**{fmt(v)}**" if k == best else fmt(v)) for k, v in values.items()}


# ---------------------------------------------------------------------- Section 4 sweeps
def _sweep(R: Results, scenario: str, target: str, zeta=0) -> dict[int, dict]:
    return {ke: R.metrics(scenario, rid(target, ke, zeta)) for ke in KES}


def _row(m, wrist: bool) -> list[str]:
    dev = m["path_deviation_m"]
    row = [secs(m["speed_settling_time_s"]), m["speed_peaks"], f"{m['final_error_m'] * 1e3:.2f}",
           mm(m["overshoot_m"]), f"{mm(dev['left'])} / {mm(dev['right'])}", f"{m['peak_speed_mps']:.2f}",
           f"{m['max_force_N']:.1f}"]
    return row + ([f"{m['final_wrist_angle_deg']:.1f}"] if wrist else [])


HEAD = ["Ts x [s]", "Ts y [s]", "Ts speed [s]", "speed peaks", "final err [mm]", "overshoot [mm]",
        "path dev. left / right [mm]", "peak speed [m/s]", "max F [N]"]


def _sweep_table(R: Results, scenario: str, target: str, wrist: bool) -> str:
    sw = _sweep(R, scenario, target)
    tx = bold_min({ke: m["settling_time_s"]["x"] for ke, m in sw.items()}, secs)
    ty = bold_min({ke: m["settling_time_s"]["y"] for ke, m in sw.items()}, secs)
    head = ["ke"] + HEAD + (["wrist end [deg]"] if wrist else [])
    return table(head, [[ke, tx[ke], ty[ke]] + _row(m, wrist) for ke, m in sw.items()])


def _fastest(sw: dict[int, dict], axis: str) -> tuple[int, float]:
    done = {ke: m["settling_time_s"][axis] for ke, m in sw.items() if m["settling_time_s"][axis] is not None}
    ke = min(done, key=done.get)
    return ke, done[ke]


def _straightest(sw: dict[int, dict]) -> int:
    return min(sw, key=lambda ke: sw[ke]["max_path_deviation_m"])


def block_short_range(R: Results) -> str:
    sw = _sweep(R, "paper_short_range", "short")
    kx, tx = _fastest(sw, "x")
    ky, ty = _fastest(sw, "y")
    ks = _straightest(sw)
    dev = [mm(sw[ke]["max_path_deviation_m"], 0) for ke in KES]
    later = [ke for ke in KES if ke > ks]
    peaks = {m["speed_peaks"] for m in sw.values()}
    lines = [
        _sweep_table(R, "paper_short_range", "short", wrist=False), "",
        'Paper: "the shortest settling time of the end-point x-position is about 1.5 s when',
        'ke = 30, and that of the y-position is about 2.0 s when ke = 20".', "",
        f"- y: the fastest y is at ke = {ky} ({ty:.2f} s): "
        + ("**reproduced in kind** (the paper: ke = 20)." if ky == 20 else "**not reproduced** (the paper: ke = 20)."),
        f"- x: the fastest x is at ke = {kx} ({tx:.2f} s); at ke = 30 x settles in "
        f"{secs(sw[30]['settling_time_s']['x'])} s: " + ("**reproduced**." if kx == 30 else
        "**not reproduced**. Large ke makes the muscles' damping (which grows with abar, Eq. 13) so strong "
        "that the end point creeps into the band."),
        f"- Largest deviation from the line (Fig. 6) for ke = 5 ... 30: {', '.join(dev)} mm; the straightest "
        f"path is at ke = {ks}" + (", beyond which the paths deviate again" if later else "") + ". "
        f"Peak speed falls from {sw[5]['peak_speed_mps']:.2f} to {sw[30]['peak_speed_mps']:.2f} m/s (Fig. 7); "
        + ("every profile is a single bell." if peaks == {1} else
           f"speed peaks {', '.join(str(sw[ke]['speed_peaks']) for ke in KES)}."),
    ]
    return "\n".join(lines)


def block_middle_range(R: Results) -> str:
    sw = _sweep(R, "paper_middle_range", "middle")
    kx, tx = _fastest(sw, "x")
    ky, ty = _fastest(sw, "y")
    e25, e5 = sw[25]["ellipsoid"], sw[5]["ellipsoid"]
    osc = [ke for ke in KES if sw[ke]["speed_peaks"] > 1]

    def semi(e):
        a = e["major_Ns_per_m"]
        return f"{a['start']:.2f} / {a['at_peak_speed']:.2f} / {a['end']:.2f} N s/m"

    lines = [
        _sweep_table(R, "paper_middle_range", "middle", wrist=True), "",
        f"Damping ellipsoid (Figs. 17-18), medians while moving: ke = 25: long axis "
        f"{e25['major_to_shoulder_deg']:.1f} deg from the line to the shoulder, short axis "
        f"{e25['minor_to_target_deg']:.1f} deg from the line to the target, axis ratio {e25['axis_ratio']:.2f}; "
        f"long semi-axis {semi(e25)} at the start, at peak speed and at the end. ke = 5: "
        f"{e5['major_to_shoulder_deg']:.1f} deg, {e5['minor_to_target_deg']:.1f} deg, ratio "
        f"{e5['axis_ratio']:.2f}, {semi(e5)}.", "",
        "Paper: ke = 5 and 10 are oscillatory and settle after more than 3 s; ke = 25 and 30 are",
        "smooth and settle in about 1.5 s; the fastest x is about 2.0 s at ke = 15, the fastest y",
        "about 2.0 s at ke = 25.", "",
        (f"- More than one speed peak at ke = {words(str(k) for k in osc)} "
         f"({words(str(sw[k]['speed_peaks']) for k in osc)})" if osc else "- One speed peak at every ke")
        + "; the speed settles at "
        f"{', '.join(secs(sw[ke]['speed_settling_time_s']) for ke in KES)} s for ke = 5 ... 30.",
        f"- The fastest x is at ke = {kx} ({tx:.2f} s), the fastest y at ke = {ky} ({ty:.2f} s); "
        f"ke = 25 settles y in {secs(sw[25]['settling_time_s']['y'])} s.",
        f"- ke = 5 deviates {mm(sw[5]['max_path_deviation_m'], 0)} mm from the line and ends with the wrist at "
        f"{sw[5]['final_wrist_angle_deg']:.1f} deg (Fig. 10).",
    ]
    return "\n".join(lines)


# ---------------------------------------------------------------------- Section 6
DAMPER_ROWS = [("middle", 5, 1, "Table 4"), ("middle", 25, 0, "Table 4")] + \
    [("short", ke, 1, "") for ke in KES] + [("middle", ke, 1, "") for ke in KES[1:]]


def block_virtual_damper(R: Results) -> str:
    rows = []
    for target, ke, zeta, note in DAMPER_ROWS:
        m = R.metrics("paper_virtual_damper", rid(target, ke, zeta))
        t = m["settling_time_s"]
        label = f"{target}, ke = {ke}, zeta = {zeta}" + (f" ({note})" if note else "")
        rows.append([label, secs(t["x"]), secs(t["y"])] + _row(m, wrist=True))
    with_, without = (R.metrics("paper_virtual_damper", rid("middle", 5, 1)),
                      R.metrics("paper_virtual_damper", rid("middle", 25, 0)))
    same = [(tg, ke) for tg in ("short", "middle") for ke in (5, 10)]
    pairs = []
    for tg, ke in same:
        a = R.metrics(f"paper_{tg}_range", rid(tg, ke, 0))["overshoot_m"]
        b = R.metrics("paper_virtual_damper", rid(tg, ke, 1))["overshoot_m"]
        pairs.append(f"{tg}, ke = {ke}: {mm(a)} -> {mm(b)} mm")
    drops = [1 - R.metrics("paper_virtual_damper", rid(tg, ke, 1))["max_force_N"]
             / R.metrics(f"paper_{tg}_range", rid(tg, ke, 0))["max_force_N"]
             for tg in ("short", "middle") for ke in KES]
    lines = [
        table(["run"] + HEAD + ["wrist end [deg]"], rows), "",
        "Paper (Figs. 20-23): both Table 4 settings converge smoothly; the final orientation of the",
        'wrist is more natural with the damper; the muscle forces are "obviously reduced" with the',
        "damper.", "",
        f"- Speed peaks of Table 4's pair: {with_['speed_peaks']} with the damper, {without['speed_peaks']} without. "
        f"The wrist ends at {with_['final_wrist_angle_deg']:.1f} deg with the damper against "
        f"{without['final_wrist_angle_deg']:.1f} deg without (30 deg at the start).",
        f"- Largest muscle force of Table 4's pair: {with_['max_force_N']:.1f} N with the damper against "
        f"{without['max_force_N']:.1f} N without. At the *same* ke the damper changes the peak force by "
        f"{pct(-max(drops))} to {pct(-min(drops))} (short and middle range, ke = 5 ... 30).",
        f"- Overshoot without -> with the damper at the same ke: {'; '.join(pairs)}. Table 4's pair: "
        f"{mm(with_['overshoot_m'])} mm with the damper (ke = 5), {mm(without['overshoot_m'])} mm without (ke = 25).",
    ]
    return "\n".join(lines)


def _ring(R: Results, zeta) -> dict[str, dict]:
    ke = 5 if zeta else 25
    return {t: R.metrics("all_range", rid(t, ke, zeta)) for t in RING}


def _ring_angles(R: Results) -> dict[str, float]:
    """Each ring target's angle around the ring's centre (the start), deg in [0, 360)."""
    pts = R.targets("all_range")
    cx = statistics.fmean(p[0] for p in pts.values())
    cy = statistics.fmean(p[1] for p in pts.values())
    return {t: math.degrees(math.atan2(p[1] - cy, p[0] - cx)) % 360.0 for t, p in pts.items()}


OVERSHOOT_M = 0.5e-3  # below this the overshoot rounds to 0 mm in the tables: no overshoot


@dataclass
class Ring:
    """What the ring runs show, with the damper (``d``) and with the spring only (``s``)."""

    d: dict[str, dict]
    s: dict[str, dict]

    def overshooting(self, runs) -> list[str]:
        return [t for t in RING if runs[t]["overshoot_m"] >= OVERSHOOT_M]

    def unsettled(self, runs) -> list[str]:
        return [t for t in RING if settle(runs[t]) is None]


def _ring_facts(R: Results) -> Ring:
    return Ring(_ring(R, 1), _ring(R, 0))


def block_all_range(R: Results) -> str:
    g = _ring_facts(R)
    d, s = g.d, g.s
    angles = _ring_angles(R)
    rows = [[f"{t} ({angles[t]:.0f} deg)",
             f"{secs(d[t]['settling_time_s']['x'])} / {secs(d[t]['settling_time_s']['y'])}",
             f"{secs(s[t]['settling_time_s']['x'])} / {secs(s[t]['settling_time_s']['y'])}",
             f"{d[t]['speed_peaks']} / {s[t]['speed_peaks']}", f"{mm(d[t]['overshoot_m'])} / {mm(s[t]['overshoot_m'])}",
             f"{d[t]['final_error_m'] * 1e3:.2f} / {s[t]['final_error_m'] * 1e3:.2f}",
             f"{d[t]['max_force_N']:.1f} / {s[t]['max_force_N']:.1f}"] for t in RING]
    head = ["target", "Ts x / y [s], damper", "Ts x / y [s], spring only", "speed peaks damper / spring",
            "overshoot [mm] damper / spring", "final err [mm] damper / spring", "max F [N] damper / spring"]
    over_s, over_d = g.overshooting(s), g.overshooting(d)
    removed = [t for t in over_s if t not in over_d]
    added = [f"{t} ({mm(d[t]['overshoot_m'])} mm)" for t in over_d if t not in over_s]
    gained = [t for t in RING if d[t]["speed_peaks"] > s[t]["speed_peaks"]]
    unsettled_s, unsettled_d = g.unsettled(s), g.unsettled(d)
    left = [f"{t} {mm(s[t]['final_error_m'])} mm" for t in unsettled_s]
    ext_over = [t for t in "FGH" if t in over_s]
    over_words = [f"{t} {mm(s[t]['overshoot_m'])} mm" for t in over_s]
    force = {name: (min(r[t]["max_force_N"] for t in RING), max(r[t]["max_force_N"] for t in RING))
             for name, r in (("d", d), ("s", s))}
    lines = [
        table(head, rows), "",
        f"- Speed peaks of F, G, H with the spring only: {', '.join(str(s[t]['speed_peaks']) for t in 'FGH')}; "
        f"with the damper: {', '.join(str(d[t]['speed_peaks']) for t in 'FGH')} (Figs. 25-27)"
        + (f"; with the damper {words(gained)} gain peaks." if gained else "."),
        f"- Overshoot (0.5 mm or more) with the spring only: {words(over_words)}; "
        f"of the extension targets F, G, H: {words(ext_over)}. The damper removes the overshoot at {words(removed)}"
        + (f" and adds some at {words(added)}" if added else "") + ".",
        f"- Not settled by the end of the run: {words(unsettled_s)} with the spring only"
        + (f" (still {', '.join(left)} from the target)" if left else "") + f"; {words(unsettled_d)} with the damper"
        + (f": all {len(RING)} settle within {max(settle(d[t]) for t in RING):.2f} s" if not unsettled_d else "") + ".",
        f"- Largest muscle forces {force['d'][0]:.1f}-{force['d'][1]:.1f} N with the damper (ke = 5) against "
        f"{force['s'][0]:.1f}-{force['s'][1]:.1f} N without (ke = 25).",
    ]
    return "\n".join(lines)


# ---------------------------------------------------------------------- stability (Section 3)
PAPER = ("paper_short_range", "paper_middle_range", "paper_virtual_damper", "all_range")


def _stab_entries(R: Results) -> list[dict]:
    return [e for sc in PAPER for e in R.stability(sc).values()]


def _kept_branch(e) -> bool:
    """The motion keeps one sign pattern and one mode is left: the branch is the prediction."""
    return e["prediction"]["model"] == "branch" and bool(e["nonlinear_decay"]["steady"])


def stability_table(R: Results, rows, extra: bool) -> str:
    out = []
    for label, scenario, run in rows:
        e = R.stability(scenario)[run]
        c, p = e["comparison"], e["prediction"]
        row = [label, p["model"], f"{p['rate_per_s']:.3f}", f"{c['nonlinear_rate_per_s']:.3f}"]
        if extra:
            row += [signed_pct(p["relative_error"])]
        row += [f"{c['linear_rate_per_s']:.3f}"]
        if extra:
            row += ["yes" if e["nonlinear_decay"]["steady"] else "no"]
        out.append(row)
    head = ["run", "predicted by", "predicted", "nonlinear", "error", "averaged", "one mode left"] if extra else \
        ["ke", "predicted by", "predicted", "measured", "averaged system"]
    return table(head, out)


def _stab_facts(R: Results) -> dict:
    es = _stab_entries(R)
    kept = [e for e in es if _kept_branch(e)]
    avg = [e for e in es if e["prediction"]["model"] == "averaged"]
    off_kept = [abs(e["comparison"]["linear_rate_per_s"] / e["comparison"]["nonlinear_rate_per_s"] - 1) for e in kept]
    gammas = [e["feasibility"]["gamma_per_s"] for e in es if e["feasibility"]["feasible"]]
    return {
        "n": len(es), "stable": sum(bool(e["stable_on_manifold"]) for e in es),
        "kept": len(kept), "kept_err": max(abs(e["prediction"]["relative_error"]) for e in kept),
        "off_kept": (min(off_kept), max(off_kept)),
        "avg_err": (min(abs(e["prediction"]["relative_error"]) for e in avg),
                    max(abs(e["prediction"]["relative_error"]) for e in avg)),
        "feasible": len(gammas), "gamma": (min(gammas), max(gammas)),
        "v_faster": sum(e["feasibility"]["feasible"] and e["feasibility"]["eq38"]["rate_per_s"]
                        >= e["feasibility"]["gamma_per_s"] for e in es),
    }


def _pct_range(lo, hi) -> str:
    return f"{100 * lo:.1f} to {100 * hi:.1f} %"


def _all(n, total) -> str:
    return "every run" if n == total else f"{n} of {total} runs"


def block_stability(R: Results) -> str:
    rows = [(f"{tg}, ke = {ke}", f"paper_{tg}_range", rid(tg, ke)) for tg in ("short", "middle") for ke in KES]
    f = _stab_facts(R)
    slow = R.stability("paper_middle_range")[rid("middle", 5)]
    eq = slow["equilibrium"]["theta_deg"]
    run_end = R.metrics("paper_middle_range", rid("middle", 5))
    t_run = R.runs("paper_middle_range")[rid("middle", 5)]["simulation"]["t_end"]
    deg = lambda th: "(" + ", ".join(f"{a:.2f}" for a in th) + ") deg"  # noqa: E731
    return "\n".join([
        f"{f['stable']} of the {f['n']} runs of the four paper files come to rest stable on the self-motion "
        f"manifold: one zero eigenvalue along null(J), all others in the left half-plane. The analysis "
        f"continues each run on the continuous closed loop until the motion has died out and linearises at the "
        f"equilibrium it reaches (the middle range at ke = 5 is still {mm(run_end['final_error_m'])} mm from the "
        f"target at the end of its {t_run:g} s reach; the equilibrium it comes to rest at is {deg(eq)}). Near "
        f"rest the closed loop is one linear system per sign pattern of the muscle velocities; the analysis "
        f"reports the branch the decaying motion stays in, or the averaged system (c = 1.25/b) when the slow "
        f"mode oscillates or the motion changes cone. Decay rates of |x - x_d| [1/s]:",
        "",
        stability_table(R, rows, extra=True), "",
        f"Where the motion keeps one sign pattern and one mode is left ({f['kept']} of the {f['n']} runs, zeta = 1 "
        f"and the all-range runs included) the branch matches the nonlinear decay within {pct(f['kept_err'])}; the "
        f"averaged system is {_pct_range(*f['off_kept'])} off there. Where the averaged system is the prediction "
        f"(an oscillating slow mode, a motion that changes cone) it is {_pct_range(*f['avg_err'])} off. The "
        f"conditions Eq. (33)-(35) hold on the unsaturated tail of {_all(f['feasible'], f['n'])} for some beta "
        f"(gamma {sci(f['gamma'][0])} ... {sci(f['gamma'][1])} 1/s), and the measured V decays faster than that "
        f"gamma in {_all(f['v_faster'], f['n'])} (Eq. 38).",
    ])


def block_readme_stability(R: Results) -> str:
    rows = [(str(ke), "paper_middle_range", rid("middle", ke)) for ke in KES]
    f = _stab_facts(R)
    return "\n".join([
        f"Where the decaying motion keeps one pattern and one slow mode is left ({f['kept']} of the {f['n']} paper "
        f"runs), the analysis reports that branch's linearisation, which matches the measured decay within "
        f"{pct(f['kept_err'])}; otherwise (an oscillating slow mode, a motion that changes cone) the average of the "
        f"two branches (c = 1.25/b), {_pct_range(*f['avg_err'])} off. Middle range, k = 10, decay rates of "
        f"|x - x_d| [1/s] (`reacharm stability scenarios/paper_middle_range.yaml --out results --t-end 20`):", "",
        stability_table(R, rows, extra=False), "",
        f"{f['stable']} of the {f['n']} runs of the paper files come to rest stable on the manifold; Eq. (33)-(35) "
        f"hold on {_all(f['feasible'], f['n'])} for some beta (gamma from {sci(f['gamma'][0])} to "
        f"{sci(f['gamma'][1])} 1/s), and the measured V decays faster than that gamma in "
        f"{_all(f['v_faster'], f['n'])}.",
    ])


# ---------------------------------------------------------------------- workspace sweep
def _overshoot_words(over: float) -> str:
    return "no overshoot" if over < OVERSHOOT_M else f"overshoot up to {mm(over, 0)} mm"


def block_workspace(R: Results) -> str:
    runs = [r for r in R.runs("workspace_sweep").values() if r.get("metrics")]
    sides = {"left": lambda r: r["target"][0] <= 1e-9, "right": lambda r: r["target"][0] > 1e-9}
    rows, facts = [], {}
    for side, pick in sides.items():
        for ke in (10, 20, 30):
            ms = [r["metrics"] for r in runs if pick(r) and r["controller"]["ke"] == ke]
            done = [settle(m) for m in ms if settle(m) is not None]
            err = [m["final_error_m"] for m in ms]
            over = max(m["overshoot_m"] for m in ms)
            facts[side, ke] = {"n": len(ms), "settled": len(done), "over": over,
                               "force": max(m["max_force_N"] for m in ms), "err": (statistics.median(err), max(err)),
                               "wrist": (min(m["final_wrist_angle_deg"] for m in ms),
                                         max(m["final_wrist_angle_deg"] for m in ms))}
            f = facts[side, ke]
            label = side + (" (x <= 0)" if side == "left" else " (x > 0)") if ke == 10 else side
            ts = (f"{statistics.median(done):.2f} / {max(done):.2f}" if done else "-")
            rows.append([ke, label, f"{len(done)} of {len(ms)}", ts,
                         f"{mm(f['err'][0], 2)} / {mm(f['err'][1])}", mm(over), f"{f['force']:.0f}"])
    head = ["ke", "side of the start", "targets settled by 5 s", "median / max settling time [s]",
            "final error median / max [mm]", "max overshoot [mm]", "max F [N]"]
    left = {ke: facts["left", ke] for ke in (10, 20, 30)}
    right = {ke: facts["right", ke] for ke in (10, 20, 30)}
    all_left = [ke for ke, f in left.items() if f["settled"] == f["n"]]
    monotone = sum(bool(r["metrics"]["energy_monotone"]["value"]) for r in runs)
    wrist = (min(f["wrist"][0] for f in right.values()), max(f["wrist"][1] for f in right.values()))
    lines = [
        table(head, rows), "",
        "- On the paper's side of the start (its targets all lie there): "
        + (f"every target settles at ke = {words(str(k) for k in all_left)}; " if all_left else
           "no ke settles every target; ")
        + "; ".join(f"ke = {ke}: {f['settled']} of {f['n']} settled, " + _overshoot_words(f['over'])
                    + f", final error up to {mm(f['err'][1])} mm" for ke, f in left.items()) + "."
        + f" E never increases where no input saturates in {monotone} of the {len(runs)} runs.",
        "- To the right of the start the controller "
        + ("does not settle most targets: " if 2 * sum(f["settled"] for f in right.values())
           < sum(f["n"] for f in right.values()) else "settles most targets: ")
        + "; ".join(f"ke = {ke}: {f['settled']} of {f['n']} settled, median final error {mm(f['err'][0], 0)} mm, "
                    + _overshoot_words(f["over"]) + f", forces up to {f['force']:.0f} N" for ke, f in right.items())
        + f". The final wrist angles there range from {wrist[0]:.0f} to {wrist[1]:+.0f} deg (30 deg at the start): "
          f"the model has no joint limits, and the redundancy uses them.",
    ]
    return "\n".join(lines)


# ---------------------------------------------------------------------- energy (Eq. 19)
def _paper_runs(R: Results) -> list[dict]:
    return [r for sc in PAPER for r in R.runs(sc).values()]


def block_energy(R: Results) -> str:
    runs = _paper_runs(R)
    monotone = sum(bool(r["metrics"]["energy_monotone"]["value"]) for r in runs if r.get("metrics"))
    sat = [(r["metrics"]["saturated_fraction"], r["controller"]["ke"]) for r in runs if r.get("metrics")]
    lo, hi = min(sat), max(sat)
    return (f"- **Energy monotone**: E = Ekin + k/2 |x - x_d|^2 (Eq. 19) does not increase over any 1 ms step on "
            f"which no unclamped input is negative (tolerance 1e-6 E(0)). It holds in {monotone} of the {len(runs)} "
            f"runs below; {100 * lo[0]:.0f} to {100 * hi[0]:.0f} % of a run's steps saturate and are not checked "
            f"(the most at ke = {hi[1]:g}).")


# ---------------------------------------------------------------------- the paper, figure by figure
def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def block_figures(R: Results, fmu=None) -> str:
    rows = []
    for fig in R.figures(fmu):
        reasons = [c.reason for c in fig.evaluated if c.reason]
        rows.append([fig.number, fig.verdict, _cell("; ".join(c.numbers for c in fig.evaluated if c.numbers)),
                     _cell("; ".join(reasons))])
    return table(["figure", "verdict", "our numbers", "remarks"], rows)


def block_readme_reproduction(R: Results, fmu=None) -> str:
    figs = R.figures(fmu)
    count = {v: sum(f.verdict == v for f in figs) for v in
             ("reproduced", "partly reproduced", "not reproduced", "not comparable", "not testable as published",
              "not measured")}
    others = "".join(f", {count[v]} {v}" for v in ("not testable as published", "not measured") if count[v])
    sh, mid = _sweep(R, "paper_short_range", "short"), _sweep(R, "paper_middle_range", "middle")
    ks = _straightest(sh)
    dev = lambda sw, ke: mm(sw[ke]["max_path_deviation_m"], 0)  # noqa: E731
    with_, without = (R.metrics("paper_virtual_damper", rid("middle", 5, 1)),
                      R.metrics("paper_virtual_damper", rid("middle", 25, 0)))
    g = _ring_facts(R)
    removed = [t for t in g.overshooting(g.s) if t not in g.overshooting(g.d)]
    over_s = g.overshooting(g.s)
    added = [f"{t} ({mm(g.d[t]['overshoot_m'])} mm)" for t in g.overshooting(g.d) if t not in over_s]
    (kx_s, tx_s), (kx_m, tx_m) = _fastest(sh, "x"), _fastest(mid, "x")
    e25 = mid[25]["ellipsoid"]
    a = e25["major_Ns_per_m"]
    grows = a["at_peak_speed"] > a["start"]
    creep = [t for t in "FGH" if t in g.unsettled(g.s) and t not in over_s]
    runs = [r for r in _paper_runs(R) if r.get("metrics")]
    settled = sum(settle(r["metrics"]) is not None for r in runs)
    monotone = sum(bool(r["metrics"]["energy_monotone"]["value"]) for r in runs)
    return "\n".join([
        f"In {monotone} of the {len(runs)} paper runs E (Eq. 19) never increases while no input saturates, as "
        f"Section 3 proves; {settled} of them settle within their run. "
        f"Of {len(figs)} figures, {count['reproduced']} are reproduced, {count['partly reproduced']} partly, "
        f"{count['not reproduced']} not{others}, and {count['not comparable']} are illustrations. In short:", "",
        f"- Largest deviation from the line on the middle range {dev(mid, 5)} mm at ke = 5, {dev(mid, 30)} mm at "
        f"ke = 30 (Fig. 12); on the short range the straightest path is at ke = {ks} ({dev(sh, ks)} mm), and "
        f"{dev(sh, 30)} mm at ke = 30 (Fig. 6). Peak speed falls with ke (Figs. 7, 13: short range "
        f"{sh[5]['peak_speed_mps']:.2f} -> {sh[30]['peak_speed_mps']:.2f} m/s); ke = 5 ends with the wrist at "
        f"{mid[5]['final_wrist_angle_deg']:.0f} deg on the middle range (Fig. 10).",
        f"- The virtual damper (Eq. 43) with Table 4's gains: largest muscle force {with_['max_force_N']:.1f} N "
        f"against {without['max_force_N']:.1f} N (Figs. 22, 23), wrist at {with_['final_wrist_angle_deg']:.1f} deg "
        f"against {without['final_wrist_angle_deg']:.1f} deg (Figs. 20, 21). At the ring targets (Fig. 24) the "
        f"spring alone overshoots at {words(over_s)}, and the damper removes the overshoot at {words(removed)}"
        + (f" and adds some at {words(added)}." if added else "."),
        f"- Settling times: our fastest x settles at ke = {kx_s} on the short range ({tx_s:.2f} s) and at "
        f"ke = {kx_m} on the middle range ({tx_m:.2f} s), the paper's at ke = 30 (Fig. 8); middle range, ke = 25: "
        f"x {secs(mid[25]['settling_time_s']['x'])} s, y {secs(mid[25]['settling_time_s']['y'])} s. Of the "
        f"extension targets F, G, H without the damper, {words([t for t in 'FGH' if t in over_s]) or 'none'} "
        f"overshoot{'s' if len([t for t in 'FGH' if t in over_s]) == 1 else ''}"
        + (f" and {words(creep)} creep without settling" if creep else "") + " (Fig. 25). The damping ellipsoid's "
        f"long axis is {e25['major_to_shoulder_deg']:.0f} deg from the line to the shoulder (Fig. 17), its short "
        f"axis {e25['minor_to_target_deg']:.0f} deg off the line to the target, and it "
        + ("grows, not shrinks, at speed." if grows else "shrinks at speed."),
    ])


# ---------------------------------------------------------------------- the blocks
@dataclass(frozen=True)
class Block:
    rule: Callable[..., str]
    needs_fmu: bool = False


BLOCKS: dict[str, Block] = {
    "short-range": Block(block_short_range),
    "middle-range": Block(block_middle_range),
    "virtual-damper": Block(block_virtual_damper),
    "all-range": Block(block_all_range),
    "stability": Block(block_stability),
    "workspace": Block(block_workspace),
    "figures": Block(block_figures, needs_fmu=True),
    "readme-reproduction": Block(block_readme_reproduction, needs_fmu=True),
    "readme-stability": Block(block_readme_stability),
    "energy": Block(block_energy),
}
