"""Calibration: the parameters the paper leaves open that best reproduce what it states.

The paper gives no initial posture (only the start of the end point, (0, 0.60) m), no muscle
rest lengths and no settling criterion. :func:`calibrate` searches, with scipy's
derivative-free Nelder-Mead (bounded), the plausible ranges of

    theta3_deg         the wrist angle at the start, 10 ... 60 deg (the shoulder and elbow
                       angles follow from it: the end point stays at the paper's start, solved
                       on the FMU's own kinematics, :func:`start_posture`)
    l0Scale            the rest lengths as a multiple of the muscle lengths at the start, 0.5 ... 2
    settling_fraction  the settling band (fraction of the displacement), 1 ... 5 %, searched on a
                       grid inside each evaluation (it changes no simulation)

for the smallest :func:`paper_objective`: the squared relative misses of the settling times and
orderings the paper states for Figs. 8, 9, 13-15, and the shapes of Figs. 6, 17, 18. The
``humanlike`` objective instead finds the internal-force vector ke (9 values) whose reach is
closest to the minimum-jerk profile (:mod:`.humanlike`). Every evaluation runs the paper's
sweeps on one engine kept open; the result names each term so that a page can say which
statements no parameter set reproduces.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from . import metrics
from .runs import execute

__all__ = ["RANGES", "BANDS", "CalibrationResult", "start_posture", "paper_objective", "calibrate",
           "humanlike_ke", "met", "PAPER_START"]

PAPER_START = (0.0, 0.60)  # Table 3: the end point's initial position (m)
RANGES = {"theta3_deg": (10.0, 60.0), "l0Scale": (0.5, 2.0)}
"""The plausible ranges searched: a wrist flexed 10-60 deg at the start; rest lengths half to twice
the muscle lengths at the start posture."""
GRID = (5, 5)
"""The coarse grid over theta3_deg x l0Scale (log-spaced) that the search starts from."""
BANDS = tuple(np.round(np.linspace(0.01, 0.05, 9), 4))
"""The settling-band fractions tried inside each evaluation (1 % ... 5 % of the displacement)."""
KES = (5, 10, 15, 20, 25, 30)


def start_posture(me, theta3: float, end_point=PAPER_START, guess=None, *, tol: float = 1e-12) -> np.ndarray:
    """Joint angles (rad) with wrist angle ``theta3`` whose end point is ``end_point``.

    Newton on the shoulder and elbow angles with the FMU's own end point ``x`` and Jacobian
    ``J`` (``me`` a :class:`reacharm.engines.modelexchange.ModelExchange` of the plant), from
    ``guess`` (default: the FMU's ``theta0``). ValueError if it does not converge (a point out
    of reach for that wrist angle).
    """
    names = ["x[1]", "x[2]"] + [f"J[{i},{j}]" for i in (1, 2) for j in (1, 2)]
    theta = np.array(guess if guess is not None else me.initial_state()[:3], dtype=float)
    theta[2] = theta3
    u = np.zeros(len(me.input_names))
    target = np.asarray(end_point, dtype=float)
    for _ in range(50):
        out = me.outputs(np.concatenate([theta, np.zeros(3)]), u, names)
        err = np.array([out["x[1]"], out["x[2]"]]) - target
        if float(np.linalg.norm(err)) < tol:
            return theta
        J = np.array([[out["J[1,1]"], out["J[1,2]"]], [out["J[2,1]"], out["J[2,2]"]]])
        theta[:2] -= np.linalg.solve(J, err)
    raise ValueError(f"no posture with theta3 = {math.degrees(theta3):.1f} deg puts the end point at "
                     f"{tuple(end_point)}")


def _times(result, axis: int, fraction: float) -> float | None:
    return metrics.settling_time(result.time, result.x[:, axis], result.target[axis], fraction)["value"]


def _rel(value, paper: float, t_end: float) -> float:
    """Relative miss of a time; "not settled" counts as t_end."""
    v = t_end if value is None else value
    return (v - paper) / paper


def _rank(times: Mapping[int, float | None], ke: int, t_end: float) -> float:
    """How much later the paper's fastest ke settles than our fastest (0 if it is the fastest)."""
    t = {k: (t_end if v is None else v) for k, v in times.items()}
    best = min(t.values())
    return (t[ke] - best) / best if best > 0 else 0.0


def met(term: str, value: float) -> bool:
    """Whether an objective term's statement holds: a time "about X s" within 25 % (the reproduction's
    reading), a ranking or a shape exactly."""
    if term.endswith(".time"):
        return value <= 0.25 ** 2
    if term == "fig13.fast":  # two times, each within 25 % keeps the sum below this
        return value <= 2 * 0.25 ** 2
    return value <= 1e-12


def _shortest(times: Mapping[int, float | None]) -> float | None:
    settled = [v for v in times.values() if v is not None]
    return min(settled) if settled else None


