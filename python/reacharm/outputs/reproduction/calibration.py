"""The calibration on the reproduction page: what the calibrated parameters reproduce, and what
no parameter set tried does (from the record of ``reacharm calibrate``)."""

from __future__ import annotations

import html
import json
from pathlib import Path

from ...experiments.calibration import met

__all__ = ["load_record", "calibration_section"]

TERMS = {  # objective term -> the paper's statement it measures
    "fig8.ke": "Fig. 8: the shortest x settling time (short range) is at ke = 30",
    "fig8.time": "Fig. 8: ... and it is about 1.5 s",
    "fig9.ke": "Fig. 9: the shortest y settling time (short range) is at ke = 20",
    "fig9.time": "Fig. 9: ... and it is about 2.0 s",
    "fig14.ke": "Fig. 14: the fastest x convergence (middle range) is at ke = 15",
    "fig14.time": "Fig. 14: ... and it is about 2.0 s",
    "fig15.ke": "Fig. 15: the fastest y convergence (middle range) is at ke = 25",
    "fig15.time": "Fig. 15: ... and it is about 2.0 s",
    "fig13.slow": "Fig. 13: the speed of ke = 5 and 10 settles after more than 3.0 s",
    "fig13.fast": "Fig. 13: the speed of ke = 25 and 30 settles in about 1.5 s",
    "fig13.peaks": "Fig. 13: ke = 5, 10 oscillatory, ke = 25, 30 smooth",
    "fig6.monotone": "Fig. 6: the paths straighten with every step of ke",
    "fig17.shrinks": "Fig. 17: the ellipsoid shrinks from the start to peak speed",
    "fig18.equal": "Fig. 18: with ke = 5 the axes are nearly equal",
}


def _shown(path: Path) -> str:
    """The path relative to the working directory where it lies below it (no machine paths on a page)."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return path.name


def load_record(results_dir: Path) -> tuple[dict | None, str]:
    """The calibration record beside the calibrated results (``DIR/calibrated/calibration.json``), else the
    shipped one (``scenarios/calibrated/calibration.json``); (None, why) when there is none or it is damaged."""
    from ... import resources

    shipped = resources.scenarios_dir()
    for path in (Path(results_dir) / "calibrated" / "calibration.json",
                 (shipped / "calibrated" / "calibration.json") if shipped else None):
        if path is None or not path.is_file():
            continue
        try:
            record = json.loads(path.read_text())
            if record.get("objective") != "paper" or not isinstance(record.get("history"), list):
                return None, f"{_shown(path)}: not a calibration record of the paper objective"
            return record, _shown(path)
        except (OSError, ValueError) as e:
            return None, f"{_shown(path)}: unreadable ({e})"
    return None, "no calibration record"


def calibration_section(record: dict | None, source: str) -> str:
    if record is None:
        return f'<h2 id="calibration">Calibration</h2><p class="note">{html.escape(source)}.</p>'
    n = len(record["history"])
    rows = []
    never = []
    for term, value in record["terms"].items():
        anywhere = sum(met(term, h[2][term]) for h in record["history"] if term in h[2])
        default = record["default_terms"].get(term)
        if anywhere == 0:
            never.append(TERMS.get(term, term))
        rows.append(f"<tr><td>{html.escape(TERMS.get(term, term))}</td>"
                    f"<td>{'holds' if default is not None and met(term, default) else 'no'}</td>"
                    f"<td>{'holds' if met(term, value) else 'no'}</td><td>{anywhere} of {n}</td></tr>")
    p = record["parameters"]
    found = ", ".join(f"{k} = {v:.4g}" for k, v in p.items())
    text = (f"<p><code>reacharm calibrate</code> ({html.escape(record.get('optimizer', ''))}, {n} evaluations; "
            f"record <code>{html.escape(source)}</code>) searched the start posture (wrist angle 10-60 deg, the "
            f"end point held at (0, 0.60) m), the rest-length scale (0.5-2) and the settling band (1-5 %) for the "
            f"paper's stated numbers and orderings. Best found: {html.escape(found)}; objective "
            f"{record['value']:.4g} against {record['default_value']:.4g} with our defaults.</p>")
    text += ("<table><tr><th>the paper's statement</th><th>defaults</th><th>calibrated</th>"
             "<th>holds in the parameter sets tried</th></tr>" + "".join(rows) + "</table>")
    if never:
        text += (f"<p>No parameter set of the {n} tried reproduces: {html.escape('; '.join(never))}.</p>")
    return '<h2 id="calibration">Calibration: the unstated parameters</h2>' + text
