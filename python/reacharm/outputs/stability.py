"""The files of ``reacharm stability``, next to what ``reacharm run`` writes::

    DIR/<scenario name>/stability.json       per run: equilibrium, modes, branch, decay, Eq. 33-38, monitors
    DIR/<scenario name>/stability.txt        the table printed on stdout
    DIR/<scenario name>/poles.png            pole map and time constants
    DIR/<scenario name>/energy.png           E(t) and V(t)

Each file is replaced atomically. The entries are
:class:`reacharm.experiments.stability_runs.StabilityEntry` objects, one per run; the JSON
lists their :meth:`~reacharm.experiments.stability_runs.StabilityEntry.to_dict`.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from ..analysis.stability import METHOD
from ..experiments.stability_runs import StabilityEntry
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


def _pct(v) -> str:
    return "-" if v is None else f"{100 * v:+.2f}"


def format_table(entries: Sequence[StabilityEntry]) -> str:
    """The readable summary: one row per run, then every run's eigenvalues with wn, zeta, tau,
    its branch and the conditions of Eq. (33)-(35) and (38)."""
    entries = [e.to_dict() for e in entries]
    head = ["run", "status", "theta_eq [deg]", "run end to eq. [deg]", "self-motion [1/s]", "stable",
            "slowest avg. [1/s]", "branch kept", "self-cons.", "branch [1/s]", "predicted by", "NL rate [1/s]",
            "error [%]", "steady", "gamma Eq. 33-35 [1/s]", "V rate [1/s]"]
    rows = []
    for e in entries:
        if e["status"] != "ok":
            rows.append([e["id"], e["status"]] + ["-"] * (len(head) - 2))
            continue
        cmp_, b, pred, f = e["comparison"], e["branch"], e["prediction"], e["feasibility"]
        rows.append([
            e["id"], "ok", " ".join(f"{d:.2f}" for d in e["equilibrium"]["theta_deg"]),
            _num(e["rest"]["run_end_distance_deg"], "{:.2g}"),
            _cplx(e["self_motion_eigenvalue"]), "yes" if e["stable_on_manifold"] else "NO",
            _cplx(e["slowest_eigenvalue"]), "yes" if b.get("kept") else "no",
            "yes" if b.get("self_consistent") else "no", _num(cmp_["branch_rate_per_s"], "{:.4f}"),
            pred["model"], _num(cmp_["nonlinear_rate_per_s"], "{:.4f}"), _pct(pred["relative_error"]),
            {True: "yes", False: "no", None: "-"}[e["nonlinear_decay"]["steady"]],
            _num(f.get("gamma_per_s"), "{:.3g}") if f.get("feasible") else "infeasible",
            _num((f.get("eq38") or {}).get("rate_per_s"), "{:.3g}"),
        ])
    lines = format_rows(head, rows).split("\n")
    for e in entries:
        lines.append("")
        if e["status"] != "ok":
            lines.append(f"{e['id']}: {e['error']}")
            continue
        rest = e["rest"]
        lines.append(f"{e['id']}: closed loop at theta_eq (|x - x_d| = {e['equilibrium']['error_m']:.1e} m), "
                     f"reached {rest['continued_s']:g} s after the run's end (which was "
                     f"{rest['run_end_error_m'] * 1e3:.3g} mm from the target, {rest['run_end_distance_deg']:.3g} deg "
                     f"from theta_eq); averaged branch (c = 1.25/b):")
        for md in e["modes"]:
            tag = "  <- self-motion, along null(J)" if md["self_motion"] else ""
            lines.append(f"  {_cplx(md['eigenvalue']):>22}  wn {md['wn_rad_s']:9.4g} rad/s  "
                         f"zeta {md['zeta']:7.3f}  tau {_num(md['time_constant_s'], '{:.4g}'):>9} s{tag}")
        b = e["branch"]
        if b.get("eigenvalues"):
            lines.append(f"  branch of the decay window (lengthening muscles {b['lengthening_muscles']}, "
                         f"{b['patterns_in_window']} sign pattern(s) in the window, kept from {b['kept_from_s']:.2f} s): "
                         + ", ".join(_cplx(l) for l in b["eigenvalues"]))
        pred = e["prediction"]
        lines.append(f"  prediction: {pred['model']} ({pred['why']}): {_num(pred['rate_per_s'], '{:.4f}')} 1/s "
                     f"against {_num(e['comparison']['nonlinear_rate_per_s'], '{:.4f}')} 1/s measured")
        f = e["feasibility"]
        if f.get("samples"):
            eq38 = (f.get("eq38") or {}).get("rate_per_s")
            lines.append(f"  Eq. (32)-(35) from t = {f['from_s']:.3f} s ({f['samples']} samples): zeta0 = "
                         f"{f['zeta0']:.3g}; " + (f"feasible: beta = {f['beta']:.3g}, gamma = {f['gamma_per_s']:.3g} 1/s "
                                                 f"(Eq. {f['binding']['equation']} binds at t = {f['binding']['time_s']:.2f} s); "
                                                 f"V decays at {_num(eq38, '{:.3g}')} 1/s (Eq. 38: >= gamma)"
                                                 if f["feasible"] else "no beta, gamma > 0 satisfies them"))
        mon = e["monitors"]
        lines.append(f"  E monotone while unsaturated: {mon['energy_monotone']['value']}; "
                     f"V (beta = {mon['beta']:.3g}) positive: {mon['V_positive']}, "
                     f"max increase {mon['V_max_increase_J']:.2e} J, gamma (Eq. 38) {_num(mon['gamma_per_s'])} 1/s")
    return "\n".join(lines)


def write_outputs(out_dir: Path, scenario, entries: Sequence[StabilityEntry], *, fmu: Path | None = None,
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
        "runs": [e.to_dict() for e in entries],
        "all_stable_on_manifold": all(e.stable_on_manifold for e in entries),
    }, digits=None)
    files["json"] = replace_file(d / "stability.json", lambda p: p.write_text(json.dumps(doc, indent=2) + "\n"))
    table = format_table(entries)
    files["table"] = replace_file(d / "stability.txt", lambda p: p.write_text(table + "\n"))
    files["poles"] = replace_file(d / "poles.png", lambda p: figures_stability.plot_poles(entries, p, scenario.name))
    if any(e.series is not None for e in entries):
        files["energy"] = replace_file(d / "energy.png", lambda p: figures_stability.plot_energy(entries, p, scenario.name))
    return files