def paper_objective(short: Mapping[int, object], middle: Mapping[int, object], fraction: float) -> dict[str, float]:
    """The terms of the paper objective (each 0 when the statement holds exactly) for the two ke
    sweeps (RunOutcomes with samples by ke) and a settling band ``fraction``."""
    t_end_s, t_end_m = short[5].result.time[-1], middle[5].result.time[-1]
    sx = {ke: _times(o.result, 0, fraction) for ke, o in short.items()}
    sy = {ke: _times(o.result, 1, fraction) for ke, o in short.items()}
    mx = {ke: _times(o.result, 0, fraction) for ke, o in middle.items()}
    my = {ke: _times(o.result, 1, fraction) for ke, o in middle.items()}
    vs = {ke: o.metrics.speed_settling_time_s for ke, o in middle.items()}
    dev = [short[ke].metrics.max_path_deviation_m for ke in KES]
    e25, e5 = middle[25].metrics.ellipsoid, middle[5].metrics.ellipsoid
    terms = {
        "fig8.ke": _rank(sx, 30, t_end_s), "fig8.time": _rel(_shortest(sx), 1.5, t_end_s) ** 2,
        "fig9.ke": _rank(sy, 20, t_end_s), "fig9.time": _rel(_shortest(sy), 2.0, t_end_s) ** 2,
        "fig14.ke": _rank(mx, 15, t_end_m), "fig14.time": _rel(_shortest(mx), 2.0, t_end_m) ** 2,
        "fig15.ke": _rank(my, 25, t_end_m), "fig15.time": _rel(_shortest(my), 2.0, t_end_m) ** 2,
        "fig13.slow": sum(max(0.0, 3.0 - (t_end_m if vs[ke] is None else vs[ke])) / 3.0 for ke in (5, 10)),
        "fig13.fast": sum(_rel(vs[ke], 1.5, t_end_m) ** 2 for ke in (25, 30)),
        "fig13.peaks": sum(middle[ke].metrics.speed_peaks == 1 for ke in (5, 10))
        + sum(middle[ke].metrics.speed_peaks - 1 for ke in (25, 30)),
        "fig6.monotone": sum(max(0.0, b - a) for a, b in zip(dev, dev[1:])) / dev[0],
    }
    if e25 and e5:
        major = e25.major_Ns_per_m
        terms["fig17.shrinks"] = max(0.0, major.at_peak_speed / major.start - 1.0)
        terms["fig18.equal"] = max(0.0, e5.axis_ratio - 1.5) / 1.5
    return terms


@dataclass
class CalibrationResult:
    """The best parameters found, the objective's terms there and at the defaults, and the search."""

    objective: str
    parameters: dict[str, float]  # theta3_deg, l0Scale, settling_fraction (paper) or ke[1..9] (humanlike)
    overrides: dict[str, float]  # the FMU parameters they set (theta0[i] in rad, l0Scale)
    value: float
    terms: dict[str, float]
    default_value: float
    default_terms: dict[str, float]
    evaluations: int
    seconds: float
    history: list[tuple[dict[str, float], float, dict[str, float]]] = field(default_factory=list)
    """Every evaluation: its parameters, the objective and the terms."""
    optimizer: str = "a coarse grid, then scipy.optimize.minimize(method='Nelder-Mead') with bounds"

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _sweeps(scenarios, overrides: Mapping[str, float], engine, fraction: float):
    """The ke sweeps of the short- and middle-range scenarios with ``overrides``: RunOutcomes by ke."""
    out = []
    for scenario, target, ellipsoids in scenarios:
        runs = {}
        for spec in scenario.runs:
            spec = dataclasses.replace(spec, parameters={**spec.parameters, **overrides}, settling_fraction=fraction)
            o = execute(spec, (), engine, ellipsoids=ellipsoids, lyapunov_V=False)
            if o.error is not None:
                raise RuntimeError(o.error)
            ke = spec.ke if not isinstance(spec.ke, tuple) else spec.ke[0]
            runs[int(round(ke))] = o
        out.append(runs)
    return out


