"""Figs. 16-18: the dynamic damping ellipsoid (Eq. 39-42) along the middle-range reaches."""

from __future__ import annotations

import numpy as np

from ...analysis import ellipsoid as ell_analysis
from .. import paper_figures as pf
from . import data
from .data import PAPER_SCENARIOS, run_id
from .verdicts import AXIS_ALIGNED_DEG, NEARLY_EQUAL_RATIO, SMALL_FACTOR, Claim, Missing, verdict

__all__ = ["draw_fig16", "draw_ellipses", "claims_fig17", "claims_fig18", "SHARED_SCALE"]

MIDDLE = PAPER_SCENARIOS[1]
SHARED_SCALE: dict = {}  # Figs. 17 and 18 at one scale, so that their sizes compare
DEPENDS = ("l0Scale",)


def _metric(ke: int, key: str):
    """The run metric ``ellipsoid.<key>`` of the middle-range run at ``ke`` (Missing if not logged)."""
    def get(M):
        e = (M.get(run_id("middle", ke, 0)) or {}).get("ellipsoid")
        if not e:
            raise Missing(f"no ellipsoid metrics of {run_id('middle', ke, 0)}")
        return e["major_Ns_per_m"] if key == "major" else e[key]
    return get


def _ell(R, ke):
    return data.ellipsoid(R, MIDDLE, run_id("middle", ke, 0))


def _moving(ell) -> np.ndarray:
    return ell["speed"] >= ell_analysis.MOVING_FRACTION * ell["speed"].max()


def _line_angle_deg(a, b) -> np.ndarray:
    """Angle between two lines (not directions) of angles ``a``, ``b`` (rad): 0 ... 90 deg."""
    return np.degrees(np.arccos(np.clip(np.abs(np.cos(np.asarray(a) - np.asarray(b))), 0.0, 1.0)))


def draw_fig16(R, path):
    rid = run_id("middle", 25, 0)
    ell = data.ellipsoid(R, MIDDLE, rid)
    i = int(np.argmax(ell["speed"]))
    s = data.series(R, MIDDLE, rid)
    j = int(np.argmin(np.abs(s["time"] - ell["time"][i])))
    pf.ellipse_schematic(path, R.geometry(s["theta"][j])["joints"], ell["D"][i],
                         f"Fig. 16 (ours): damping ellipse, ke = 25, t = {ell['time'][i]:.2f} s")


def draw_ellipses(ke: int, title: str):
    def draw(R, path):
        ell = _ell(R, ke)
        if "scale" not in SHARED_SCALE:
            ref = _ell(R, 25)
            ext = max(float(np.ptp(ref["x"][:, 0])), float(np.ptp(ref["x"][:, 1])))
            SHARED_SCALE["scale"] = 0.08 * ext / float(np.max(ref["major"]))
        pf.ellipses_on_path(path, ell["x"], ell["major"], ell["minor"], ell["angle_rad"],
                            data.entry(R, MIDDLE, run_id("middle", ke, 0))["target"], title,
                            scale=SHARED_SCALE["scale"])
    return draw


