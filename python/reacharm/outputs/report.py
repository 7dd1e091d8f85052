"""``reacharm report DIR``: one HTML page of every scenario result in DIR.

Reads ``DIR/<scenario>/summary.json`` and ``DIR/<scenario>/plots/*.png`` as written by
``reacharm run``. By default the page links the figures where they are (a few hundred kB for
the paper's scenarios; open it inside DIR); ``self_contained=True`` (``--self-contained``)
embeds them as base64 instead, for a page that can be mailed or archived alone.

Every file the page stands on is checked first (:mod:`.integrity`): a summary that is not
valid JSON or not a summary, a run or ellipsoid file that is missing, cut short or not a
run's, is listed at the top of the page and marked in its run's row, and
:func:`write_report` returns the list, so that the command can say so.
"""

from __future__ import annotations

import base64
import html
import os
from pathlib import Path
from urllib.parse import quote

from ..layout import FAILED_SUFFIX
from .atomic import replace_file
from .tables import where_holds
from .integrity import ellipsoid_file_problem, read_json, run_file_problem, summary_problem
from .results import ellipsoid_file_of, run_file_of

__all__ = ["write_report", "render", "read_results"]

_CSS = """
body { font-family: sans-serif; margin: 2em; color: #222; max-width: 1500px; }
table { border-collapse: collapse; margin: 0.8em 0 1.5em; font-size: 0.85em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.5em; text-align: right; }
th { background: #eee; } td.l { text-align: left; }
.pass { color: #176a1d; font-weight: bold; } .fail { color: #b00020; font-weight: bold; }
.problems { border: 2px solid #b00020; padding: 0.3em 1em; }
img { max-width: 100%; border: 1px solid #ddd; margin: 0.3em 0; }
details { margin: 0.5em 0; } .note { color: #555; font-size: 0.85em; }
"""

# figure order: sweep figures first, then per-run figures by run
_SWEEP = ("paths.png", "speed.png", "transients.png", "ellipsoids.png", "workspace.png")
# written by `reacharm stability` into the same scenario directory
_STABILITY = ("poles.png", "energy.png")


def _num(v, scale=1.0, digits=2) -> str:
    if v is None:
        return "&ndash;"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return f"{v * scale:.{digits}f}"
    return html.escape(str(v))


def _img(path: Path, base: Path, embed: bool) -> str:
    """An <img> of ``path``: embedded, or linked relative to the page's directory ``base``."""
    if embed:
        src = "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")
    else:
        src = "/".join(quote(part) for part in Path(os.path.relpath(path, base)).parts)
    return f'<img alt="{html.escape(path.name)}" loading="lazy" src="{src}">'


def _claim(held: bool) -> str:
    """A paper claim's comparison: it flags, it does not fail the scenario."""
    return "claim holds" if held else '<span class="note">claim not held (flag)</span>'


def _href(path: Path, base: Path) -> str:
    return "/".join(quote(part) for part in Path(os.path.relpath(path, base)).parts)


def _verdict(passed: bool) -> str:
    return '<span class="pass">pass</span>' if passed else '<span class="fail">FAIL</span>'


