"""``reacharm reproduce DIR``: the paper, figure by figure, against our results.

Reads what ``reacharm run`` (and ``reacharm stability``) wrote for the paper's scenarios
(:data:`PAPER_SCENARIOS`: ``DIR/<scenario>/summary.json``, ``runs/*.csv.gz``, the
ellipsoid files, ``stability.json``) and evaluates the plant FMU where a figure shows the
model itself (Figs. 2, 3) or the arm's geometry (the stick figures). Writes

    DIR/reproduction.html           one section per paper figure, Figs. 2-27, and Section 3
    DIR/reproduction/fig<NN>.png    our figure in the paper's layout (linked, not embedded)

Each section shows the paper's caption, our figure, every claim the paper makes about it
with our measured numbers and a verdict, and the scenario checks that hold those numbers
(the entries whose ``claim`` or ``description`` names the figure). A claim's verdict is

* **reproduced**: our numbers satisfy the paper's statement, read as :data:`RULES` says;
* **not reproduced**: they do not (the reason says what we get instead);
* **not comparable**: the figure makes no measurable claim (an illustration).

A figure is reproduced when all its comparable claims are, not reproduced when none is,
partly reproduced otherwise. The closing note lists every figure's verdict. The paper does
not give the muscle rest lengths l0, the initial posture, the settling criterion or the
all-range targets A..H (docs/model.md): numbers can differ for those reasons, which is why
the claims are read as statements of kind (which ke is fastest, what oscillates) and a time
"about X s" is reproduced within :data:`TIME_RTOL`.

One module of about 1,000 lines on purpose: it follows the paper, figure after figure, each
figure's drawing and its claims side by side, so that one figure is checked in one place; the
table :data:`FIGURES` lists them in the paper's order.
"""

from __future__ import annotations

import csv
import gzip
import html
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..analysis import ellipsoid as ell_analysis
from . import paper_figures as pf
from .atomic import replace_file
from .integrity import ellipsoid_file_problem, read_json, run_file_problem, summary_problem
from .results import load_run

__all__ = ["PAPER_SCENARIOS", "TIME_RTOL", "RULES", "Claim", "Figure", "Results", "FIGURES", "evaluate",
           "render", "write_reproduction"]

PAPER_SCENARIOS = ("paper_short_range", "paper_middle_range", "paper_virtual_damper", "all_range")
"""The scenario files whose results the report reads (``scenarios/<name>.yaml``)."""

TIME_RTOL = 0.25
"""A time the paper gives as "about X s" is reproduced when ours is within 25 % of X."""

KES = (5, 10, 15, 20, 25, 30)
RING = "ABCDEFGH"
WRIST_RANGE_DEG = 90.0  # beyond this the hand is folded back: no human wrist flexes or extends that far
STRAIGHT_FRACTION = 0.10  # "close to a straight line": perpendicular deviation below 10 % of the reach
AXIS_ALIGNED_DEG = 30.0  # an ellipse axis "turns on" a point when its median angle to it is below 30 deg

RULES = {
    "about X s": f"within {TIME_RTOL:.0%} of X; settling times as defined in docs/model.md (2 % bands)",
    "fastest at ke": "the smallest settling time of the sweep is at that ke",
    "oscillatory / smooth": "more than one / exactly one peak of |v| (5 % prominence)",
    "winding / close to a straight line": f"perpendicular deviation from the line start-target; straight: "
                                          f"below {STRAIGHT_FRACTION:.0%} of the reach",
    "converges": "final error below 2 mm at t_end",
    "axis turns on a point": f"median angle between the axis and the line to the point while moving below "
                             f"{AXIS_ALIGNED_DEG:g} deg",
    "impossible posture": f"|final wrist angle| above {WRIST_RANGE_DEG:g} deg",
}

REPRODUCED, NOT_REPRODUCED, NOT_COMPARABLE = "reproduced", "not reproduced", "not comparable"


@dataclass
class Claim:
    """One statement of the paper, our numbers and the verdict."""

    text: str
    numbers: str
    verdict: str
    reason: str = ""


@dataclass
class Figure:
    """A paper figure: its caption, how we draw it, and its claims (evaluated on :class:`Results`)."""

    number: int
    caption: str
    draw: Callable[["Results", Path], object]
    claims: Callable[["Results"], list[Claim]]
    source: str  # which of our runs the figure shows
    evaluated: list[Claim] = field(default_factory=list)

    @property
    def verdict(self) -> str:
        comparable = [c.verdict for c in self.evaluated if c.verdict != NOT_COMPARABLE]
        if not comparable:
            return NOT_COMPARABLE
        if all(v == REPRODUCED for v in comparable):
            return REPRODUCED
        if all(v == NOT_REPRODUCED for v in comparable):
            return NOT_REPRODUCED
        return "partly reproduced"


# ---------------------------------------------------------------------- reading the results
def _read_ellipsoid(path: Path) -> dict[str, np.ndarray]:
    """An ellipsoid file (time, x, the three entries of the symmetric D, ...) as arrays, D as (n, 2, 2)."""
    with gzip.open(path, "rt") as f:
        columns = next(csv.reader([f.readline()]))
        data = np.loadtxt(f, delimiter=",", ndmin=2)
    col = {c: data[:, i] for i, c in enumerate(columns)}
    D = np.empty((len(data), 2, 2))
    D[:, 0, 0], D[:, 0, 1], D[:, 1, 1] = col["D[1,1]"], col["D[1,2]"], col["D[2,2]"]
    D[:, 1, 0] = D[:, 0, 1]
    return {"time": col["time"], "x": np.column_stack([col["x[1]"], col["x[2]"]]), "D": D}


def run_id(target: str, ke: float, zeta: float, k: float = 10.0) -> str:
    """The id ``reacharm run`` gives a run of the paper's scenarios (k = 10 throughout)."""
    return f"{target}_k{k:g}_ke{ke:g}_zeta{zeta:g}"


