"""The one plain-text table formatter, and the tables reacharm prints."""

from __future__ import annotations

from collections.abc import Sequence

from ..experiments.checks import counts_toward_pass

__all__ = ["format_rows", "number", "run_table", "comparison_lines", "study_lines", "where_holds"]


def format_rows(head: Sequence[str], rows: Sequence[Sequence]) -> str:
    """Columns padded to their widest cell, a dashed rule under the header."""
    lines = [tuple(head)] + [tuple(r) for r in rows]
    widths = [max(len(str(r[i])) for r in lines) for i in range(len(head))]
    out = ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip() for r in lines]
    out.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(out)


def number(v, scale: float = 1.0, digits: int = 2) -> str:
    """``v * scale`` with ``digits`` decimals; '-' for None; yes/NO for booleans."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    return f"{v * scale:.{digits}f}"


def run_table(rows: Sequence[tuple[str, object]]) -> str:
    """One line per run (scenario name, RunOutcome): metrics and pass/fail."""
    head = ("scenario", "run", "err mm", "Ts x s", "Ts y s", "over mm", "vmax m/s", "dev mm",
            "Fmax N", "E mono", "result")
    lines = []
    for scen, o in rows:
        m = o.metrics
        if m is None:
            lines.append((scen, o.spec.run_id) + ("-",) * 8 + ("FAILED",))
            continue
        failed = [c.source for c in o.checks if c.passed is False and counts_toward_pass(c)]
        idle = [c.source for c in o.checks if c.passed is None]
        flagged = [c for c in o.checks if c.passed is False and not counts_toward_pass(c)]
        verdict = "pass" if not failed else "FAIL " + ",".join(failed)
        if any(c.claim for c in flagged):
            verdict += " (claim not held: " + ",".join(c.source for c in flagged if c.claim) + ")"
        if any(not c.claim for c in flagged):  # e.g. outside the human range of motion
            verdict += " (flag: " + ",".join(c.source for c in flagged if not c.claim) + ")"
        if idle:
            verdict += " (not applicable: " + ",".join(idle) + ")"
        if not o.checks:
            verdict = "(no checks)"
        lines.append((
            scen, o.spec.run_id, number(m.final_error_m, 1e3), number(m.settling_time_s.x),
            number(m.settling_time_s.y), number(m.overshoot_m, 1e3, 1), number(m.peak_speed_mps),
            number(m.max_path_deviation_m, 1e3, 1), number(m.max_force_N, 1, 1),
            "n/a" if m.energy_monotone.value is None else number(m.energy_monotone.value), verdict,
        ))
    return format_rows(head, lines)


def comparison_lines(comparisons: Sequence[tuple[str, object]]) -> str:
    """One line per evaluated comparison (scenario name, :class:`~reacharm.experiments.checks.ComparisonOutcome`)."""
    return "\n".join(f"{scenario}: {c.message}" for scenario, c in comparisons)


def where_holds(intervals) -> str:
    """Intervals of a parameter in words: "0.03 to 0.045", "0.02, 0.04 to 0.05", or "nowhere"."""
    return ", ".join(f"{lo:g}" if lo == hi else f"{lo:g} to {hi:g}" for lo, hi in intervals) or "nowhere"


def study_lines(result) -> str:
    """What ``reacharm study`` prints for a :class:`~reacharm.experiments.studies.StudyResult`: the
    samples, how many pass each check and comparison, and the sensitivity indices."""
    study, rows = result.study, result.rows
    ok = sum(r["status"] == "ok" for r in rows)
    head = (f"== {result.name}: {study.design}, {len(rows)} samples x {len(result.scenario.runs)} runs "
            f"({result.engine} engine): {ok} ok, {len(rows) - ok} failed")
    if result.scenario.checks or result.scenario.comparisons:
        head += f"; {sum(r['passed'] for r in rows)} pass every check and comparison"
    out = [head]
    from ..experiments.studies import claims_passing

    passing = claims_passing(result)
    claims = [(c.source, c.claim or c.kind + (" (flags, does not fail)" if c.flags_only else ""),
               f"{passing[c.source]} of {len(rows)}") for c in result.scenario.checks]
    claims += [(c.source, c.description or f"{c.metric} comparison", f"{passing[c.source]} of {len(rows)}")
               for c in result.scenario.comparisons]
    if claims:
        out += ["", format_rows(("check", "claim", "samples passing"), claims)]
    lines, missing = [], []
    for response, e in result.indices.items():
        if "parameters" not in e:
            missing.append(f"{response}: no indices: {e['not_computed']}")
            continue
        if e["method"] == "morris":
            ranked = sorted(e["parameters"].items(), key=lambda kv: -kv[1]["mu_star"])
            lines += [(response, p, f"{v['mu_star']:.4g} +- {v['mu_star_conf']:.2g}", f"{v['sigma']:.4g}")
                      for p, v in ranked]
        else:
            ranked = sorted(e["parameters"].items(), key=lambda kv: -kv[1]["ST"])
            lines += [(response, p, f"{v['S1']:.3f} +- {v['S1_conf']:.3f}", f"{v['ST']:.3f} +- {v['ST_conf']:.3f}")
                      for p, v in ranked]
    if lines:
        head = (("response", "parameter", "mu* +- conf", "sigma") if study.design == "morris"
                else ("response", "parameter", "S1 +- conf", "ST +- conf"))
        out += ["", format_rows(head, lines)]
    out += missing
    regions = [f"{source} holds for {curve['parameter']} {where_holds(c['holds'])} (tried {curve['x'][0]:g} to "
               f"{curve['x'][-1]:g}" + "".join(f", {k} = {v:g}" for k, v in curve["fixed"].items()) + ")"
               for curve in result.curves for source, c in curve["claims"].items()]
    if regions:
        out += [""] + regions
    if result.written_to is not None:
        out += ["", f"results in {result.written_to} (study.csv, study.json, plots/)"]
    return "\n".join(out)