def _scenario_html(d: Path, s: dict, base: Path, embed: bool, problems: dict[Path, str]) -> str:
    out = [f'<h2 id="{html.escape(s["scenario"])}">{html.escape(s["scenario"])}</h2>',
           f"<p>{html.escape(s.get('description', ''))}</p>",
           f'<p class="note">file {html.escape(s.get("file", ""))}, written {html.escape(s.get("created", ""))}, '
           f'overall {_verdict(s.get("passed", False))}</p>']
    head = ("run", "target", "k", "k<sub>e</sub>", "&zeta;", "final err [mm]", "T<sub>s</sub> x [s]",
            "T<sub>s</sub> y [s]", "overshoot [mm]", "peak speed [m/s]", "path dev. [mm]",
            "max F [N]", "E monotone", "checks")
    out.append("<table><tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr>")
    for r in s["runs"]:
        c = r["controller"]
        ke = c["ke"] if not isinstance(c["ke"], list) else "vector"
        m = r.get("metrics")
        if m is None:
            cells = [f'<td class="l fail" colspan="9">{html.escape(r.get("error") or "failed")}</td>']
        else:
            cells = [f"<td>{_num(m['final_error_m'], 1e3)}</td>",
                     f"<td>{_num(m['settling_time_s']['x'])}</td>",
                     f"<td>{_num(m['settling_time_s']['y'])}</td>",
                     f"<td>{_num(m['overshoot_m'], 1e3, 1)}</td>",
                     f"<td>{_num(m['peak_speed_mps'])}</td>",
                     f"<td>{_num(m['max_path_deviation_m'], 1e3, 1)}</td>",
                     f"<td>{_num(m['max_force_N'], 1, 1)}</td>",
                     f"<td>{_num(m['energy_monotone']['value'])}</td>"]
        failed = [ch["source"] for ch in r.get("checks", []) if ch["passed"] is False and not ch.get("flag_only")]
        flags = [ch["source"] for ch in r.get("checks", []) if ch["passed"] is False and ch.get("flag_only")]
        checks = (_verdict(r["passed"]) + (" " + html.escape(", ".join(failed)) if failed else "")
                  + (f' <span class="note">(flag: {html.escape(", ".join(flags))})</span>' if flags else "")
                  + f' <span class="note">({len(r.get("checks", []))})</span>')
        bad = [f"{p.name}: {problems[p]}" for p, _ in _files_of(d, r) if p in problems]
        mark = "".join(f' <span class="fail">{html.escape(b)}</span>' for b in bad)
        out.append(f'<tr><td class="l">{html.escape(r["id"])}{mark}</td><td class="l">{html.escape(r["target_name"])}</td>'
                   f"<td>{_num(c['k'], digits=1)}</td><td>{_num(ke, digits=1)}</td><td>{_num(c['zeta'], digits=1)}</td>"
                   + "".join(cells) + f'<td class="l">{checks}</td></tr>')
    out.append("</table>")
    if s.get("comparisons"):
        out.append("<table><tr><th>comparison</th><th>target</th><th>run</th><th>value</th>"
                   "<th>&lt; factor &times;</th><th>run</th><th>value</th><th>result</th></tr>")
        for c in s["comparisons"]:
            out.append(f'<tr><td class="l">{html.escape(c.get("description") or c["check"])}</td>'
                       f'<td class="l">{html.escape(c["target"])}</td><td class="l">{html.escape(c["less_run"])}</td>'
                       f"<td>{_num(c['less_value'], digits=4)}</td><td>{_num(c['factor'], digits=2)}</td>"
                       f'<td class="l">{html.escape(c["than_run"])}</td><td>{_num(c["than_value"], digits=4)}</td>'
                       f"<td>{_verdict(c['passed']) if not c.get('flag_only') else _claim(c['passed'])}</td></tr>")
        out.append("</table>")
    plots = d / "plots"
    if plots.is_dir():
        for name in _SWEEP:
            if (plots / name).is_file():
                out.append(_img(plots / name, base, embed))
        for r in s["runs"]:
            figs = [plots / f"{kind}_{r['id']}.png" for kind in ("stick", "forces")]
            figs = [f for f in figs if f.is_file()]
            if figs:
                out.append(f"<details><summary>{html.escape(r['id'])}: stick figure and muscle forces</summary>"
                           + "".join(_img(f, base, embed) for f in figs) + "</details>")
    if (d / "stability.txt").is_file():
        out.append("<h3>Linear stability at the reached equilibria (reacharm stability)</h3>")
        out.append(f"<pre>{html.escape((d / 'stability.txt').read_text())}</pre>")
        out += [_img(d / name, base, embed) for name in _STABILITY if (d / name).is_file()]
    return "\n".join(out)


