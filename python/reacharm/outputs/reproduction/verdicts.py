"""Claims, verdicts and the reading rules that turn the paper's words into numbers.

A claim's verdict is one of

* **reproduced**: our numbers satisfy the paper's statement, read as :data:`RULES` says;
* **not reproduced**: they do not (the numbers beside it say what we get instead);
* **not testable as published**: the statement is about something the paper does not give
  (its all-range targets A..H), so our numbers cannot confirm or refute it; they are shown;
* **not measured**: the results lack what the claim needs (a run, a longer ``t_end``, an
  ellipsoid file); the reason names it;
* **not comparable**: the figure makes no measurable statement (an illustration).

Every explanation beside a verdict is built from numbers on the page (``Claim.reason``),
never fixed text.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

__all__ = ["REPRODUCED", "NOT_REPRODUCED", "NOT_COMPARABLE", "NOT_TESTABLE", "NOT_MEASURED", "TIME_RTOL",
           "RULES", "Claim", "Figure", "Missing", "verdict", "about", "fmt", "fastest", "listing",
           "monotone_decreasing", "KES", "STRAIGHT_FRACTION", "AXIS_ALIGNED_DEG", "WRIST_RANGE_DEG",
           "NEARLY_EQUAL_RATIO", "SMALL_FACTOR", "REDUCED_FACTOR", "EXCESSIVE_OVERSHOOT_M", "CONVERGED_M"]

REPRODUCED, NOT_REPRODUCED, NOT_COMPARABLE = "reproduced", "not reproduced", "not comparable"
NOT_TESTABLE, NOT_MEASURED = "not testable as published", "not measured"

TIME_RTOL = 0.25
"""A time the paper gives as "about X s" is reproduced when ours is within 25 % of X."""

KES = (5, 10, 15, 20, 25, 30)
STRAIGHT_FRACTION = 0.10  # "close to a straight line": perpendicular deviation below 10 % of the reach
AXIS_ALIGNED_DEG = 30.0  # an ellipse axis "turns on" a point when its median angle to it is below 30 deg
WRIST_RANGE_DEG = 90.0  # beyond this the hand is folded back: no human wrist flexes or extends that far
NEARLY_EQUAL_RATIO = 1.5  # "the long and short axes are nearly equal": median axis ratio below 1.5
SMALL_FACTOR = 0.5  # "relatively small": below half of the other's
REDUCED_FACTOR = 0.75  # "obviously reduced": by more than a quarter
EXCESSIVE_OVERSHOOT_M = 5e-3  # an overshoot above 5 mm is "excessive" (the band of a 0.1 m reach is 2 mm)
CONVERGED_M = 2e-3  # "converges": final error below 2 mm at t_end

RULES = {
    "about X s": f"within {TIME_RTOL:.0%} of X; settling times as defined in docs/model.md (2 % bands)",
    "fastest at ke": "the smallest settling time of the sweep is at that ke",
    "oscillatory / smooth": "more than one / exactly one peak of |v| (5 % prominence)",
    "winding / close to a straight line": f"perpendicular deviation from the line start-target; straight: "
                                          f"below {STRAIGHT_FRACTION:.0%} of the reach",
    "converges": f"final error below {CONVERGED_M * 1e3:g} mm at t_end",
    "axis turns on a point": f"median angle between the axis and the line to the point while moving below "
                             f"{AXIS_ALIGNED_DEG:g} deg",
    "nearly equal axes": f"median ratio long / short axis while moving below {NEARLY_EQUAL_RATIO:g}",
    "relatively small": f"below {SMALL_FACTOR:g} x the other's",
    "obviously reduced": f"below {REDUCED_FACTOR:g} x the other's (reduced by more than a quarter)",
    "excessive overshoot": f"travel past the target above {EXCESSIVE_OVERSHOOT_M * 1e3:g} mm",
    "impossible posture": f"|final wrist angle| above {WRIST_RANGE_DEG:g} deg",
}


class Missing(LookupError):
    """The results lack what a claim or a figure needs (the message names it)."""


@dataclass
class Claim:
    """One statement of the paper, our numbers and the verdict.

    ``reason`` explains the verdict from the numbers; ``depends`` names the paper's unstated
    parameters the verdict is known to hang on (the page shows the studies that vary them);
    ``holds`` evaluates the claim on another set of results of the same runs (a study
    sample, the calibrated parameters): a function of the run metrics by run id of
    ``scenario``, or None.
    """

    text: str
    numbers: str
    verdict: str
    reason: str = ""
    key: str = ""
    depends: tuple[str, ...] = ()
    holds: Callable[[Mapping[str, Mapping]], bool] | None = None
    scenario: str = ""  # the scenario whose run metrics ``holds`` reads


@dataclass
class Figure:
    """A paper figure: its caption, how we draw it, and its claims (evaluated on the results)."""

    number: int
    caption: str
    draw: Callable
    claims: Callable
    source: str  # which of our runs the figure shows
    evaluated: list[Claim] = field(default_factory=list)

    @property
    def verdict(self) -> str:
        return figure_verdict(self.evaluated)


def figure_verdict(claims: Sequence[Claim]) -> str:
    """reproduced when every comparable claim is, not reproduced when none is, partly otherwise;
    without a comparable claim, the most telling of not measured / not testable / not comparable."""
    comparable = [c.verdict for c in claims if c.verdict in (REPRODUCED, NOT_REPRODUCED)]
    if not comparable:
        kinds = {c.verdict for c in claims}
        for v in (NOT_MEASURED, NOT_TESTABLE):
            if v in kinds:
                return v
        return NOT_COMPARABLE
    if all(v == REPRODUCED for v in comparable):
        return REPRODUCED
    if all(v == NOT_REPRODUCED for v in comparable):
        return NOT_REPRODUCED
    return "partly reproduced"


def verdict(ok: bool) -> str:
    return REPRODUCED if ok else NOT_REPRODUCED


def about(value, paper: float) -> bool:
    return value is not None and abs(value - paper) <= TIME_RTOL * paper


def fmt(v, digits=2, scale=1.0) -> str:
    if v is None:
        return "not settled"
    return f"{v * scale:.{digits}f}"


def fastest(values: Mapping[int, float | None]) -> tuple[int | None, float | None]:
    """The key with the smallest value among those that are not None (None, None if none is)."""
    settled = {k: v for k, v in values.items() if v is not None}
    if not settled:
        return None, None
    k = min(settled, key=settled.get)
    return k, settled[k]


def listing(values: Mapping, digits=2, scale=1.0) -> str:
    return ", ".join(f"{k}: {fmt(v, digits, scale)}" for k, v in values.items())


def monotone_decreasing(values: Sequence[float]) -> bool:
    return all(b < a for a, b in zip(values, values[1:]))