class Results:
    """The paper scenarios' result files in ``directory`` and the plant FMU, read on demand.

    Read defensively: a summary, run, ellipsoid or stability file that is missing, cut short
    or not reacharm's is recorded in :attr:`problems` as ``(path, what is wrong)``, once, and
    the lookup that needed it returns None, as does a lookup of a run or scenario that is not
    in the results (another ``t_end``, other targets, a subset of runs). Only a missing
    directory, or one without any readable paper summary (nothing to reproduce), raises
    FileNotFoundError, naming the files and the command that writes them.
    """

    def __init__(self, directory, fmu=None):
        self.dir = Path(directory)
        if not self.dir.is_dir():
            raise FileNotFoundError(f"{self.dir}: no such results directory")
        self._fmu = fmu
        self._me = None
        self._summaries: dict[str, dict | None] = {}
        self._series: dict[tuple, dict | None] = {}
        self.problems: list[tuple[Path, str]] = []
        summaries = [self.summary(name) for name in PAPER_SCENARIOS]  # every problem known from the start
        if all(s is None for s in summaries):
            missing = [n for n in PAPER_SCENARIOS if (self.dir / n / "summary.json", "missing") in self.problems]
            raise FileNotFoundError(
                f"{self.dir}: no readable results of the paper's scenarios ("
                + "; ".join(f"{p}: {why}" for p, why in self.problems) + ")"
                + (f"; run `reacharm run {' '.join(f'scenarios/{n}.yaml' for n in missing)} --out {self.dir}` first"
                   if missing else ""))

    def _problem(self, path: Path, what: str) -> None:
        if (path, what) not in self.problems:
            self.problems.append((path, what))

    # -- files
    def summary(self, scenario: str) -> dict | None:
        """``<scenario>/summary.json``, or None (missing or damaged: recorded in :attr:`problems`)."""
        if scenario not in self._summaries:
            path = self.dir / scenario / "summary.json"
            doc, problem = read_json(path)
            problem = problem or summary_problem(doc, scenario)
            if problem:
                self._problem(path, problem)
                doc = None
            self._summaries[scenario] = doc
        return self._summaries[scenario]

    def entry(self, scenario: str, rid: str) -> dict | None:
        """The summary entry of a run that completed, or None (no such run, a failed run, no summary)."""
        for r in (self.summary(scenario) or {}).get("runs", []):
            if r["id"] == rid:
                return r if isinstance(r.get("metrics"), dict) else None
        return None

    def metrics(self, scenario: str, rid: str) -> dict | None:
        e = self.entry(scenario, rid)
        return None if e is None else e["metrics"]

    def series(self, scenario: str, rid: str) -> dict[str, np.ndarray] | None:
        """The run file's columns (:func:`~reacharm.outputs.results.load_run`), or None."""
        key = (scenario, rid)
        if key not in self._series:
            e = self.entry(scenario, rid)
            data = None
            if e is not None and isinstance(e.get("csv"), str):
                path = self.dir / scenario / e["csv"]
                problem = run_file_problem(path, e)
                if problem:
                    self._problem(path, problem)
                else:
                    data = load_run(path)
            self._series[key] = data
        return self._series[key]

    def ellipsoid(self, scenario: str, rid: str) -> dict[str, np.ndarray] | None:
        """The run's damping ellipsoid file with the axes and angles of Section 5 (and the speed),
        or None (no ellipsoid computed, or its file or the run file missing or damaged)."""
        e = self.entry(scenario, rid)
        if e is None or not isinstance(e.get("ellipsoid"), dict) or not isinstance(e["ellipsoid"].get("csv"), str):
            return None
        path = self.dir / scenario / e["ellipsoid"]["csv"]
        problem = ellipsoid_file_problem(path)
        s = self.series(scenario, rid)
        if problem:
            self._problem(path, problem)
        if problem or s is None:
            return None
        ell = _read_ellipsoid(path)
        ell["speed"] = np.interp(ell["time"], s["time"], np.linalg.norm(s["v"], axis=1))
        ell.update(ell_analysis.orientation(ell["x"], ell["D"], e["target"]))
        return ell

    def stability(self, scenario: str) -> dict[str, dict] | None:
        """``<scenario>/stability.json`` by run id, or None (not computed, or damaged: recorded)."""
        path = self.dir / scenario / "stability.json"
        if not path.is_file():
            return None
        doc, problem = read_json(path)
        runs = doc.get("runs") if isinstance(doc, dict) else None
        if problem is None and not (isinstance(runs, list) and all(isinstance(r, dict) and "id" in r for r in runs)):
            problem = "not a stability file of `reacharm stability` (expected an object with 'runs', each with an 'id')"
        if problem:
            self._problem(path, problem)
            return None
        return {r["id"]: r for r in runs}

    def checks(self, number: int) -> list[dict]:
        """Every check and comparison of the paper scenarios whose claim or description names Fig. ``number``."""
        out = []
        for scenario in PAPER_SCENARIOS:
            s = self.summary(scenario)
            if s is None:
                continue
            for r in s["runs"]:
                for c in r.get("checks") or []:
                    if number in _figures_named(c.get("claim", "")):
                        out.append({"scenario": scenario, "run": r["id"], "source": c["source"], "text": c["claim"],
                                    "value": c.get("value"), "passed": c["passed"]})
            for c in s.get("comparisons") or []:
                if number in _figures_named(c.get("description", "")):
                    out.append({"scenario": scenario, "run": f"{c['less_run']} vs {c['than_run']}",
                                "source": c["source"], "text": c["description"],
                                "value": [c["less_value"], c["than_value"]], "passed": c["passed"]})
        return out

    # -- the FMU
    @property
    def me(self):
        if self._me is None:
            from ..engines.modelexchange import ModelExchange

            fmu = self._fmu
            if fmu is None:
                from ..engines import ArmModel

                fmu = ArmModel.default().path
            params = (self.summary(PAPER_SCENARIOS[0]) or {}).get("parameters") or {}
            self._me = ModelExchange(fmu, parameters=params, instance_name="reproduction")
        return self._me

    def geometry(self, theta) -> dict[str, np.ndarray]:
        """Joint positions (4, 2) and muscle attachment points (9, 2) from the FMU at joint angles ``theta``."""
        me = self.me
        names = ([f"joints[{i},{j}]" for i in range(1, 5) for j in (1, 2)]
                 + [f"{k}[{i},{j}]" for k in ("origin", "insertion") for i in range(1, 10) for j in (1, 2)])
        out = me.outputs(np.concatenate([theta, np.zeros(3)]), np.zeros(len(me.input_names)), names)
        v = np.array([out[n] for n in names])
        return {"joints": v[:8].reshape(4, 2), "origin": v[8:26].reshape(9, 2), "insertion": v[26:].reshape(9, 2)}

    def close(self):
        if self._me is not None:
            self._me.close()
            self._me = None


def _figures_named(text: str) -> set[int]:
    """The figure numbers a claim names: "Fig. 6", "Figs. 20-21", "Figs. 24, 26", "Figs. 17-18"."""
    out = set()
    for m in re.finditer(r"Figs?\.\s*(\d+(?:\s*(?:-|,|and)\s*\d+)*)", text):
        for part in re.split(r"\s*(?:,|and)\s*", m.group(1)):
            a, _, b = part.partition("-")
            out.update(range(int(a), int(b or a) + 1))
    return out


# ---------------------------------------------------------------------- helpers for claims
def _fmt(v, digits=2, scale=1.0) -> str:
    if v is None:
        return "not settled"
    return f"{v * scale:.{digits}f}"


def _verdict(ok: bool) -> str:
    return REPRODUCED if ok else NOT_REPRODUCED


def _about(value, paper: float) -> bool:
    return value is not None and abs(value - paper) <= TIME_RTOL * paper


def _sweep(R: Results, scenario: str, target: str, zeta: float = 0.0) -> dict[int, dict]:
    return {ke: R.metrics(scenario, run_id(target, ke, zeta)) for ke in KES}


def _reach(R: Results, scenario: str, rid: str) -> float:
    s = R.series(scenario, rid)
    return float(np.linalg.norm(np.asarray(R.entry(scenario, rid)["target"]) - s["x"][0]))


def _fastest(sweep: dict[int, dict], axis: str) -> tuple[int, float | None]:
    settled = {ke: m["settling_time_s"][axis] for ke, m in sweep.items() if m["settling_time_s"][axis] is not None}
    ke = min(settled, key=settled.get)
    return ke, settled[ke]


def _list(sweep: dict[int, dict], get, digits=2, scale=1.0) -> str:
    return ", ".join(f"{ke}: {_fmt(get(m), digits, scale)}" for ke, m in sweep.items())


def _monotone_decreasing(values: Sequence[float]) -> bool:
    return all(b < a for a, b in zip(values, values[1:]))


SHORT, MIDDLE, DAMPER, ALL = PAPER_SCENARIOS


# ---------------------------------------------------------------------- Figs. 2-3: the muscle model
def _fig2_data(R: Results):
    from ..analysis import muscle

    b = muscle.rate_constant(R.me)
    vm = np.linspace(-b, b, 81)
    fv = muscle.force_velocity(R.me, [5.0, 10.0, 20.0, 40.0], vm)
    return b, vm, fv


def _draw_fig2(R: Results, path: Path):
    b, vm, fv = _fig2_data(R)
    pf.force_velocity(path, fv["vm"], fv["abar"], fv["F"], b,
                      "Fig. 2 (ours): force-velocity curve of Eq. (12), muscle 1, from the FMU")