def _study_html(d: Path, s: dict, base: Path, embed: bool) -> str:
    """The section of one parameter study (``DIR/<name>/study.json``): its design and parameters,
    how many samples pass each check and comparison, its indices and its figures."""
    name = html.escape(s["study"])
    done = f"{s['samples_done']} of {s['count']} samples" if not s["complete"] else f"{s['samples_done']} samples"
    out = [f'<h2 id="study-{name}">study {name}</h2>', f"<p>{html.escape(s.get('description', ''))}</p>",
           f'<p class="note">file {html.escape(s.get("file", ""))}, written {html.escape(s.get("created", ""))}, '
           f'{html.escape(s["design"])} design, seed {s["seed"]}, {done} x {s["runs_per_sample"]} runs '
           f'({html.escape(s["engine"])} engine), {s["samples_failed"]} failed'
           + ("" if s["complete"] else ', <span class="fail">incomplete (interrupted)</span>')
           + f'; table: <a href="{_href(d / s["csv"], base)}">{html.escape(d.name)}/{s["csv"]}</a></p>']
    out.append("<table><tr><th>parameter</th><th>kind</th><th>min</th><th>max</th><th>scale</th><th>base</th>"
               "<th>unit</th></tr>")
    for p in s["parameters"]:
        out.append(f'<tr><td class="l">{html.escape(p["name"])}</td><td class="l">{p["kind"]}</td>'
                   f'<td>{p["min"]:g}</td><td>{p["max"]:g}</td><td class="l">{p["scale"]}</td><td>{p["base"]:g}</td>'
                   f'<td class="l">{html.escape(p["unit"])}</td></tr>')
    out.append("</table>")
    claims = []
    for c in s["checks"]:
        claims.append((c["source"], c["claim"] or c["kind"]))
    for c in s["comparisons"]:
        claims.append((c["source"], c["description"] or f"{c['metric']} comparison"))
    passing = s.get("claims_passing", {})
    if claims:
        curves = s.get("curves", [])
        out.append("<table><tr><th>check</th><th>claim</th><th>samples passing</th>"
                   + "".join(f"<th>holds for {html.escape(c['parameter'])}</th>" for c in curves) + "</tr>")
        out += [f'<tr><td class="l">{html.escape(src)}</td><td class="l">{html.escape(text)}</td>'
                f'<td>{passing.get(src, 0)} of {s["samples_done"]}</td>'
                + "".join(f'<td class="l">{where_holds(c["claims"][src]["holds"])}</td>' for c in curves)
                + "</tr>" for src, text in claims]
        out.append("</table>")
    for response, e in s["indices"].items():
        if "parameters" not in e:
            out.append(f'<p class="note">{html.escape(response)}: no indices: {html.escape(e["not_computed"])}</p>')
            continue
        keys = ("mu_star", "mu_star_conf", "sigma", "mu") if e["method"] == "morris" else ("S1", "S1_conf", "ST",
                                                                                          "ST_conf")
        rank = "mu_star" if e["method"] == "morris" else "ST"
        out.append(f"<table><tr><th>{html.escape(response)}</th>" + "".join(f"<th>{k}</th>" for k in keys) + "</tr>")
        for p, v in sorted(e["parameters"].items(), key=lambda kv: -kv[1][rank]):
            out.append(f'<tr><td class="l">{html.escape(p)}</td>' + "".join(f"<td>{v[k]:.4g}</td>" for k in keys)
                       + "</tr>")
        out.append("</table>")
    plots = d / "plots"
    if plots.is_dir():
        out += [_img(f, base, embed) for f in sorted(plots.glob("study_*.png"))]
    return "\n".join(out)


def _files_of(d: Path, r: dict) -> list[tuple[Path, object]]:
    """The files the run's summary entry names (run file, ellipsoid file, .npz or CSV), each
    with its check (path -> what is wrong, or None)."""
    files = []
    if run_file_of(r):
        files.append((d / run_file_of(r), lambda p: run_file_problem(p, r)))
    if ellipsoid_file_of(r):
        files.append((d / ellipsoid_file_of(r), ellipsoid_file_problem))
    return files


def read_results(results_dir: Path) -> tuple[list[tuple[Path, dict]], list[tuple[Path, str]]]:
    """The ``(scenario directory, summary)`` of every readable ``*/summary.json`` under
    ``results_dir`` and the ``(file, what is wrong)`` of every file that cannot be read as
    complete: summaries, run files, ellipsoid files."""
    results_dir = Path(results_dir)
    if not results_dir.is_dir():
        raise FileNotFoundError(f"{results_dir}: no such results directory")
    found, problems = [], []
    for summary in sorted(results_dir.glob("*/summary.json")):
        if summary.parent.name.startswith(".") or summary.parent.name.endswith(FAILED_SUFFIX):
            continue  # a run being written (temp dir), a replaced one, or a failed attempt beside kept results
        doc, problem = read_json(summary)
        problem = problem or summary_problem(doc)
        if problem:
            problems.append((summary, problem))
            continue
        found.append((summary.parent, doc))
        for r in doc["runs"]:
            for path, check in _files_of(summary.parent, r):
                why = check(path)
                if why:
                    problems.append((path, why))
    return found, problems


