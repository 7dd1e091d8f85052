"""Beyond the paper: how human-like the paper's reaches are (reacharm.experiments.humanlike)."""

from __future__ import annotations

import html

from . import data
from .data import PAPER_SCENARIOS, run_id
from .verdicts import KES, Missing

__all__ = ["humanlike_section"]

ROWS = (  # (label, scenario, run id)
    *((f"short range, ke = {ke}", PAPER_SCENARIOS[0], run_id("short", ke, 0)) for ke in KES),
    *((f"middle range, ke = {ke}", PAPER_SCENARIOS[1], run_id("middle", ke, 0)) for ke in KES),
    ("middle range, damper, ke = 5, zeta = 1", PAPER_SCENARIOS[2], run_id("middle", 5, 1)),
)


def _num(v, digits=3) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def humanlike_section(R) -> str:
    """An HTML section: the three measures for the paper's runs, and which run is closest to minimum jerk."""
    rows, best = [], {}
    for label, scenario, rid in ROWS:
        try:
            h = data.metrics(R, scenario, rid).get("humanlike")
        except Missing as e:
            rows.append(f"<tr><td>{html.escape(label)}</td><td colspan=4>not measured: {html.escape(str(e))}</td></tr>")
            continue
        if not h:
            rows.append(f"<tr><td>{html.escape(label)}</td><td colspan=4>not measured: the summary has no "
                        f"human-likeness metrics (results of an older reacharm)</td></tr>")
            continue
        rows.append(f"<tr><td>{html.escape(label)}</td><td>{_num(h['movement_time_s'], 2)}</td>"
                    f"<td>{_num(h['min_jerk_speed_error'])}</td><td>{_num(h['path_length_ratio'])}</td>"
                    f"<td>{_num(h['peak_time_ratio'])}</td></tr>")
        group = label.split(",")[0]
        err = h["min_jerk_speed_error"]
        if err is not None and (group not in best or err < best[group][1]):
            best[group] = (label, err)
    closest = "; ".join(f"{group}: closest to minimum jerk is {label.split(', ', 1)[1]} (error {err:.3f})"
                        for group, (label, err) in best.items())
    return ("<h2 id=\"humanlike\">Beyond the paper: how human-like the reaches are</h2>"
            "<p class=\"note\">Flash and Hogan (1985): a human point-to-point reach follows the minimum-jerk "
            "profile of the same distance and duration: a single symmetric bell of speed (peak at half the "
            "movement time) along a straight path. Movement time T: the speed settling time. Minimum-jerk error: "
            "RMS(|v| - minimum-jerk speed) over [0, T] divided by that profile's peak (0 for minimum jerk); path "
            "length ratio: path length over the distance to the target (1: straight); peak time ratio: time of "
            "peak speed over T (0.5 for minimum jerk).</p>"
            "<table><tr><th>run</th><th>T [s]</th><th>minimum-jerk error</th><th>path length ratio</th>"
            "<th>peak time ratio</th></tr>" + "".join(rows) + "</table>"
            + (f"<p>{html.escape(closest)}.</p>" if closest else ""))
