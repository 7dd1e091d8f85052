"""``reacharm reproduce DIR``: the paper, figure by figure, against our results.

Reads what ``reacharm run`` (and ``reacharm stability``, ``reacharm study``) wrote for the
paper's scenarios (:data:`PAPER_SCENARIOS`: ``DIR/<scenario>/summary.json``, the run and
ellipsoid files, ``stability.json``; the studies' ``DIR/<study>/study.json`` and
``study.csv``; the calibrated scenarios' results in ``DIR/calibrated/``) and evaluates the
plant FMU where a figure shows the model itself (Figs. 2, 3) or the arm's geometry (the
stick figures). Writes

    DIR/reproduction.html           one section per paper figure, Figs. 2-27, Section 3, human-likeness
    DIR/reproduction/fig<NN>.png    our figure in the paper's layout (linked, not embedded)

Each section shows the paper's caption, our figure, every claim the paper makes about it
with our numbers, a verdict (:mod:`.verdicts`) and its reason built from those numbers; where
the verdict hangs on something the paper does not state, the measured dependence from the
shipped studies (:mod:`.dependence`); with calibrated results, a second verdict; and the
scenario checks naming the figure, claims apart from regressions.

A figure whose results are missing or damaged (another ``t_end``, a subset of runs, a
truncated file) is "not measured" with the reason, never a crash.

The package follows the paper: :mod:`.model_figures` (Figs. 2, 3, 19), :mod:`.movements`
(single reaches, forces), :mod:`.sweeps` (Figs. 6-9, 12-15), :mod:`.ellipsoids`
(Figs. 16-18), :mod:`.all_range` (Figs. 24-27), :mod:`.section3`, :mod:`.humanlike`, and
:mod:`.page` renders it.
"""

from __future__ import annotations

from pathlib import Path

from ..atomic import replace_file
from . import all_range as ar
from . import ellipsoids as el
from . import model_figures as mf
from . import movements as mv
from . import sweeps as sw
from .data import PAPER_SCENARIOS, Results, run_id
from .calibration import calibration_section, load_record
from .dependence import load_studies
from .humanlike import humanlike_section
from .page import render
from .section3 import section3
from .verdicts import NOT_MEASURED, RULES, TIME_RTOL, Claim, Figure, Missing

__all__ = ["PAPER_SCENARIOS", "TIME_RTOL", "RULES", "Claim", "Figure", "Results", "FIGURES", "evaluate",
           "render", "write_reproduction", "run_id", "CALIBRATED_DIR"]

CALIBRATED_DIR = "calibrated"
"""``DIR/calibrated/`` holds the results of ``scenarios/calibrated/*.yaml`` (same scenario names)."""

SHORT, MIDDLE, DAMPER, ALL = PAPER_SCENARIOS