def _claims_fig2(R: Results) -> list[Claim]:
    from ..analysis import muscle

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
              _verdict(decreasing), "evaluated on the FMU's output F over -b <= v_m <= b"),
        Claim("A skeletal muscle exerts more tensile force in the lengthening phase than in the shortening phase "
              "(Mashima et al. 1972).",
              f"F(-b/2) / F(+b/2) = {half[0] / half[2]:.2f} at abar = 20 N",
              _verdict(half[0] > half[2])),
        Claim("0 < p <= 1 as long as the contractile velocity is bounded.",
              f"p from {p.min():.3f} (|v_m| = b) to {p.max():.3f} (v_m = 0)",
              _verdict(bool(p.min() > 0 and p.max() <= 1 + 1e-12))),
    ]


def _fig3_data(R: Results):
    from ..analysis import muscle

    return muscle.saturation(R.me, np.linspace(-20.0, 20.0, 81))


def _draw_fig3(R: Results, path: Path):
    s = _fig3_data(R)
    pf.saturation(path, s["abar"], s["F"], "Fig. 3 (ours): saturation of the input, muscle 1, from the FMU")


def _claims_fig3(R: Results) -> list[Claim]:
    s = _fig3_data(R)
    dev = float(np.max(np.abs(s["F"] - np.maximum(s["abar"], 0.0))))
    neg = s["abar"] < 0
    c0_only = bool(np.allclose(s["damping"][neg], s["damping"][neg][0]))
    return [Claim("The control signal abar is a saturated function that keeps a semi-positive value, so that "
                  "A(abar) is positive semi-definite.",
                  f"muscle force at rest against max(0, abar) for -20 <= abar <= 20 N: largest difference "
                  f"{dev:.1e} N; damping for abar < 0: {s['damping'][neg][0]:.3f} N s/m (c0 alone: "
                  f"{'yes' if c0_only else 'no'})",
                  _verdict(dev < 1e-9 and c0_only))]


# ---------------------------------------------------------------------- stick figures
STICK_TIMES = (0.0, 0.2, 0.4, 0.7, 1.0, 1.5)


def _draw_stick(scenario: str, rid: str, title: str):
    def draw(R: Results, path: Path):
        s = R.series(scenario, rid)
        t = s["time"]
        instants = [x for x in STICK_TIMES if x < t[-1]] + [float(t[-1])]
        snaps = []
        for ti in instants:
            i = int(np.argmin(np.abs(t - ti)))
            snaps.append({"time": float(t[i]), **R.geometry(s["theta"][i])})
        pf.stick_figure(path, s["x"], R.entry(scenario, rid)["target"], snaps, title)
    return draw


def _claims_fig4(R: Results) -> list[Claim]:
    m5, m25 = R.metrics(SHORT, run_id("short", 5, 0)), R.metrics(SHORT, run_id("short", 25, 0))
    reach = _reach(R, SHORT, run_id("short", 5, 0))
    d5, d25 = m5["max_path_deviation_m"], m25["max_path_deviation_m"]
    return [
        Claim("The end-point trajectory moves along a very winding path ...",
              f"largest perpendicular deviation from the straight line {d5 * 1e3:.1f} mm "
              f"({d5 / reach:.0%} of the {reach * 1e3:.0f} mm reach; ke = 25: {d25 * 1e3:.1f} mm); overshoot "
              f"{m5['overshoot_m'] * 1e3:.1f} mm past the target",
              _verdict(d5 > 2 * d25 and d5 > 0.15 * reach)),
        Claim("... even though it converges to the desired point.",
              f"final error {m5['final_error_m'] * 1e3:.2f} mm at t = 6 s", _verdict(m5["final_error_m"] < 2e-3)),
    ]


def _claims_fig5(R: Results) -> list[Claim]:
    m = R.metrics(SHORT, run_id("short", 25, 0))
    reach = _reach(R, SHORT, run_id("short", 25, 0))
    d = m["max_path_deviation_m"]
    return [
        Claim("In contrast to Fig. 4, the end point converges to the desired point smoothly ...",
              f"{m['speed_peaks']} speed peak, overshoot {m['overshoot_m'] * 1e3:.1f} mm, final error "
              f"{m['final_error_m'] * 1e3:.2f} mm", _verdict(m["speed_peaks"] == 1 and m["final_error_m"] < 2e-3)),
        Claim("... and its trajectory is close to a straight line.",
              f"largest perpendicular deviation {d * 1e3:.1f} mm ({d / reach:.1%} of the reach), on the right "
              f"of the line", _verdict(d < STRAIGHT_FRACTION * reach)),
    ]


def _claims_fig10(R: Results) -> list[Claim]:
    m = R.metrics(MIDDLE, run_id("middle", 5, 0))
    short = R.metrics(SHORT, run_id("short", 5, 0))
    wrist = m["final_wrist_angle_deg"]
    return [
        Claim("The trajectory of the end point is not smooth and describes a more winding route than that of the "
              "short-range reaching.",
              f"deviation {m['max_path_deviation_m'] * 1e3:.1f} mm (short range, ke = 5: "
              f"{short['max_path_deviation_m'] * 1e3:.1f} mm); {m['speed_peaks']} speed peaks",
              _verdict(m["max_path_deviation_m"] > short["max_path_deviation_m"] and m["speed_peaks"] > 1)),
        Claim("The final posture of the arm seems to be impossible for a real human.",
              f"final wrist angle {wrist:.1f} deg (start: 30 deg): the hand is folded back",
              _verdict(abs(wrist) > WRIST_RANGE_DEG),
              f"a human wrist flexes and extends by less than about {WRIST_RANGE_DEG:g} deg; the model has no "
              f"joint limits"),
    ]


def _claims_fig11(R: Results) -> list[Claim]:
    m = R.metrics(MIDDLE, run_id("middle", 25, 0))
    reach = _reach(R, MIDDLE, run_id("middle", 25, 0))
    d = m["max_path_deviation_m"]
    return [
        Claim("The end point converges to the desired point smoothly ...",
              f"{m['speed_peaks']} speed peak, no overshoot ({m['overshoot_m'] * 1e3:.1f} mm), final error "
              f"{m['final_error_m'] * 1e3:.2f} mm at 8 s", _verdict(m["speed_peaks"] == 1 and m["final_error_m"] < 2e-3)),
        Claim("... and its trajectory becomes a quasi-straight line even though ||dx|| <= 0.6 m.",
              f"deviation {d * 1e3:.1f} mm over a {reach * 1e3:.0f} mm reach ({d / reach:.1%})",
              _verdict(d < STRAIGHT_FRACTION * reach)),
    ]


def _claims_fig20(R: Results) -> list[Claim]:
    md, ms = R.metrics(DAMPER, run_id("middle", 5, 1)), R.metrics(DAMPER, run_id("middle", 25, 0))
    wd, ws = md["final_wrist_angle_deg"], ms["final_wrist_angle_deg"]
    return [
        Claim("With the virtual spring-damper (ke = 5, zeta = 1) the end point converges to the desired point "
              "smoothly.",
              f"{md['speed_peaks']} speed peak, final error {md['final_error_m'] * 1e3:.2f} mm, overshoot "
              f"{md['overshoot_m'] * 1e3:.1f} mm", _verdict(md["speed_peaks"] == 1 and md["final_error_m"] < 2e-3)),
        Claim("The final orientation of the wrist joint with the virtual spring-damper is more natural than "
              "without one (Fig. 21).",
              f"final wrist angle {wd:.1f} deg with the damper, {ws:.1f} deg without (30 deg at the start)",
              _verdict(abs(wd) < abs(ws)),
              "'more natural' read as less bent from a straight wrist; both lie within a human wrist's range"),
    ]


def _claims_fig21(R: Results) -> list[Claim]:
    m = R.metrics(DAMPER, run_id("middle", 25, 0))
    return [Claim("With only the virtual spring (ke = 25, zeta = 0) the end point converges to the desired point "
                  "smoothly.",
                  f"{m['speed_peaks']} speed peak, final error {m['final_error_m'] * 1e3:.2f} mm at 8 s",
                  _verdict(m["speed_peaks"] == 1 and m["final_error_m"] < 2e-3))]


