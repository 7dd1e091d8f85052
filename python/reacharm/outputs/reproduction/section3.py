"""Section 3 (no figure): stability on the self-motion manifold, from ``stability.json``."""

from __future__ import annotations

import html
from collections.abc import Sequence

from .data import PAPER_SCENARIOS
from .verdicts import NOT_COMPARABLE, Claim, verdict

__all__ = ["section3", "stability_table"]


def _looseness(feasible: list[dict]) -> str:
    """How much the guaranteed decay of Eq. (38) says: its rate gamma against V's measured decay rate."""
    pairs = [(r["feasibility"]["gamma_per_s"], (r["feasibility"].get("eq38") or {}).get("rate_per_s"))
             for r in feasible]
    ratios = [m / g for g, m in pairs if m is not None and g and g > 0]
    if not ratios:
        return ""
    measured = [m for _, m in pairs if m is not None]
    text = (f"V decays at {min(measured):.2g} ... {max(measured):.2g} 1/s measured, {min(ratios):.3g} to "
            f"{max(ratios):.3g} times the guaranteed rate gamma")
    if min(ratios) > 10:
        text += (f": the guarantee holds but is loose, at least {min(ratios):.3g} x slower than every run, so "
                 f"Eq. (38) says little about how fast a reach settles")
    return text + " (zeta0 of Eq. 32 measured along each run; h of Eq. 24 re-derived from Eq. 21-23)"


def section3(R) -> tuple[list[Claim], list[dict]]:
    """Stability on the manifold from ``stability.json`` of every paper scenario that has one."""
    rows = []
    for scenario in PAPER_SCENARIOS:
        st = R.stability(scenario)
        if st is None:
            continue
        for rid, e in st.items():
            rows.append({"scenario": scenario, **e})
    if not rows:
        return [Claim("Section 3: the closed loop is stable on the self-motion manifold.", "-", NOT_COMPARABLE,
                      "no stability.json: run `reacharm stability` on the paper scenarios")], []
    ok = [r for r in rows if r["status"] == "ok"]
    stable = [r for r in ok if r["stable_on_manifold"]]
    mono = [r for r in ok if r["monitors"]["energy_monotone"]["value"]]
    feas = [r for r in ok if r["feasibility"].get("feasible")]
    eq38 = [r for r in feas if (r["feasibility"].get("eq38") or {}).get("rate_per_s") is not None
            and r["feasibility"]["eq38"]["rate_per_s"] >= r["feasibility"]["gamma_per_s"]]
    kept = [r for r in ok if r["prediction"]["model"] == "branch" and r["prediction"]["steady"]]
    worst = max((abs(r["prediction"]["relative_error"]) for r in kept), default=None)
    gam = [r["feasibility"]["gamma_per_s"] for r in feas]
    claims = [
        Claim("The end point converges: dx -> 0 and theta_dot -> 0; the rest states form the self-motion manifold, "
              "on which the equilibrium is stable (Definitions 1-2).",
              f"{len(stable)} of {len(rows)} runs stable on the manifold (one zero eigenvalue along null(J), the "
              f"others with Re < 0)", verdict(len(stable) == len(rows))),
        Claim("E(t) of Eq. (19) does not increase (passivity, Eq. 18-20).",
              f"{len(mono)} of {len(ok)} runs: E never increases over a step without saturation",
              verdict(len(mono) == len(ok))),
        Claim("k, beta, gamma and ke can be chosen to satisfy Eq. (33)-(35); then V(t) <= exp(-gamma t) V(0) "
              "(Eq. 38).",
              f"feasible in {len(feas)} of {len(ok)} runs (gamma {min(gam):.2g} ... {max(gam):.2g} 1/s on the "
              f"unsaturated tail); the measured V decays at least at gamma in {len(eq38)} of {len(feas)}"
              if feas else "infeasible in every run",
              verdict(len(feas) == len(ok) and len(eq38) == len(feas)),
              _looseness(feas)),
        Claim("(Ours, docs/model.md) Near rest the closed loop is piecewise linear; the branch the motion stays in "
              "predicts its decay.",
              f"{len(kept)} runs keep one sign pattern with one mode left; their branch matches the nonlinear decay "
              f"within {worst * 100:.2f} %" if kept else "no run keeps one sign pattern",
              verdict(bool(kept) and worst < 0.01)),
    ]
    return claims, rows


def stability_table(rows: Sequence[dict]) -> str:
    head = ("scenario", "run", "stable", "predicted by", "predicted [1/s]", "nonlinear [1/s]", "error",
            "steady decay", "averaged [1/s]", "run end to eq. [deg]", "gamma Eq. 33-35 [1/s]", "V decay [1/s]")
    out = ["<table><tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr>"]
    for r in rows:
        if r["status"] != "ok":
            out.append(f"<tr><td>{r['scenario']}</td><td>{html.escape(r['id'])}</td><td colspan=10>"
                       f"{html.escape(r['status'])}: {html.escape(str(r.get('error')))}</td></tr>")
            continue
        p, c, f = r["prediction"], r["comparison"], r["feasibility"]
        num = lambda v, d=4: "-" if v is None else f"{v:.{d}f}"  # noqa: E731
        err = "-" if p["relative_error"] is None else f"{100 * p['relative_error']:+.2f} %"
        steady = {True: "yes", False: "no", None: "-"}[p["steady"]]
        out.append(
            f"<tr><td>{r['scenario']}</td><td>{html.escape(r['id'])}</td><td>{'yes' if r['stable_on_manifold'] else 'NO'}</td>"
            f"<td>{p['model']}</td><td>{num(p['rate_per_s'])}</td><td>{num(c['nonlinear_rate_per_s'])}</td>"
            f"<td>{err}</td><td>{steady}</td><td>{num(c['linear_rate_per_s'])}</td>"
            f"<td>{r['rest']['run_end_distance_deg']:.2g}</td>"
            f"<td>{num(f.get('gamma_per_s'), 3) if f.get('feasible') else 'infeasible'}</td>"
            f"<td>{num((f.get('eq38') or {}).get('rate_per_s'), 3)}</td></tr>")
    out.append("</table>")
    return "".join(out)