def _figures() -> list[Figure]:
    return [
        Figure(2, "Force-velocity curve of the modified Hill's muscle property model, which is expressed by "
                  "Equation (12).", mf.draw_fig2, mf.claims_fig2, "the plant FMU: muscle 1 at the start posture"),
        Figure(3, "Saturated function of the input abar.", mf.draw_fig3, mf.claims_fig3,
               "the plant FMU: muscle 1 at rest"),
        Figure(4, "Short-range reaching movement with k = 10.0 and ke = 5.0.",
               mv.draw_stick(SHORT, run_id("short", 5, 0), "Fig. 4 (ours): short range, k = 10, ke = 5"),
               mv.claims_fig4, "paper_short_range, ke = 5"),
        Figure(5, "Short-range reaching movement with k = 10.0 and ke = 25.0.",
               mv.draw_stick(SHORT, run_id("short", 25, 0), "Fig. 5 (ours): short range, k = 10, ke = 25"),
               mv.claims_fig5, "paper_short_range, ke = 25"),
        Figure(6, "Trajectories of the end-point position of short-range reaching movements with k = 10.0.",
               sw.draw_paths(SHORT, "short", "Fig. 6 (ours): short range, k = 10, ke = 5 ... 30"), sw.claims_fig6,
               "paper_short_range, ke = 5 ... 30"),
        Figure(7, "Transient responses of the end-point velocity of short-range reaching movements with k = 10.0.",
               sw.draw_curves(SHORT, "short", "speed", "Fig. 7 (ours): short range, |v|"), sw.claims_fig7,
               "paper_short_range"),
        Figure(8, "Transient responses of the end-point x-position of short-range reaching movements with k = 10.0.",
               sw.draw_curves(SHORT, "short", "x", "Fig. 8 (ours): short range, x(t)"),
               sw.claims_settling(SHORT, "short", "x", 30, 1.5, "fig8"), "paper_short_range"),
        Figure(9, "Transient responses of the end-point y-position of short-range reaching movements with k = 10.0.",
               sw.draw_curves(SHORT, "short", "y", "Fig. 9 (ours): short range, y(t)"),
               sw.claims_settling(SHORT, "short", "y", 20, 2.0, "fig9"), "paper_short_range"),
        Figure(10, "Middle-range reaching movement with k = 10.0 and ke = 5.0.",
               mv.draw_stick(MIDDLE, run_id("middle", 5, 0), "Fig. 10 (ours): middle range, k = 10, ke = 5"),
               mv.claims_fig10, "paper_middle_range, ke = 5"),
        Figure(11, "Middle-range reaching movement with k = 10.0 and ke = 25.0.",
               mv.draw_stick(MIDDLE, run_id("middle", 25, 0), "Fig. 11 (ours): middle range, k = 10, ke = 25"),
               mv.claims_fig11, "paper_middle_range, ke = 25"),
        Figure(12, "Trajectories of the end-point position of middle-range reaching movements with k = 10.0.",
               sw.draw_paths(MIDDLE, "middle", "Fig. 12 (ours): middle range, k = 10, ke = 5 ... 30"),
               sw.claims_fig12, "paper_middle_range, ke = 5 ... 30"),
        Figure(13, "Transient responses of the end-point velocity of middle-range reaching movements with k = 10.0.",
               sw.draw_curves(MIDDLE, "middle", "speed", "Fig. 13 (ours): middle range, |v|"), sw.claims_fig13,
               "paper_middle_range"),
        Figure(14, "Transient response of the end-point x-position of middle-range reaching movements with k = 10.0.",
               sw.draw_curves(MIDDLE, "middle", "x", "Fig. 14 (ours): middle range, x(t)"),
               sw.claims_settling(MIDDLE, "middle", "x", 15, 2.0, "fig14"), "paper_middle_range"),
        Figure(15, "Transient response of the end-point y-position of middle-range reaching movements with k = 10.0.",
               sw.draw_curves(MIDDLE, "middle", "y", "Fig. 15 (ours): middle range, y(t)"),
               sw.claims_settling(MIDDLE, "middle", "y", 25, 2.0, "fig15"), "paper_middle_range"),
        Figure(16, "Dynamic damping ellipsoid at the end point.", el.draw_fig16,
               mf.claims_illustration("the damping ellipsoid at the end point"),
               "paper_middle_range, ke = 25, at peak speed"),
        Figure(17, "Dynamic damping ellipsoid at the end point when k = 10.0 and ke = 25.0.",
               el.draw_ellipses(25, "Fig. 17 (ours): middle range, ke = 25"), el.claims_fig17,
               "paper_middle_range, ke = 25 (D from the FMU, Eq. 41)"),
        Figure(18, "Dynamic damping ellipsoid at the end point when k = 10.0 and ke = 10.0.",
               el.draw_ellipses(5, "Fig. 18 (ours): middle range, ke = 5, at Fig. 17's scale"), el.claims_fig18,
               "paper_middle_range, ke = 5 (the text's value; the caption says ke = 10, whose numbers are given "
               "beside)"),
        Figure(19, "Virtual spring-damper between the end point and the desired position.", mf.draw_fig19,
               mf.claims_illustration("the virtual spring-damper"), "paper_virtual_damper, middle range, start posture"),
        Figure(20, "Middle-range reaching movement with a virtual spring-damper when k = 10.0, ke = 5.0 and zeta = 1.0.",
               mv.draw_stick(DAMPER, run_id("middle", 5, 1), "Fig. 20 (ours): middle range, ke = 5, zeta = 1"),
               mv.claims_fig20, "paper_virtual_damper, Table 4"),
        Figure(21, "Middle-range reaching movement with only a virtual spring when k = 10.0, ke = 25.0 and "
                   "zeta = 0.0.",
               mv.draw_stick(DAMPER, run_id("middle", 25, 0), "Fig. 21 (ours): middle range, ke = 25, zeta = 0"),
               mv.claims_fig21, "paper_virtual_damper, Table 4"),
        Figure(22, "Transient responses of the muscle's output forces of middle-range reaching with a virtual "
                   "spring-damper.",
               mv.draw_forces(run_id("middle", 5, 1), "Fig. 22 (ours): muscle forces, ke = 5, zeta = 1"),
               mv.claims_forces, "paper_virtual_damper, Table 4"),
        Figure(23, "Transient responses of the muscle's output forces of middle-range reaching with only a virtual "
                   "spring.",
               mv.draw_forces(run_id("middle", 25, 0), "Fig. 23 (ours): muscle forces, ke = 25, zeta = 0"),
               mv.claims_forces, "paper_virtual_damper, Table 4"),
        Figure(24, "End-point trajectories of all range-reaching movements with a virtual spring-damper.",
               ar.draw_all_paths(1.0, "Fig. 24 (ours): targets A..H, ke = 5, zeta = 1"), ar.claims_fig24,
               "all_range, ke = 5, zeta = 1"),
        Figure(25, "End-point trajectories of all range-reaching movements with only a virtual spring.",
               ar.draw_all_paths(0.0, "Fig. 25 (ours): targets A..H, ke = 25, zeta = 0"), ar.claims_fig25,
               "all_range, ke = 25, zeta = 0"),
        Figure(26, "End-point velocities of all range-reaching movements with a virtual spring-damper.",
               ar.draw_all_speeds(1.0, "Fig. 26 (ours): |v|, targets A..H, ke = 5, zeta = 1"), ar.claims_fig26,
               "all_range, ke = 5, zeta = 1"),
        Figure(27, "End-point velocities of all range-reaching movements with only a virtual spring.",
               ar.draw_all_speeds(0.0, "Fig. 27 (ours): |v|, targets A..H, ke = 25, zeta = 0"), ar.claims_fig27,
               "all_range, ke = 25, zeta = 0"),
    ]