# ---------------------------------------------------------------------- sweeps (Figs. 6-9, 12-15)
def _draw_paths(scenario: str, target: str, title: str):
    def draw(R: Results, path: Path):
        runs = [(f"ke = {ke}", R.series(scenario, run_id(target, ke, 0))["x"]) for ke in KES]
        t = R.entry(scenario, run_id(target, 5, 0))["target"]
        pf.paths(path, runs, runs[0][1][0], {target: t}, title)
    return draw


def _draw_sweep_curves(scenario: str, target: str, what: str, title: str):
    def draw(R: Results, path: Path):
        runs, marks = [], []
        hline = None
        for ke in KES:
            rid = run_id(target, ke, 0)
            s = R.series(scenario, rid)
            m = R.metrics(scenario, rid)
            if what == "speed":
                y, mark, ylabel = np.linalg.norm(s["v"], axis=1), m["speed_settling_time_s"], "end-point speed |v| [m/s]"
            else:
                axis = 0 if what == "x" else 1
                y, mark = s["x"][:, axis], m["settling_time_s"][what]
                ylabel, hline = f"end-point {what} [m]", R.entry(scenario, rid)["target"][axis]
            runs.append((f"ke = {ke}", s["time"], y))
            marks.append(mark)
        pf.curves(path, runs, ylabel, title + "\n(dots: settling time, docs/model.md)", hline=hline, marks=marks)
    return draw


def _claims_fig6(R: Results) -> list[Claim]:
    sw = _sweep(R, SHORT, "short")
    dev = [sw[ke]["max_path_deviation_m"] for ke in KES]
    best = KES[int(np.argmin(dev))]
    sides = ", ".join(f"{ke}: {sw[ke]['path_deviation_m']['left'] * 1e3:.1f} / {sw[ke]['path_deviation_m']['right'] * 1e3:.1f}"
                      for ke in KES)
    return [
        Claim("These trajectories are made close to a straight line by increasing ke (from 5 to 15).",
              f"largest perpendicular deviation [mm] by ke: {_list(sw, lambda m: m['max_path_deviation_m'], 1, 1e3)}",
              _verdict(_monotone_decreasing(dev[:3]))),
        Claim("... and on up to ke = 30.",
              f"straightest at ke = {best}; left / right of the line [mm] by ke: {sides}",
              _verdict(_monotone_decreasing(dev)),
              "above ke = 15 the path bends to the other side of the line and deviates again"
              if not _monotone_decreasing(dev) else ""),
    ]


def _claims_fig7(R: Results) -> list[Claim]:
    sw = _sweep(R, SHORT, "short")
    peaks = [sw[ke]["peak_speed_mps"] for ke in KES]
    single = all(sw[ke]["speed_peaks"] == 1 for ke in KES)
    return [Claim("The velocity profiles are made smooth by increasing ke.",
                  f"peak speed [m/s] by ke: {_list(sw, lambda m: m['peak_speed_mps'])}; speed peaks: "
                  f"{_list(sw, lambda m: m['speed_peaks'], 0)}",
                  _verdict(_monotone_decreasing(peaks)),
                  "the profiles flatten as ke grows; every one is a single bell already at ke = 5, so the "
                  "smoothing shows as flattening only" if single else "")]


def _claims_settling(scenario: str, target: str, axis: str, paper_ke: int, paper_s: float):
    def claims(R: Results) -> list[Claim]:
        sw = _sweep(R, scenario, target)
        ke, ts = _fastest(sw, axis)
        at = sw[paper_ke]["settling_time_s"][axis]
        return [
            Claim(f"The shortest settling time of the end-point {axis}-position is at ke = {paper_ke}.",
                  f"settling time of {axis} [s] by ke: {_list(sw, lambda m: m['settling_time_s'][axis])}; "
                  f"fastest at ke = {ke}", _verdict(ke == paper_ke),
                  "" if ke == paper_ke else "the muscles' damping grows with abar (Eq. 13): at large ke the end "
                                            "point creeps into the band"),
            Claim(f"... and it is about {paper_s:g} s.",
                  f"ke = {paper_ke}: {_fmt(at)} s (fastest, ke = {ke}: {_fmt(ts)} s)",
                  _verdict(_about(at, paper_s)),
                  "the paper states no settling criterion; ours is the last exit from max(2 % of the "
                  "displacement, 1 mm)"),
        ]
    return claims


def _claims_fig12(R: Results) -> list[Claim]:
    sw = _sweep(R, MIDDLE, "middle")
    dev = [sw[ke]["max_path_deviation_m"] for ke in KES]
    peaks = [sw[ke]["speed_peaks"] for ke in KES]
    return [Claim("Like the short-range movements, the end-point trajectories become smooth and close to "
                  "straight lines as ke increases.",
                  f"deviation [mm] by ke: {_list(sw, lambda m: m['max_path_deviation_m'], 1, 1e3)}; speed peaks: "
                  f"{_list(sw, lambda m: m['speed_peaks'], 0)}",
                  _verdict(_monotone_decreasing(dev) and all(b <= a for a, b in zip(peaks, peaks[1:]))))]


def _claims_fig13(R: Results) -> list[Claim]:
    sw = _sweep(R, MIDDLE, "middle")
    slow = [sw[5], sw[10]]
    fast = [sw[25], sw[30]]
    ts = lambda m: m["speed_settling_time_s"]  # noqa: E731
    return [
        Claim("The velocity profiles when ke = 5 and ke = 10 are oscillatory ...",
              f"speed peaks: ke = 5: {sw[5]['speed_peaks']}, ke = 10: {sw[10]['speed_peaks']}",
              _verdict(all(m["speed_peaks"] > 1 for m in slow))),
        Claim("... and each settling time is more than 3.0 s.",
              f"speed settling time (|v| below 2 % of its peak for good): ke = 5: {_fmt(ts(sw[5]))} s, "
              f"ke = 10: {_fmt(ts(sw[10]))} s (position, 2 % bands, x / y: "
              f"{_fmt(sw[5]['settling_time_s']['x'])} / {_fmt(sw[5]['settling_time_s']['y'])} s and "
              f"{_fmt(sw[10]['settling_time_s']['x'])} / {_fmt(sw[10]['settling_time_s']['y'])} s)",
              _verdict(all(ts(m) is None or ts(m) > 3.0 for m in slow)),
              "just under 3 s by the speed; the paper's criterion is not stated"),
        Claim("Those with ke = 25 and ke = 30 are smooth ...",
              f"speed peaks: ke = 25: {sw[25]['speed_peaks']}, ke = 30: {sw[30]['speed_peaks']}",
              _verdict(all(m["speed_peaks"] == 1 for m in fast))),
        Claim("... and each settling time is about 1.5 s.",
              f"speed settling time: ke = 25: {_fmt(ts(sw[25]))} s, ke = 30: {_fmt(ts(sw[30]))} s",
              _verdict(all(_about(ts(m), 1.5) for m in fast)),
              "ke = 30 settles later: the muscles' damping grows with ke and the end point creeps in"),
    ]


# ---------------------------------------------------------------------- Figs. 16-19: ellipsoid, spring-damper
def _draw_fig16(R: Results, path: Path):
    rid = run_id("middle", 25, 0)
    ell = R.ellipsoid(MIDDLE, rid)
    i = int(np.argmax(ell["speed"]))
    s = R.series(MIDDLE, rid)
    j = int(np.argmin(np.abs(s["time"] - ell["time"][i])))
    pf.ellipse_schematic(path, R.geometry(s["theta"][j])["joints"], ell["D"][i],
                         f"Fig. 16 (ours): damping ellipse, ke = 25, t = {ell['time'][i]:.2f} s")