def render(results_dir: Path, *, base: Path | None = None, embed: bool = False) -> str:
    """The HTML text of the report of every ``*/summary.json`` under ``results_dir``.

    Figures are linked relative to ``base`` (the page's directory, default ``results_dir``),
    or embedded with ``embed``.
    """
    return _render(Path(results_dir), *read_results(results_dir), base=base, embed=embed)


def _render(results_dir: Path, found, problems, *, base: Path | None, embed: bool) -> str:
    """The page; a summary whose runs lack what the page shows joins ``problems`` (and is left out)."""
    base = Path(base or results_dir)
    studies = []
    for path in sorted(results_dir.glob("*/study.json")):
        if path.parent.name.startswith("."):
            continue
        doc, problem = read_json(path)
        if problem:
            problems = [*problems, (path, problem)]
        else:
            studies.append((path.parent, doc))
    bad = {p: why for p, why in problems}
    sections, shown = [], []
    for d, s in found:
        try:
            sections.append(_scenario_html(d, s, base, embed, bad))
            shown.append((d, s))
        except (KeyError, TypeError, AttributeError, ValueError) as e:
            problems.append((d / "summary.json", f"not a summary of `reacharm run`: {type(e).__name__}: {e}"))
    for d, s in studies:
        try:
            sections.append(_study_html(d, s, base, embed))
        except (KeyError, TypeError, AttributeError, ValueError) as e:
            problems.append((d / "study.json", f"not a study file of `reacharm study`: {type(e).__name__}: {e}"))
    found = shown
    if not found and not studies:
        listed = "; ".join(f"{p}: {why}" for p, why in problems)
        raise FileNotFoundError(f"{results_dir}: no readable */summary.json or */study.json "
                                + (f"({listed})" if listed else "(run `reacharm run` or `reacharm study` first)"))
    listing = ""
    if problems:
        items = "".join(f"<li>{html.escape(os.path.relpath(p, results_dir))}: {html.escape(why)}</li>"
                        for p, why in problems)
        listing = (f'<div class="problems"><p class="fail">{len(problems)} result file(s) are missing or cannot be '
                   "read as complete (deleted, cut short, or not written by reacharm); a summary listed here is "
                   "left out of the page, and the rows and figures of a run marked below come from its summary "
                   f"and figures, not from its damaged file:</p><ul>{items}</ul></div>\n")
    toc = "".join(f'<li><a href="#{html.escape(s["scenario"])}">{html.escape(s["scenario"])}</a> '
                  f'{_verdict(s.get("passed", False))}</li>' for _, s in found)
    toc += "".join(f'<li><a href="#study-{html.escape(s["study"])}">study {html.escape(s["study"])}</a></li>'
                   for _, s in studies)
    body = "\n".join(sections)
    note = found[0][1].get("notes", {}).get("settling_time_s", "") if found else ""
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>reacharm report</title>"
            f"<style>{_CSS}</style></head><body>\n<h1>reacharm results: {html.escape(str(results_dir))}</h1>\n"
            f"{listing}<ul>{toc}</ul>\n<p class=\"note\">{html.escape(note)}</p>\n"
            f"{body}\n</body></html>\n")


def write_report(results_dir, output=None, *, self_contained: bool = False) -> tuple[Path, list[tuple[Path, str]]]:
    """Write the report (default ``results_dir/report.html``) atomically; returns its path and
    the files that could not be read as complete (:func:`read_results`), which the page lists.

    ``self_contained`` embeds the figures instead of linking them.
    """
    results_dir = Path(results_dir)
    output = Path(output) if output else results_dir / "report.html"
    found, problems = read_results(results_dir)
    text = _render(results_dir, found, problems, base=output.resolve().parent, embed=self_contained)
    return replace_file(output, lambda p: p.write_text(text, encoding="utf-8")), problems
