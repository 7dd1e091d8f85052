"""The files of ``reacharm stability``, next to what ``reacharm run`` writes::

    DIR/<scenario name>/stability.json       per run: equilibrium, modes, decay, monitors
    DIR/<scenario name>/stability.txt        the table printed on stdout
    DIR/<scenario name>/poles.png            pole map and time constants
    DIR/<scenario name>/energy.png           E(t) and V(t)

Each file is replaced atomically. The entries are plain dicts, one per run: the run's
description, ``status`` (``ok``, ``run failed``, ``no equilibrium``, ``analysis failed``),
``error``, and for analysed runs :meth:`reacharm.analysis.stability.StabilityAnalysis.describe`.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from ..analysis.stability import METHOD
from . import figures_stability, jsonio
from .atomic import replace_file
from .results import provenance
from .tables import format_rows

__all__ = ["format_table", "write_outputs"]


def _num(v, fmt="{:.4g}") -> str:
    return "-" if v is None else fmt.format(v)


def _cplx(p) -> str:
    if p is None:
        return "-"
    re, im = p
    return f"{re:.4g}" if im == 0 else f"{re:.4g}{im:+.4g}j"


def format_table(entries: Sequence[dict]) -> str:
    """The readable summary: one row per run, then every run's eigenvalues with wn, zeta, tau."""
    head = ["run", "status", "theta_eq [deg]", "self-motion [1/s]", "to null(J) [deg]",
            "slowest [1/s]", "tau_slow [s]", "tau_branch [s]", "NL rate [1/s]", "tau_NL [s]",
            "NL fit R2", "stable on manifold"]
    rows = [head]
    for e in entries:
        if e["status"] != "ok":
            rows.append([e["id"], e["status"]] + ["-"] * (len(head) - 3) + ["no"])
            continue
        cmp_ = e["comparison"]
        rows.append([
            e["id"], "ok", " ".join(f"{d:.2f}" for d in e["equilibrium"]["theta_deg"]),
            _cplx(e["self_motion_eigenvalue"]), _num(e["self_motion_angle_to_null_J_deg"], "{:.1e}"),
            _cplx(e["slowest_eigenvalue"]), _num(e["slowest_time_constant_s"], "{:.3f}"),
            _num(e["branch"]["slowest_time_constant_s"] if e["branch"] else None, "{:.3f}"),
            _num(cmp_["nonlinear_rate_per_s"], "{:.4f}"), _num(cmp_["nonlinear_time_constant_s"], "{:.3f}"),
            _num(e["nonlinear_decay"]["r2"], "{:.3f}"), "yes" if e["stable_on_manifold"] else "NO",
        ])
    lines = format_rows(head, rows[1:]).split("\n")
    for e in entries:
        lines.append("")
        if e["status"] != "ok":
            lines.append(f"{e['id']}: {e['error']}")
            continue
        lines.append(f"{e['id']}: eigenvalues of the closed loop at theta_eq "
                     f"(|x - x_d| = {e['equilibrium']['error_m']:.1e} m)")
        for md in e["modes"]:
            tag = "  <- self-motion, along null(J)" if md["self_motion"] else ""
            lines.append(f"  {_cplx(md['eigenvalue']):>22}  wn {md['wn_rad_s']:9.4g} rad/s  "
                         f"zeta {md['zeta']:7.3f}  tau {_num(md['time_constant_s'], '{:.4g}'):>9} s{tag}")
        mon = e["monitors"]
        lines.append(f"  E monotone while unsaturated: {mon['energy_monotone']['value']}; "
                     f"V (beta = {mon['beta']:.3g}) positive: {mon['V_positive']}, "
                     f"max increase {mon['V_max_increase_J']:.2e} J, gamma (Eq. 38) {_num(mon['gamma_per_s'])} 1/s")
    return "\n".join(lines)


def write_outputs(out_dir: Path, scenario, entries: Sequence[dict], *, fmu: Path | None = None,
                  t_end: float | None = None, defaults: dict[str, float] | None = None) -> dict[str, Path]:
    """JSON, table, pole map and energy plot into ``out_dir/<scenario name>``.

    ``defaults`` (the FMU's parameter defaults) go into the JSON once; each run lists its
    overrides.
    """
    d = Path(out_dir) / scenario.name
    d.mkdir(parents=True, exist_ok=True)
    files = {}
    doc = jsonio.jsonable({
        **provenance(scenario, fmu),
        "t_end_override_s": t_end,
        "fmu_parameter_defaults": defaults,
        "method": METHOD,
        "runs": list(entries),
        "all_stable_on_manifold": all(e["status"] == "ok" and e["stable_on_manifold"] for e in entries),
    }, digits=None)
    files["json"] = replace_file(d / "stability.json", lambda p: p.write_text(json.dumps(doc, indent=2) + "\n"))
    table = format_table(entries)
    files["table"] = replace_file(d / "stability.txt", lambda p: p.write_text(table + "\n"))
    files["poles"] = replace_file(d / "poles.png", lambda p: figures_stability.plot_poles(entries, p, scenario.name))
    if any("_series" in e for e in entries):
        files["energy"] = replace_file(d / "energy.png", lambda p: figures_stability.plot_energy(entries, p, scenario.name))
    return files