def _claims_illustration(what: str):
    def claims(R: Results) -> list[Claim]:
        return [Claim(f"An illustration of {what}; no measurable statement.", "-", NOT_COMPARABLE,
                      "a schematic: ours is drawn from one of our runs for orientation only")]
    return claims


def _draw_ellipses(rid: str, title: str, shared: dict):
    def draw(R: Results, path: Path):
        ell = R.ellipsoid(MIDDLE, rid)
        # both figures at the scale of ke = 25, so that their sizes compare (Fig. 18: "relatively small")
        if "scale" not in shared:
            ref = R.ellipsoid(MIDDLE, run_id("middle", 25, 0))
            ext = max(float(np.ptp(ref["x"][:, 0])), float(np.ptp(ref["x"][:, 1])))
            shared["scale"] = 0.08 * ext / float(np.max(ref["major"]))
        pf.ellipses_on_path(path, ell["x"], ell["major"], ell["minor"], ell["angle_rad"],
                            R.entry(MIDDLE, rid)["target"], title, scale=shared["scale"])
    return draw


def _moving(ell) -> np.ndarray:
    return ell["speed"] >= ell_analysis.MOVING_FRACTION * ell["speed"].max()


def _claims_fig17(R: Results) -> list[Claim]:
    e25, e5 = R.ellipsoid(MIDDLE, run_id("middle", 25, 0)), R.ellipsoid(MIDDLE, run_id("middle", 5, 0))
    mv25, mv5 = _moving(e25), _moving(e5)
    sh25, sh5 = np.median(e25["angle_to_shoulder_deg"][mv25]), np.median(e5["angle_to_shoulder_deg"][mv5])
    tg25 = np.median(e25["angle_minor_to_target_deg"][mv25])
    i = int(np.argmax(e25["speed"]))
    size = (e25["major"][0], e25["major"][i], e25["major"][-1])
    return [
        Claim("With a suitable internal force (ke = 25) the long axis of the damping ellipsoid turns on the "
              "shoulder during movements.",
              f"median angle between the long axis and the line to the shoulder while moving: {sh25:.1f} deg "
              f"(ke = 5: {sh5:.1f} deg)", _verdict(sh25 < AXIS_ALIGNED_DEG and sh25 < sh5)),
        Claim("Therefore the short axis turns on the desired point, and the damping at the end point is relatively "
              "small in the direction of the desired point.",
              f"median angle between the short axis and the line to the target while moving: {tg25:.1f} deg",
              _verdict(tg25 < AXIS_ALIGNED_DEG),
              "the target does not lie opposite the shoulder, so a long axis near the shoulder line leaves the "
              "short axis 30-40 deg off the target line" if tg25 >= AXIS_ALIGNED_DEG else ""),
        Claim("At the beginning the ellipsoid is relatively large, it becomes gradually small as the end-point "
              "velocity increases, and finally it becomes large again.",
              f"long semi-axis {size[0]:.2f} N s/m at the start, {size[1]:.2f} at peak speed, {size[2]:.2f} at the "
              f"end", _verdict(size[1] < size[0] and size[2] > size[1]),
              "ours grows through the movement: D scales with the activation abar (A in Eq. 41), which rises as "
              "the spring term and the internal forces build up" if not size[1] < size[0] else ""),
    ]


def _claims_fig18(R: Results) -> list[Claim]:
    e25, e5 = R.ellipsoid(MIDDLE, run_id("middle", 25, 0)), R.ellipsoid(MIDDLE, run_id("middle", 5, 0))
    e10 = R.ellipsoid(MIDDLE, run_id("middle", 10, 0))
    peak = lambda e: float(e["major"][int(np.argmax(e["speed"]))])  # noqa: E731
    ratio = lambda e: float(np.median((e["major"] / e["minor"])[_moving(e)]))  # noqa: E731
    return [
        Claim("With an unsuitable internal force (ke = 5) the damping ellipsoid is relatively small ...",
              f"long semi-axis at peak speed {peak(e5):.2f} N s/m (ke = 10: {peak(e10):.2f}; ke = 25: "
              f"{peak(e25):.2f})", _verdict(peak(e5) < 0.5 * peak(e25))),
        Claim("... the long and short axes of the ellipsoid are nearly equal.",
              f"median axis ratio while moving {ratio(e5):.2f} (ke = 10: {ratio(e10):.2f}; ke = 25: {ratio(e25):.2f})",
              _verdict(ratio(e5) < 1.5 and ratio(e5) < ratio(e25)),
              "ours is the most elongated of the three"),
    ]


def _draw_fig19(R: Results, path: Path):
    rid = run_id("middle", 5, 1)
    s = R.series(DAMPER, rid)
    pf.spring_damper(path, R.geometry(s["theta"][0])["joints"], R.entry(DAMPER, rid)["target"],
                     "Fig. 19 (ours): virtual spring-damper")


# ---------------------------------------------------------------------- Figs. 22-27: Section 6
def _draw_forces(rid: str, title: str):
    def draw(R: Results, path: Path):
        s = R.series(DAMPER, rid)
        runs = [(pf.MUSCLES[m], s["time"], s["F"][:, m]) for m in range(9)]
        pf.curves(path, runs, "muscle force F [N]", title, colors=pf.MUSCLE_COLORS, legend_title="muscle")
    return draw


def _claims_forces(R: Results) -> list[Claim]:
    d, s = R.series(DAMPER, run_id("middle", 5, 1)), R.series(DAMPER, run_id("middle", 25, 0))
    md, ms = R.metrics(DAMPER, run_id("middle", 5, 1)), R.metrics(DAMPER, run_id("middle", 25, 0))
    same = R.metrics(DAMPER, run_id("middle", 25, 1))["max_force_N"]
    return [Claim("The output forces with a virtual spring-damper are obviously reduced compared with those "
                  "without one, even though both end points converge smoothly.",
                  f"largest force {md['max_force_N']:.1f} N against {ms['max_force_N']:.1f} N; mean force "
                  f"{float(d['F'].mean()):.1f} N against {float(s['F'].mean()):.1f} N",
                  _verdict(md["max_force_N"] < 0.75 * ms["max_force_N"]),
                  f"the reduction comes with Table 4's smaller ke (5 against 25); at the same ke = 25 the damper "
                  f"changes the largest force only to {same:.1f} N")]


def _draw_all_paths(zeta: float, title: str):
    def draw(R: Results, path: Path):
        ke = 5 if zeta else 25
        runs = [(t, R.series(ALL, run_id(t, ke, zeta))["x"]) for t in RING]
        targets = {t: R.entry(ALL, run_id(t, ke, zeta))["target"] for t in RING}
        pf.paths(path, runs, runs[0][1][0], targets, title)
    return draw


def _draw_all_speeds(zeta: float, title: str):
    def draw(R: Results, path: Path):
        ke = 5 if zeta else 25
        runs = [(t, R.series(ALL, run_id(t, ke, zeta))["time"],
                 np.linalg.norm(R.series(ALL, run_id(t, ke, zeta))["v"], axis=1)) for t in RING]
        pf.curves(path, runs, "end-point speed |v| [m/s]", title)
    return draw


def _ring(R: Results, zeta: float) -> dict[str, dict]:
    return {t: R.metrics(ALL, run_id(t, 5 if zeta else 25, zeta)) for t in RING}


def _settle(m) -> float | None:
    ts = m["settling_time_s"]
    return None if ts["x"] is None or ts["y"] is None else max(ts["x"], ts["y"])