FIGURES = _figures()

# What a missing or damaged result raises on the way to a claim: the claim becomes "not measured".
_UNAVAILABLE = (Missing, KeyError, ValueError, TypeError, IndexError, OSError, EOFError)


def evaluate(R: Results, figures: list[Figure] | None = None) -> list[Figure]:
    """Every figure's claims evaluated on ``R`` (:attr:`Figure.evaluated`); a figure whose results are
    missing gets one "not measured" claim saying what is missing."""
    figures = _figures() if figures is None else figures
    for f in figures:
        try:
            f.evaluated = f.claims(R)
        except _UNAVAILABLE as e:
            f.evaluated = [Claim(f"Fig. {f.number}: the paper's claims", "-", NOT_MEASURED,
                                 f"the results lack what this figure needs: {e}")]
    return figures


def _calibrated(results_dir: Path, fmu):
    """(description, figures evaluated) on ``DIR/calibrated`` if it holds the paper scenarios' results."""
    cal_dir = results_dir / CALIBRATED_DIR
    if not all((cal_dir / n / "summary.json").is_file() for n in PAPER_SCENARIOS):
        return None
    C = Results(cal_dir, fmu)
    try:
        params = C.summary(PAPER_SCENARIOS[0]).get("parameters") or {}
        desc = ", ".join(f"{k} = {v:.4g}" for k, v in sorted(params.items())) or "the defaults"
        runs = C.summary(PAPER_SCENARIOS[0]).get("runs") or [{}]
        settings = runs[0].get("metric_settings") or {}
        if settings:
            desc += "; " + ", ".join(f"{k} = {v:.4g}" for k, v in sorted(settings.items()))
        return desc, evaluate(C)
    finally:
        C.close()


def write_reproduction(results_dir, *, fmu=None) -> Path:
    """Write ``results_dir/reproduction.html`` and its figures under ``results_dir/reproduction/``.

    ``fmu`` is the plant FMU for Figs. 2, 3 and the arm's geometry (default: the default plant
    FMU). Raises FileNotFoundError naming the scenario results that are missing altogether.
    """
    R = Results(results_dir, fmu)
    try:
        figures = evaluate(R)
        img_dir = R.dir / "reproduction"
        img_dir.mkdir(exist_ok=True)
        images, failed = {}, {}
        el.SHARED_SCALE.clear()
        for f in figures:
            name = f"fig{f.number:02d}.png"
            try:
                replace_file(img_dir / name, lambda p, f=f: f.draw(R, p))
                images[f.number] = f"reproduction/{name}"
            except _UNAVAILABLE as e:
                failed[f.number] = str(e)
        try:
            sec3 = section3(R)
        except _UNAVAILABLE as e:
            sec3 = ([Claim("Section 3: stability on the manifold", "-", NOT_MEASURED,
                           f"stability.json unreadable: {e}")], [])
        studies = load_studies(R.dir)
        problems = [f"{path}: {why}" for path, why in R.problems] + [s.problem for s in studies if s.problem]
        record, source = load_record(R.dir)
        text = render(R, figures, images, sec3, calibrated=_calibrated(R.dir, fmu), studies=studies,
                      humanlike=humanlike_section(R), calibration=calibration_section(record, source),
                      problems=problems, failed_figures=failed)
        return replace_file(R.dir / "reproduction.html", lambda p: p.write_text(text, encoding="utf-8"))
    finally:
        R.close()
