"""The HTML page of ``reacharm reproduce``: figure sections, Section 3, human-likeness, the closing note."""

from __future__ import annotations

import html
from collections.abc import Sequence

from .data import PAPER_SCENARIOS, figures_named
from .dependence import dependence
from .verdicts import (NOT_COMPARABLE, NOT_MEASURED, NOT_REPRODUCED, NOT_TESTABLE, REPRODUCED, RULES, TIME_RTOL,
                       Claim, figure_verdict)

__all__ = ["render", "figure_checks"]

_CSS = """
body { font-family: sans-serif; margin: 2em auto; color: #222; max-width: 1100px; line-height: 1.35; }
h2 { border-top: 1px solid #ccc; padding-top: 0.8em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.6em 0 1em; font-size: 0.86em; width: 100%; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.45em; text-align: left; vertical-align: top; }
th { background: #eee; }
.reproduced { color: #176a1d; font-weight: bold; } .not { color: #b00020; font-weight: bold; }
.partly { color: #a15c00; font-weight: bold; } .nc { color: #555; font-weight: bold; }
.caption { font-style: italic; } .note { color: #555; font-size: 0.85em; } .problem { color: #b00020; }
img { max-width: 560px; border: 1px solid #ddd; }
"""


def _cls(verdict: str) -> str:
    return {REPRODUCED: "reproduced", NOT_REPRODUCED: "not", NOT_COMPARABLE: "nc", NOT_TESTABLE: "nc",
            NOT_MEASURED: "nc"}.get(verdict, "partly")


def _v(verdict: str) -> str:
    return f'<span class="{_cls(verdict)}">{html.escape(verdict)}</span>'


def _e(text) -> str:
    return html.escape(str(text))


def figure_checks(R, number: int) -> list[dict]:
    """The scenario checks and comparisons whose label names Fig. ``number``, with their role:
    ``claim`` (a limit read from the paper; it flags) or ``regression`` (a value of ours)."""
    out = []
    for scenario in PAPER_SCENARIOS:
        try:
            s = R.summary(scenario)
        except (KeyError, ValueError, OSError):
            continue
        if not s:
            continue
        for r in s.get("runs", []):
            for c in r.get("checks", []):
                label = c.get("claim") or c.get("regression") or ""
                if number in figures_named(label):
                    out.append({"scenario": scenario, "run": r["id"], "source": c["source"], "text": label,
                                "role": "claim" if c.get("claim") else "regression", "value": c.get("value"),
                                "passed": c["passed"]})
        for c in s.get("comparisons", []):
            label = c.get("claim") or c.get("description") or ""
            if number in figures_named(label):
                out.append({"scenario": scenario, "run": f"{c['less_run']} vs {c['than_run']}",
                            "source": c["source"], "text": label, "role": "claim" if c.get("claim") else "regression",
                            "value": [c["less_value"], c["than_value"]], "passed": c["passed"]})
    return out


def _checks_html(checks: Sequence[dict]) -> str:
    if not checks:
        return '<p class="note">No scenario check names this figure.</p>'

    def val(v):
        if isinstance(v, list):
            return " vs ".join("-" if x is None else f"{x:.4g}" for x in v)
        return "-" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))

    parts = []
    for role, head, yes, no in (
            ("claim", "Checks of the paper's claim in the scenario files (limits read from the paper; a claim "
                      "that does not hold flags the run, it does not fail it):", "holds", "does not hold"),
            ("regression", "Regression checks holding our own numbers (they fail the tests if a change moves them):",
             "pass", "<b>FAIL</b>")):
        items = [c for c in checks if c["role"] == role]
        if items:
            lis = "".join(f"<li><code>{_e(c['scenario'])} {_e(c['source'])}</code> ({_e(c['run'])}): "
                          f"{_e(c['text'])}: value {_e(val(c['value']))}, {yes if c['passed'] else no}</li>"
                          for c in items)
            parts.append(f'<p class="note">{head}</p><ul class="note">{lis}</ul>')
    return "".join(parts)