def _claims_fig24(R: Results) -> list[Claim]:
    d, s = _ring(R, 1), _ring(R, 0)
    settled_d = [_settle(m) for m in d.values()]
    settled_s = [_settle(m) for m in s.values()]
    unsettled_s = [t for t, v in zip(RING, settled_s) if v is None]
    over = ", ".join(f"{t}: {s[t]['overshoot_m'] * 1e3:.1f} -> {d[t]['overshoot_m'] * 1e3:.1f}" for t in RING)
    reduced = all(d[t]["overshoot_m"] < 0.5 * s[t]["overshoot_m"] for t in RING if s[t]["overshoot_m"] > 5e-3)
    return [
        Claim("The excessive overshoot (of F, G, H without the damper) can be reduced by introducing a virtual "
              "damper.",
              f"overshoot without -> with the damper [mm]: {over}",
              _verdict(reduced),
              "the damper removes the overshoot where the spring alone overshoots (E, F), but adds some at D "
              "(and A, C)"),
        Claim("Conclusion: with the damper the heterogeneity of convergence depending on the desired position is "
              "reduced.",
              f"settling (later of x and y) with the damper: all 8 within {max(settled_d):.2f} s (from "
              f"{min(settled_d):.2f} s); without: {8 - len(unsettled_s)} of 8 settle, "
              f"{', '.join(unsettled_s) or 'none'} not within 6 s",
              _verdict(all(v is not None for v in settled_d) and len(unsettled_s) > 0)),
    ]


def _claims_fig25(R: Results) -> list[Claim]:
    s = _ring(R, 0)
    over = ", ".join(f"{t}: {s[t]['overshoot_m'] * 1e3:.1f} mm" for t in "FGH")
    err = ", ".join(f"{t}: {s[t]['final_error_m'] * 1e3:.1f} mm" for t in "FGH")
    return [Claim("When the desired position is in the extension direction from the initial position (F, G, H) "
                  "there is excessive overshoot, which depends on the configuration of the muscles.",
                  f"overshoot {over} (E, not an extension target: {s['E']['overshoot_m'] * 1e3:.1f} mm); error "
                  f"left at 6 s {err}",
                  _verdict(all(s[t]["overshoot_m"] > 5e-3 for t in "FGH")),
                  "only F overshoots; G and H creep toward the target instead and have not arrived by 6 s "
                  "(our targets A..H are a 0.1 m ring around the start; the paper does not give its targets)")]


def _claims_fig26(R: Results) -> list[Claim]:
    d, s = _ring(R, 1), _ring(R, 0)
    pk = lambda ms: ", ".join(f"{t}: {ms[t]['speed_peaks']}" for t in RING)  # noqa: E731
    total_d, total_s = sum(m["speed_peaks"] for m in d.values()), sum(m["speed_peaks"] for m in s.values())
    more = [t for t in RING if d[t]["speed_peaks"] > s[t]["speed_peaks"]]
    return [
        Claim("The velocity profiles become more smooth when a virtual spring-damper is used.",
              f"speed peaks with the damper {pk(d)} (total {total_d}); without {pk(s)} (total {total_s})",
              _verdict(total_d < total_s),
              f"in total; {', '.join(more)} gain a second peak with the damper" if more else ""),
        Claim("In particular for F, G, H the oscillation is decreased.",
              f"speed peaks F, G, H: {s['F']['speed_peaks']}, {s['G']['speed_peaks']}, {s['H']['speed_peaks']} "
              f"without -> {d['F']['speed_peaks']}, {d['G']['speed_peaks']}, {d['H']['speed_peaks']} with the damper",
              _verdict(all(d[t]["speed_peaks"] < s[t]["speed_peaks"] for t in "FGH"))),
    ]


def _claims_fig27(R: Results) -> list[Claim]:
    s = _ring(R, 0)
    return [Claim("Without the damper the velocities of F, G, H oscillate (the oscillation Fig. 26 removes).",
                  f"speed peaks F, G, H: {s['F']['speed_peaks']}, {s['G']['speed_peaks']}, {s['H']['speed_peaks']}; "
                  f"A..E: {', '.join(str(s[t]['speed_peaks']) for t in 'ABCDE')}",
                  _verdict(all(s[t]["speed_peaks"] > 2 for t in "FGH")))]


# ---------------------------------------------------------------------- the figures
_SHARED_SCALE: dict = {}

FIGURES = [
    Figure(2, "Force-velocity curve of the modified Hill's muscle property model, which is expressed by Equation (12).",
           _draw_fig2, _claims_fig2, "the plant FMU: muscle 1 at the start posture"),
    Figure(3, "Saturated function of the input abar.", _draw_fig3, _claims_fig3,
           "the plant FMU: muscle 1 at rest"),
    Figure(4, "Short-range reaching movement with k = 10.0 and ke = 5.0.",
           _draw_stick(SHORT, run_id("short", 5, 0), "Fig. 4 (ours): short range, k = 10, ke = 5"),
           _claims_fig4, "paper_short_range, ke = 5"),
    Figure(5, "Short-range reaching movement with k = 10.0 and ke = 25.0.",
           _draw_stick(SHORT, run_id("short", 25, 0), "Fig. 5 (ours): short range, k = 10, ke = 25"),
           _claims_fig5, "paper_short_range, ke = 25"),
    Figure(6, "Trajectories of the end-point position of short-range reaching movements with k = 10.0.",
           _draw_paths(SHORT, "short", "Fig. 6 (ours): short range, k = 10, ke = 5 ... 30"), _claims_fig6,
           "paper_short_range, ke = 5 ... 30"),
    Figure(7, "Transient responses of the end-point velocity of short-range reaching movements with k = 10.0.",
           _draw_sweep_curves(SHORT, "short", "speed", "Fig. 7 (ours): short range, |v|"), _claims_fig7,
           "paper_short_range"),
    Figure(8, "Transient responses of the end-point x-position of short-range reaching movements with k = 10.0.",
           _draw_sweep_curves(SHORT, "short", "x", "Fig. 8 (ours): short range, x(t)"),
           _claims_settling(SHORT, "short", "x", 30, 1.5), "paper_short_range"),
    Figure(9, "Transient responses of the end-point y-position of short-range reaching movements with k = 10.0.",
           _draw_sweep_curves(SHORT, "short", "y", "Fig. 9 (ours): short range, y(t)"),
           _claims_settling(SHORT, "short", "y", 20, 2.0), "paper_short_range"),
    Figure(10, "Middle-range reaching movement with k = 10.0 and ke = 5.0.",
           _draw_stick(MIDDLE, run_id("middle", 5, 0), "Fig. 10 (ours): middle range, k = 10, ke = 5"),
           _claims_fig10, "paper_middle_range, ke = 5"),
    Figure(11, "Middle-range reaching movement with k = 10.0 and ke = 25.0.",
           _draw_stick(MIDDLE, run_id("middle", 25, 0), "Fig. 11 (ours): middle range, k = 10, ke = 25"),
           _claims_fig11, "paper_middle_range, ke = 25"),
    Figure(12, "Trajectories of the end-point position of middle-range reaching movements with k = 10.0.",
           _draw_paths(MIDDLE, "middle", "Fig. 12 (ours): middle range, k = 10, ke = 5 ... 30"), _claims_fig12,
           "paper_middle_range, ke = 5 ... 30"),
    Figure(13, "Transient responses of the end-point velocity of middle-range reaching movements with k = 10.0.",
           _draw_sweep_curves(MIDDLE, "middle", "speed", "Fig. 13 (ours): middle range, |v|"), _claims_fig13,
           "paper_middle_range"),
    Figure(14, "Transient response of the end-point x-position of middle-range reaching movements with k = 10.0.",
           _draw_sweep_curves(MIDDLE, "middle", "x", "Fig. 14 (ours): middle range, x(t)"),
           _claims_settling(MIDDLE, "middle", "x", 15, 2.0), "paper_middle_range"),
    Figure(15, "Transient response of the end-point y-position of middle-range reaching movements with k = 10.0.",
           _draw_sweep_curves(MIDDLE, "middle", "y", "Fig. 15 (ours): middle range, y(t)"),
           _claims_settling(MIDDLE, "middle", "y", 25, 2.0), "paper_middle_range"),
    Figure(16, "Dynamic damping ellipsoid at the end point.", _draw_fig16,
           _claims_illustration("the damping ellipsoid at the end point"),
           "paper_middle_range, ke = 25, at peak speed"),
    Figure(17, "Dynamic damping ellipsoid at the end point when k = 10.0 and ke = 25.0.",
           _draw_ellipses(run_id("middle", 25, 0), "Fig. 17 (ours): middle range, ke = 25", _SHARED_SCALE),
           _claims_fig17, "paper_middle_range, ke = 25 (D from the FMU, Eq. 41)"),
    Figure(18, "Dynamic damping ellipsoid at the end point when k = 10.0 and ke = 10.0.",
           _draw_ellipses(run_id("middle", 5, 0), "Fig. 18 (ours): middle range, ke = 5, at Fig. 17's scale",
                          _SHARED_SCALE),
           _claims_fig18, "paper_middle_range, ke = 5 (the text's value; the caption says ke = 10, whose numbers "
                          "are given beside)"),
    Figure(19, "Virtual spring-damper between the end point and the desired position.", _draw_fig19,
           _claims_illustration("the virtual spring-damper"), "paper_virtual_damper, middle range, start posture"),
    Figure(20, "Middle-range reaching movement with a virtual spring-damper when k = 10.0, ke = 5.0 and zeta = 1.0.",
           _draw_stick(DAMPER, run_id("middle", 5, 1), "Fig. 20 (ours): middle range, ke = 5, zeta = 1"),
           _claims_fig20, "paper_virtual_damper, Table 4"),
    Figure(21, "Middle-range reaching movement with only a virtual spring when k = 10.0, ke = 25.0 and zeta = 0.0.",
           _draw_stick(DAMPER, run_id("middle", 25, 0), "Fig. 21 (ours): middle range, ke = 25, zeta = 0"),
           _claims_fig21, "paper_virtual_damper, Table 4"),
    Figure(22, "Transient responses of the muscle's output forces of middle-range reaching with a virtual "
               "spring-damper.",
           _draw_forces(run_id("middle", 5, 1), "Fig. 22 (ours): muscle forces, ke = 5, zeta = 1"), _claims_forces,
           "paper_virtual_damper, Table 4"),
    Figure(23, "Transient responses of the muscle's output forces of middle-range reaching with only a virtual "
               "spring.",
           _draw_forces(run_id("middle", 25, 0), "Fig. 23 (ours): muscle forces, ke = 25, zeta = 0"), _claims_forces,
           "paper_virtual_damper, Table 4"),
    Figure(24, "End-point trajectories of all range-reaching movements with a virtual spring-damper.",
           _draw_all_paths(1.0, "Fig. 24 (ours): targets A..H, ke = 5, zeta = 1"), _claims_fig24,
           "all_range, ke = 5, zeta = 1"),
    Figure(25, "End-point trajectories of all range-reaching movements with only a virtual spring.",
           _draw_all_paths(0.0, "Fig. 25 (ours): targets A..H, ke = 25, zeta = 0"), _claims_fig25,
           "all_range, ke = 25, zeta = 0"),
    Figure(26, "End-point velocities of all range-reaching movements with a virtual spring-damper.",
           _draw_all_speeds(1.0, "Fig. 26 (ours): |v|, targets A..H, ke = 5, zeta = 1"), _claims_fig26,
           "all_range, ke = 5, zeta = 1"),
    Figure(27, "End-point velocities of all range-reaching movements with only a virtual spring.",
           _draw_all_speeds(0.0, "Fig. 27 (ours): |v|, targets A..H, ke = 25, zeta = 0"), _claims_fig27,
           "all_range, ke = 25, zeta = 0"),
]