def claims_fig17(R) -> list[Claim]:
    e25, e5 = _ell(R, 25), _ell(R, 5)
    mv25, mv5 = _moving(e25), _moving(e5)
    sh25, sh5 = np.median(e25["angle_to_shoulder_deg"][mv25]), np.median(e5["angle_to_shoulder_deg"][mv5])
    tg25 = float(np.median(e25["angle_minor_to_target_deg"][mv25]))
    # what a long axis exactly on the shoulder line would leave for the short axis: the lines to the
    # shoulder and to the target are not perpendicular along this path
    x = e25["x"][mv25]
    target = np.asarray(data.entry(R, MIDDLE, run_id("middle", 25, 0))["target"])
    ideal = float(np.median(90.0 - _line_angle_deg(np.arctan2(-x[:, 1], -x[:, 0]),
                                                   np.arctan2(target[1] - x[:, 1], target[0] - x[:, 0]))))
    i = int(np.argmax(e25["speed"]))
    size = (float(e25["major"][0]), float(e25["major"][i]), float(e25["major"][-1]))
    shrinks = size[1] < size[0] and size[2] > size[1]
    return [
        Claim("With a suitable internal force (ke = 25) the long axis of the damping ellipsoid turns on the "
              "shoulder during movements.",
              f"median angle between the long axis and the line to the shoulder while moving: {sh25:.1f} deg "
              f"(ke = 5: {sh5:.1f} deg)", verdict(sh25 < AXIS_ALIGNED_DEG and sh25 < sh5), key="fig17.shoulder",
              depends=DEPENDS, scenario=MIDDLE,
              holds=lambda M: AXIS_ALIGNED_DEG > _metric(25, "major_to_shoulder_deg")(M)
              and _metric(25, "major_to_shoulder_deg")(M) < _metric(5, "major_to_shoulder_deg")(M)),
        Claim("Therefore the short axis turns on the desired point, and the damping at the end point is relatively "
              "small in the direction of the desired point.",
              f"median angle between the short axis and the line to the target while moving: {tg25:.1f} deg",
              verdict(tg25 < AXIS_ALIGNED_DEG),
              "" if tg25 < AXIS_ALIGNED_DEG else
              f"ours is {tg25:.1f} deg off the target line with a long axis {sh25:.1f} deg off the shoulder line; "
              f"the lines to the shoulder and to the target are not perpendicular along this path, so a long axis "
              f"exactly on the shoulder line would still leave the short axis {ideal:.1f} deg off the target line "
              f"(medians while moving)", key="fig17.target", depends=DEPENDS,
              scenario=MIDDLE, holds=lambda M: _metric(25, "minor_to_target_deg")(M) < AXIS_ALIGNED_DEG),
        Claim("At the beginning the ellipsoid is relatively large, it becomes gradually small as the end-point "
              "velocity increases, and finally it becomes large again.",
              f"long semi-axis {size[0]:.2f} N s/m at the start, {size[1]:.2f} at peak speed, {size[2]:.2f} at the "
              f"end", verdict(shrinks),
              "" if shrinks else
              f"ours grows {size[1] / size[0]:.1f} x from the start to peak speed and ends "
              f"{size[2] / size[0]:.1f} x its start size",
              key="fig17.size", depends=DEPENDS, scenario=MIDDLE,
              holds=lambda M: _metric(25, "major")(M)["at_peak_speed"] < _metric(25, "major")(M)["start"]
              and _metric(25, "major")(M)["end"] > _metric(25, "major")(M)["at_peak_speed"]),
    ]


def claims_fig18(R) -> list[Claim]:
    ells = {ke: _ell(R, ke) for ke in (5, 10, 25)}
    peak = {ke: float(e["major"][int(np.argmax(e["speed"]))]) for ke, e in ells.items()}
    ratio = {ke: float(np.median((e["major"] / e["minor"])[_moving(e)])) for ke, e in ells.items()}
    above = [f"ke = {k} ({ratio[k]:.2f})" for k in (10, 25) if ratio[k] > ratio[5]]
    below = [f"ke = {k} ({ratio[k]:.2f})" for k in (10, 25) if ratio[k] <= ratio[5]]
    rank = "; ".join(p for p in (f"more elongated than {', '.join(below)}" if below else "",
                                 f"less than {', '.join(above)}" if above else "") if p)
    equal = ratio[5] < NEARLY_EQUAL_RATIO
    return [
        Claim("With an unsuitable internal force (ke = 5) the damping ellipsoid is relatively small ...",
              f"long semi-axis at peak speed {peak[5]:.2f} N s/m (ke = 10: {peak[10]:.2f}; ke = 25: {peak[25]:.2f})",
              verdict(peak[5] < SMALL_FACTOR * peak[25]), key="fig18.small", depends=DEPENDS, scenario=MIDDLE,
              holds=lambda M: _metric(5, "major")(M)["at_peak_speed"]
              < SMALL_FACTOR * _metric(25, "major")(M)["at_peak_speed"]),
        Claim("... the long and short axes of the ellipsoid are nearly equal.",
              f"median axis ratio while moving {ratio[5]:.2f} (ke = 10: {ratio[10]:.2f}; ke = 25: {ratio[25]:.2f})",
              verdict(equal),
              "" if equal else f"ke = 5's ratio {ratio[5]:.2f} is above {NEARLY_EQUAL_RATIO:g}: {rank}",
              key="fig18.equal", depends=DEPENDS, scenario=MIDDLE,
              holds=lambda M: _metric(5, "axis_ratio")(M) < NEARLY_EQUAL_RATIO),
    ]