def calibrate(short, middle, engine, me, *, max_evals: int = 60, start=(30.0, 1.0),
              progress: Callable[[int, dict, float], None] | None = None) -> CalibrationResult:
    """The paper objective minimised over theta3_deg and l0Scale (settling band on :data:`BANDS`):
    the :data:`GRID` first (at most half of ``max_evals``), then Nelder-Mead from its best point.

    ``short``, ``middle``: the scenarios of the short- and middle-range ke sweeps (zeta = 0);
    ``engine`` an open engine whose FMU has ``l0Scale``; ``me`` a ModelExchange of the plant
    (for the start posture).
    """
    from scipy.optimize import minimize

    if "l0Scale" not in engine.parameter_defaults:
        raise ValueError(f"{engine.path.name} has no parameter l0Scale (rebuild the FMUs: reacharm build-fmu)")
    t0 = _time.perf_counter()
    sets = ((short, "short", False), (middle, "middle", True))
    history: list[tuple[dict, float, dict]] = []
    cache: dict[tuple, tuple[float, dict, dict, dict]] = {}

    def overrides_of(theta3_deg: float, scale: float) -> dict[str, float]:
        theta = start_posture(me, math.radians(theta3_deg))
        return {**{f"theta0[{i + 1}]": float(theta[i]) for i in range(3)}, "l0Scale": float(scale)}

    def evaluate(theta3_deg: float, scale: float):
        key = (round(theta3_deg, 9), round(scale, 9))
        if key not in cache:
            over = overrides_of(theta3_deg, scale)
            s, m = _sweeps(sets, over, engine, metrics.SETTLING_FRACTION)
            best = min(((sum(paper_objective(s, m, b).values()), b) for b in BANDS))
            terms = paper_objective(s, m, best[1])
            params = {"theta3_deg": float(theta3_deg), "l0Scale": float(scale), "settling_fraction": float(best[1])}
            cache[key] = (best[0], terms, params, over)
            history.append((params, best[0], terms))
            if progress is not None:
                progress(len(history), params, best[0])
        return cache[key]

    def f(z):
        theta3_deg, log_scale = z
        try:
            return evaluate(theta3_deg, math.exp(log_scale))[0]
        except (RuntimeError, ValueError, np.linalg.LinAlgError):
            return 1e6  # a run that fails or a posture out of reach: never the optimum

    lo, hi = RANGES["theta3_deg"], RANGES["l0Scale"]
    # the objective is piecewise constant in places (a settling time jumps when a coordinate's last
    # exit from the band changes): a coarse grid over the whole range first, then Nelder-Mead from
    # the best grid point with the rest of the budget
    grid = [(start[0], math.log(start[1]))]  # our defaults first
    grid += [(t, math.log(sc)) for t in np.linspace(*lo, GRID[0]) for sc in np.geomspace(*hi, GRID[1])]
    values = [f(z) for z in grid[:max(1, max_evals // 2)]]
    best = np.array(grid[int(np.argmin(values))])
    step = np.array([(lo[1] - lo[0]) / (GRID[0] - 1), math.log(hi[1] / hi[0]) / (GRID[1] - 1)]) / 2
    left = max_evals - len(history)
    if left > 0:
        res = minimize(f, best, method="Nelder-Mead", bounds=[lo, (math.log(hi[0]), math.log(hi[1]))],
                       options={"maxfev": left, "xatol": 0.05, "fatol": 1e-4,
                                "initial_simplex": [best, best + [step[0], 0.0], best + [0.0, step[1]]]})
        best = res.x
    value, terms, params, over = min((cache[k] for k in cache), key=lambda c: c[0])
    default = _sweeps(sets, {}, engine, metrics.SETTLING_FRACTION)
    default_terms = paper_objective(*default, metrics.SETTLING_FRACTION)
    return CalibrationResult("paper", params, over, value, terms, float(sum(default_terms.values())), default_terms,
                             len(history), _time.perf_counter() - t0, history)


def humanlike_ke(scenario, engine, *, max_evals: int = 200, bounds=(0.0, 60.0),
                 progress: Callable[[int, dict, float], None] | None = None) -> CalibrationResult:
    """The ke vector (9 values) whose reach of ``scenario``'s first run is closest to minimum jerk.

    The objective is the run's ``min_jerk_speed_error`` (:mod:`.humanlike`), plus 1 for a reach
    that does not converge within 2 mm by t_end (a still reach is not a human one).
    """
    from scipy.optimize import minimize

    t0 = _time.perf_counter()
    base = scenario.runs[0]
    history: list[tuple[dict, float, dict]] = []

    def evaluate(ke) -> tuple[float, dict]:
        spec = dataclasses.replace(base, ke=tuple(float(v) for v in ke))
        o = execute(spec, (), engine, lyapunov_V=False)
        if o.error is not None:
            return 1e6, {"failed": 1.0}
        err = o.metrics.humanlike.min_jerk_speed_error
        terms = {"min_jerk_speed_error": 1e3 if err is None else float(err),
                 "not_converged": float(o.metrics.final_error_m > 2e-3)}
        return sum(terms.values()), terms

    def f(ke):
        value, terms = evaluate(ke)
        params = {f"ke[{i + 1}]": float(v) for i, v in enumerate(ke)}
        history.append((params, value, terms))
        if progress is not None:
            progress(len(history), params, value)
        return value

    start = np.broadcast_to(np.asarray(base.ke, dtype=float), (9,)).copy()
    default_value, default_terms = evaluate(start)
    res = minimize(f, start, method="Nelder-Mead", bounds=[bounds] * 9,
                   options={"maxfev": max_evals, "xatol": 0.1, "fatol": 1e-4})
    value, terms = evaluate(res.x)
    params = {f"ke[{i + 1}]": float(v) for i, v in enumerate(res.x)}
    return CalibrationResult("humanlike", params, {}, value, terms, default_value, default_terms, len(history),
                             _time.perf_counter() - t0, history,
                             optimizer="scipy.optimize.minimize(method='Nelder-Mead') with bounds")
