"""The one plain-text table formatter, and the tables reacharm prints."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["format_rows", "number", "run_table", "comparison_lines"]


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
        failed = [c.source for c in o.checks if c.passed is False]
        idle = [c.source for c in o.checks if c.passed is None]
        verdict = "pass" if not failed else "FAIL " + ",".join(failed)
        if idle:
            verdict += " (not applicable: " + ",".join(idle) + ")"
        if not o.checks:
            verdict = "(no checks)"
        lines.append((
            scen, o.spec.run_id, number(m["final_error_m"], 1e3), number(m["settling_time_s"]["x"]),
            number(m["settling_time_s"]["y"]), number(m["overshoot_m"], 1e3, 1), number(m["peak_speed_mps"]),
            number(m["max_path_deviation_m"], 1e3, 1), number(m["max_force_N"], 1, 1),
            "n/a" if m["energy_monotone"]["value"] is None else number(m["energy_monotone"]["value"]), verdict,
        ))
    return format_rows(head, lines)


def _short(v) -> str:
    return "-" if v is None else f"{v:.4g}"


def comparison_lines(comparisons: Sequence[dict]) -> str:
    """One line per evaluated comparison (each dict carries its ``scenario``)."""
    lines = []
    for c in comparisons:
        lines.append(
            f"{c['scenario']}: {c['metric'] if 'metric' in c else c['check']} [{c['target']}] "
            f"{c['less_run']} = {_short(c['less_value'])} < {c['factor']:g} x {c['than_run']} = "
            f"{_short(c['than_value'])}: {'pass' if c['passed'] else 'FAIL'}"
        )
    return "\n".join(lines)