def _claims_table(claims: Sequence[Claim], calibrated: Sequence[Claim] | None) -> str:
    cal = {c.key: c for c in calibrated or []} if calibrated is not None else None
    head = "<tr><th>the paper's claim</th><th>our numbers</th><th>verdict</th><th>reason</th>"
    head += "<th>calibrated</th></tr>" if cal is not None else "</tr>"
    rows = []
    for c in claims:
        row = f"<tr><td>{_e(c.text)}</td><td>{_e(c.numbers)}</td><td>{_v(c.verdict)}</td><td>{_e(c.reason)}</td>"
        if cal is not None:
            other = cal.get(c.key)
            row += (f"<td>{_v(other.verdict)}: {_e(other.numbers)}</td>" if other is not None else "<td>-</td>")
        rows.append(row + "</tr>")
    return "<table>" + head + "".join(rows) + "</table>"


def _dependence_html(claims: Sequence[Claim], studies) -> str:
    rows = []
    for c in claims:
        for d in dependence(c, studies):
            marks = ", ".join(f"{v:.3g} {'yes' if ok else 'no'}" for v, ok in d["points"])
            rows.append(f"<tr><td>{_e(c.text)}</td><td><code>{_e(d['study'])}</code></td>"
                        f"<td>{_e(d['text'])}</td><td class=\"note\">{_e(marks)}</td></tr>")
    if not rows:
        return ""
    return ("<p>Measured dependence on what the paper does not state (each sample of a shipped study, "
            "<code>reacharm study</code>; the claim tested as above on its runs):</p><table><tr><th>claim</th>"
            "<th>study</th><th>where the claim holds</th><th>outcome by value</th></tr>" + "".join(rows) + "</table>")


def _deciding(f, studies) -> str:
    """For the closing note: the parameters that change a partly / not reproduced claim's outcome."""
    found = []
    for c in f.evaluated:
        if c.verdict != NOT_REPRODUCED:
            continue
        for d in dependence(c, studies):
            held = [v for v, ok in d["points"] if ok]
            if held:
                found.append(f"{c.key}: {d['text']}")
    return "; ".join(found)