# ---------------------------------------------------------------------- Section 3 (no figure)
def _section3(R: Results) -> tuple[list[Claim], list[dict]]:
    """Stability on the manifold from ``stability.json`` of every paper scenario that has one."""
    rows = []
    for scenario in PAPER_SCENARIOS:
        st = R.stability(scenario)
        if st is None:
            continue
        for rid, e in st.items():
            rows.append({"scenario": scenario, **e})
    if not rows:
        return [Claim("Section 3: the closed loop is stable on the self-motion manifold.", "-", NOT_COMPARABLE,
                      "no stability.json: run `reacharm stability` on the paper scenarios")], []
    ok = [r for r in rows if r["status"] == "ok"]
    stable = [r for r in ok if r["stable_on_manifold"]]
    mono = [r for r in ok if r["monitors"]["energy_monotone"]["value"]]
    feas = [r for r in ok if r["feasibility"].get("feasible")]
    eq38 = [r for r in feas if (r["feasibility"].get("eq38") or {}).get("rate_per_s") is not None
            and r["feasibility"]["eq38"]["rate_per_s"] >= r["feasibility"]["gamma_per_s"]]
    kept = [r for r in ok if r["prediction"]["model"] == "branch" and r["prediction"]["steady"]]
    worst = max((abs(r["prediction"]["relative_error"]) for r in kept), default=None)
    gam = [r["feasibility"]["gamma_per_s"] for r in feas]
    claims = [
        Claim("The end point converges: dx -> 0 and theta_dot -> 0; the rest states form the self-motion manifold, "
              "on which the equilibrium is stable (Definitions 1-2).",
              f"{len(stable)} of {len(rows)} runs stable on the manifold (one zero eigenvalue along null(J), the "
              f"others with Re < 0)", _verdict(len(stable) == len(rows))),
        Claim("E(t) of Eq. (19) does not increase (passivity, Eq. 18-20).",
              f"{len(mono)} of {len(ok)} runs: E never increases over a step without saturation",
              _verdict(len(mono) == len(ok))),
        Claim("k, beta, gamma and ke can be chosen to satisfy Eq. (33)-(35); then V(t) <= exp(-gamma t) V(0) "
              "(Eq. 38).",
              f"feasible in {len(feas)} of {len(ok)} runs (gamma {min(gam):.2g} ... {max(gam):.2g} 1/s on the "
              f"unsaturated tail); the measured V decays at least at gamma in {len(eq38)} of {len(feas)}"
              if feas else "infeasible in every run",
              _verdict(len(feas) == len(ok) and len(eq38) == len(feas)),
              "zeta0 of Eq. (32) measured along each run; h of Eq. (24) re-derived from Eq. (21)-(23), the printed "
              "one has lost a dot (reacharm.analysis.feasibility)"),
        Claim("(Ours, MODEL_NOTES) Near rest the closed loop is piecewise linear; the branch the motion stays in "
              "predicts its decay.",
              f"{len(kept)} runs keep one sign pattern with one mode left; their branch matches the nonlinear decay "
              f"within {worst * 100:.2f} %" if kept else "no run keeps one sign pattern",
              _verdict(bool(kept) and worst < 0.01)),
    ]
    return claims, rows


# ---------------------------------------------------------------------- the page
_CSS = """
body { font-family: sans-serif; margin: 2em auto; color: #222; max-width: 1100px; line-height: 1.35; }
h2 { border-top: 1px solid #ccc; padding-top: 0.8em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.6em 0 1em; font-size: 0.86em; width: 100%; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.45em; text-align: left; vertical-align: top; }
th { background: #eee; }
.reproduced { color: #176a1d; font-weight: bold; } .not { color: #b00020; font-weight: bold; }
.partly { color: #a15c00; font-weight: bold; } .nc { color: #555; font-weight: bold; }
.caption { font-style: italic; } .note { color: #555; font-size: 0.85em; }
img { max-width: 560px; border: 1px solid #ddd; }
"""


def _cls(verdict: str) -> str:
    return {REPRODUCED: "reproduced", NOT_REPRODUCED: "not", NOT_COMPARABLE: "nc"}.get(verdict, "partly")


def _v(verdict: str) -> str:
    return f'<span class="{_cls(verdict)}">{html.escape(verdict)}</span>'