def render(R, figures, images: dict[int, str], section3, *, calibrated=None, studies=(), humanlike="",
           calibration="", problems: Sequence[str] = (), failed_figures: dict[int, str] | None = None) -> str:
    """The HTML page (images linked by their relative paths).

    ``calibrated``: (description, figures evaluated on the calibrated results) or None;
    ``studies``: the :class:`~.dependence.StudySamples` shipped with the results; ``problems``:
    files that could not be read; ``failed_figures``: figure number -> why it was not drawn.
    """
    claims3, rows3 = section3
    cal_desc, cal_figs = calibrated if calibrated else (None, None)
    cal_by_number = {f.number: f for f in cal_figs} if cal_figs else {}
    failed_figures = failed_figures or {}
    parts = [f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>reacharm: reproduction of the paper"
             f"</title><style>{_CSS}</style></head><body>",
             "<h1>On control of reaching movements for musculo-skeletal redundant arm model: reproduction, figure "
             "by figure</h1>",
             f"<p>Results: <code>{_e(R.dir)}</code> (scenarios {', '.join(PAPER_SCENARIOS)}; "
             f"<code>reacharm reproduce</code>). Each section gives the paper's caption, our figure in the paper's "
             f"layout, the paper's claims about it with our numbers and a verdict, where a verdict depends on what "
             f"the paper does not state the measured dependence, and the scenario checks that name the figure. The "
             f"paper does not give the muscle rest lengths l0, the initial posture, the settling criterion or the "
             f"all-range targets A..H (docs/model.md): claims are read as statements of kind, times \"about X s\" "
             f"within {TIME_RTOL:.0%}.</p>"]
    if cal_desc:
        parts.append(f"<p>Second verdict column: the same claims on the results of the calibrated scenarios "
                     f"(<code>scenarios/calibrated/</code>): {_e(cal_desc)}.</p>")
    if problems:
        parts.append('<p class="problem">Files that could not be read (the claims that need them say "not '
                     'measured"):</p><ul class="problem">' + "".join(f"<li>{_e(p)}</li>" for p in problems)
                     + "</ul>")
    parts.append("<table><tr><th>reading</th><th>rule</th></tr>"
                 + "".join(f"<tr><td>{_e(k)}</td><td>{_e(v)}</td></tr>" for k, v in RULES.items()) + "</table>")
    for f in figures:
        cal = cal_by_number.get(f.number)
        title = f'Fig. {f.number}: {_v(f.verdict)}' + (f" (calibrated: {_v(cal.verdict)})" if cal else "")
        parts.append(f'<h2 id="fig{f.number}">{title}</h2>')
        parts.append(f'<p class="caption">Paper: "{_e(f.caption)}"</p>')
        parts.append(f'<p class="note">Ours: {_e(f.source)}.</p>')
        if f.number in images:
            parts.append(f'<p><a href="{images[f.number]}"><img alt="Fig. {f.number} (ours)" src="{images[f.number]}">'
                         f"</a></p>")
        elif f.number in failed_figures:
            parts.append(f'<p class="problem">Figure not drawn: {_e(failed_figures[f.number])}</p>')
        parts.append(_claims_table(f.evaluated, cal.evaluated if cal else (None if not cal_figs else [])))
        parts.append(_dependence_html(f.evaluated, studies))
        parts.append(_checks_html(figure_checks(R, f.number)))
    parts.append('<h2 id="section3">Section 3 (no figure): stability on a manifold</h2>')
    parts.append(_claims_table(claims3, None))
    if rows3:
        from .section3 import stability_table

        parts.append('<p class="note">From <code>stability.json</code> (<code>reacharm stability</code>): the '
                     "equilibrium the trajectory converges to, the closed loop linearised there on the branch the "
                     "motion stays in (or averaged, c = 1.25/b, when it does not keep one sign pattern), the nonlinear "
                     "run's decay rate, and Eq. (33)-(35) with the measured decay of V (Eq. 38).</p>")
        parts.append(stability_table(rows3))
    parts.append(calibration)
    parts.append(humanlike)
    head = "<th>figure</th><th>verdict</th>" + ("<th>calibrated</th>" if cal_figs else "")
    parts.append(f'<h2 id="verdicts">Closing note: the verdicts</h2><table><tr>{head}<th>our key numbers</th>'
                 "<th>why, where not reproduced</th><th>what decides it (studies)</th></tr>")
    for f in figures:
        key = "; ".join(c.numbers for c in f.evaluated if c.verdict in (REPRODUCED, NOT_REPRODUCED)) or "-"
        why = "; ".join(c.reason for c in f.evaluated if c.verdict != REPRODUCED and c.reason) or "-"
        cal = cal_by_number.get(f.number)
        cell = f"<td>{_v(cal.verdict) if cal else '-'}</td>" if cal_figs else ""
        parts.append(f'<tr><td><a href="#fig{f.number}">Fig. {f.number}</a></td><td>{_v(f.verdict)}</td>{cell}'
                     f"<td>{_e(key)}</td><td>{_e(why)}</td><td>{_e(_deciding(f, studies) or '-')}</td></tr>")
    s3 = figure_verdict(claims3)
    parts.append(f'<tr><td><a href="#section3">Section 3</a></td><td>{_v(s3)}</td>'
                 + ("<td>-</td>" if cal_figs else "")
                 + f"<td>{_e('; '.join(c.numbers for c in claims3))}</td><td>"
                 f"{_e('; '.join(c.reason for c in claims3 if c.reason) or '-')}</td><td>-</td></tr></table>")
    parts.append(f"<p>{_count(figures)}" + (f" Calibrated: {_count(cal_figs)}" if cal_figs else "") + "</p>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def _count(figures) -> str:
    counts: dict[str, int] = {}
    for f in figures:
        counts[f.verdict] = counts.get(f.verdict, 0) + 1
    return f"{len(figures)} figures: " + ", ".join(f"{n} {v}" for v, n in sorted(counts.items())) + "."