def _claims_table(claims: Sequence[Claim]) -> str:
    rows = "".join(f"<tr><td>{html.escape(c.text)}</td><td>{html.escape(c.numbers)}</td><td>{_v(c.verdict)}</td>"
                   f"<td>{html.escape(c.reason)}</td></tr>" for c in claims)
    return ("<table><tr><th>the paper's claim</th><th>our numbers</th><th>verdict</th><th>reason</th></tr>"
            f"{rows}</table>")


def _checks_html(checks: Sequence[dict]) -> str:
    if not checks:
        return '<p class="note">No scenario check holds this figure\'s claims.</p>'
    def val(v):
        if isinstance(v, list):
            return " vs ".join("-" if x is None else f"{x:.4g}" for x in v)
        return "-" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))
    items = "".join(f"<li><code>{html.escape(c['scenario'])} {html.escape(c['source'])}</code> "
                    f"({html.escape(c['run'])}): {html.escape(c['text'])}: value {html.escape(val(c['value']))}, "
                    f"{'pass' if c['passed'] else '<b>FAIL</b>'}</li>" for c in checks)
    return f'<p class="note">Scenario checks holding these numbers (they fail the tests if a change breaks them):</p><ul class="note">{items}</ul>'


def evaluate(R: Results) -> list[Figure]:
    """Every figure's claims evaluated on ``R`` (:attr:`Figure.evaluated`)."""
    for f in FIGURES:
        f.evaluated = f.claims(R)
    return FIGURES


def _stability_table(rows: Sequence[dict]) -> str:
    head = ("scenario", "run", "stable", "predicted by", "predicted [1/s]", "nonlinear [1/s]", "error",
            "steady decay", "averaged [1/s]", "run end to eq. [deg]", "gamma Eq. 33-35 [1/s]", "V decay [1/s]")
    out = ["<table><tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr>"]
    for r in rows:
        if r["status"] != "ok":
            out.append(f"<tr><td>{r['scenario']}</td><td>{html.escape(r['id'])}</td><td colspan=10>"
                       f"{html.escape(r['status'])}: {html.escape(str(r.get('error')))}</td></tr>")
            continue
        p, c, f = r["prediction"], r["comparison"], r["feasibility"]
        num = lambda v, d=4: "-" if v is None else f"{v:.{d}f}"  # noqa: E731
        err = "-" if p["relative_error"] is None else f"{100 * p['relative_error']:+.2f} %"
        steady = {True: "yes", False: "no", None: "-"}[p["steady"]]
        out.append(
            f"<tr><td>{r['scenario']}</td><td>{html.escape(r['id'])}</td><td>{'yes' if r['stable_on_manifold'] else 'NO'}</td>"
            f"<td>{p['model']}</td><td>{num(p['rate_per_s'])}</td><td>{num(c['nonlinear_rate_per_s'])}</td>"
            f"<td>{err}</td><td>{steady}</td><td>{num(c['linear_rate_per_s'])}</td>"
            f"<td>{r['rest']['run_end_distance_deg']:.2g}</td>"
            f"<td>{num(f.get('gamma_per_s'), 3) if f.get('feasible') else 'infeasible'}</td>"
            f"<td>{num((f.get('eq38') or {}).get('rate_per_s'), 3)}</td></tr>")
    out.append("</table>")
    return "".join(out)


def render(R: Results, figures: Sequence[Figure], images: dict[int, str], section3) -> str:
    """The HTML page (images linked by their relative paths)."""
    claims3, rows3 = section3
    parts = [f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>reacharm: reproduction of the paper"
             f"</title><style>{_CSS}</style></head><body>",
             "<h1>On control of reaching movements for musculo-skeletal redundant arm model: reproduction, figure "
             "by figure</h1>",
             f"<p>Results: <code>{html.escape(str(R.dir))}</code> (scenarios {', '.join(PAPER_SCENARIOS)}; "
             f"<code>reacharm reproduce</code>). Each section gives the paper's caption, our figure in the paper's "
             f"layout, the paper's claims about it with our numbers and a verdict, and the scenario checks that hold "
             f"those numbers. The paper does not give the muscle rest lengths l0, the initial posture, the settling "
             f"criterion or the all-range targets A..H (docs/model.md): claims are read as statements of kind, "
             f"times \"about X s\" within {TIME_RTOL:.0%}.</p>",
             "<table><tr><th>reading</th><th>rule</th></tr>"
             + "".join(f"<tr><td>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>" for k, v in RULES.items())
             + "</table>"]
    for f in figures:
        parts.append(f'<h2 id="fig{f.number}">Fig. {f.number}: {_v(f.verdict)}</h2>')
        parts.append(f'<p class="caption">Paper: "{html.escape(f.caption)}"</p>')
        parts.append(f'<p class="note">Ours: {html.escape(f.source)}.</p>')
        if f.number in images:
            parts.append(f'<p><a href="{images[f.number]}"><img alt="Fig. {f.number} (ours)" src="{images[f.number]}">'
                         f"</a></p>")
        parts.append(_claims_table(f.evaluated))
        parts.append(_checks_html(R.checks(f.number)))
    parts.append('<h2 id="section3">Section 3 (no figure): stability on a manifold</h2>')
    parts.append(_claims_table(claims3))
    if rows3:
        parts.append('<p class="note">From <code>stability.json</code> (<code>reacharm stability</code>): the '
                     "equilibrium the trajectory converges to, the closed loop linearised there on the branch the "
                     "motion stays in (or averaged, c = 1.25/b, when it does not keep one sign pattern), the nonlinear "
                     "run's decay rate, and Eq. (33)-(35) with the measured decay of V (Eq. 38).</p>")
        parts.append(_stability_table(rows3))
    parts.append('<h2 id="verdicts">Closing note: the verdicts</h2><table><tr><th>figure</th><th>verdict</th>'
                 "<th>our key numbers</th><th>reason, where not reproduced</th></tr>")
    for f in list(figures):
        key = "; ".join(c.numbers for c in f.evaluated if c.verdict != NOT_COMPARABLE) or "-"
        why = "; ".join(c.reason for c in f.evaluated if c.verdict != REPRODUCED and c.reason) or "-"
        parts.append(f'<tr><td><a href="#fig{f.number}">Fig. {f.number}</a></td><td>{_v(f.verdict)}</td>'
                     f"<td>{html.escape(key)}</td><td>{html.escape(why)}</td></tr>")
    s3 = Figure(0, "", lambda *a: None, lambda R: claims3, "")
    s3.evaluated = claims3
    parts.append(f'<tr><td><a href="#section3">Section 3</a></td><td>{_v(s3.verdict)}</td>'
                 f"<td>{html.escape('; '.join(c.numbers for c in claims3))}</td><td>-</td></tr></table>")
    counts = {}
    for f in figures:
        counts[f.verdict] = counts.get(f.verdict, 0) + 1
    parts.append(f"<p>{len(figures)} figures: " + ", ".join(f"{n} {v}" for v, n in sorted(counts.items())) + ".</p>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def write_reproduction(results_dir, *, fmu=None) -> Path:
    """Write ``results_dir/reproduction.html`` and its figures under ``results_dir/reproduction/``.

    ``fmu`` is the plant FMU for Figs. 2, 3 and the arm's geometry (default: the default plant
    FMU). Raises FileNotFoundError naming the scenario results that are missing.
    """
    R = Results(results_dir, fmu)
    try:
        figures = evaluate(R)
        img_dir = R.dir / "reproduction"
        img_dir.mkdir(exist_ok=True)
        images = {}
        _SHARED_SCALE.clear()
        for f in figures:
            name = f"fig{f.number:02d}.png"
            replace_file(img_dir / name, lambda p, f=f: f.draw(R, p))
            images[f.number] = f"reproduction/{name}"
        text = render(R, figures, images, _section3(R))
        return replace_file(R.dir / "reproduction.html", lambda p: p.write_text(text, encoding="utf-8"))
    finally:
        R.close()
