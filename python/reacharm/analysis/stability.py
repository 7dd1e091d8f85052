"""Linear stability of a finished reach on its self-motion manifold (Sections 3, 5, 6).

:func:`analyze` takes a run's result (:class:`reacharm.engines.RunResult`) and returns a
:class:`StabilityAnalysis`:

* the equilibrium the trajectory converges to: the run's last state continued on the
  continuous closed loop until the motion has died out, then refined by Newton on the FMU's
  derivatives, and how far the run's end was from it (a run stopped on its way to rest
  would otherwise put Newton on another point of the self-motion manifold);
* the closed loop linearised there with the averaged muscle branch (c = 1.25/b, the
  describing-function gain of a motion through vm = 0; ``system``, ``modes``), and on the
  branch the nonlinear run actually stays in while it decays (``branch_*``): the cone of
  the sign pattern of the muscle velocities W^T theta_dot over the decay window, with a
  self-consistency flag (the branch's slowest mode lies in that cone);
* the decay rate of |x - x_d| of the nonlinear run beside the rate the linear analysis
  predicts (:meth:`StabilityAnalysis.prediction`: the branch where the motion keeps its
  sign pattern and the branch is self-consistent, the averaged system for an oscillating
  slowest mode);
* the self-motion eigenvalue (zero, eigenvector along null(J)) and whether every other
  eigenvalue has Re < 0: "stable on a manifold" (Section 3);
* Eq. (32)-(35) evaluated along the run and the measured decay of V against Eq. (38)
  (:mod:`reacharm.analysis.feasibility`), and the E(t), V(t) monitors
  (:mod:`reacharm.analysis.lyapunov`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..engines.modelexchange import ModelExchange
from . import feasibility, lyapunov

if TYPE_CHECKING:  # python-control takes ~1 s to import: .linear and .modes are imported when analysing
    import control

    from .linear import Equilibrium
    from .modes import ModeAnalysis

__all__ = ["METHOD", "StabilityAnalysis", "analyze", "system_name", "WINDOW_SAMPLES"]

METHOD = {
    "plant": "A, B, C, D from the FMU's directional derivatives (Model Exchange: fmi2GetDirectionalDerivative, "
             "fmi3GetDirectionalDerivative for an FMI 3.0 FMU) at the equilibrium; at rest "
             "the average of the exact Jacobians at omega = +-1e-6 rad/s d (d with every vm_i != 0), "
             "because the FMU's derivative at exactly vm = 0 takes sign(0) = 0 and the shortening branch",
    "controller": "Eq. (14)/(43) differentiated by central differences with respect to x, v, J, W, p and x_d; "
                  "rows of inputs saturated at 0 are zero",
    "closed_loop": "control.interconnect of plant and controller, states theta[1..3], omega[1..3]",
    "equilibrium": "the run's last state continued on the continuous closed loop (FMU derivatives, LSODA) "
                   "until |omega| <= 1e-9 rad/s, then Newton with minimum-norm (pseudo-inverse) steps on "
                   "der(omega)(theta, 0) = 0",
    "self_motion": "eigenvalue of smallest modulus, |lambda| <= zero tolerance, theta part of its eigenvector "
                   "within 2 deg of null(J)",
    "stable_on_manifold": "every eigenvalue other than the self-motion one has Re < -zero tolerance",
    "averaged": "c = 1.25/b for every muscle: the mean of the two branches, the describing-function gain of an "
                "oscillation through vm = 0",
    "branch": "one-sided linearisation on the cone of the sign pattern of vm = W^T theta_dot that the run has at "
              "the end of its decay window (lengthening muscles c = 2.25/b, shortening 0.25/b); 'kept': the "
              "pattern is the same at every sample of the window; 'self_consistent': the velocity part of the "
              "branch's slowest eigenvector has that pattern (up to its sign)",
    "prediction": "the branch when the motion keeps its pattern and the branch is self-consistent; the averaged "
                  "system when the slowest mode oscillates or the motion changes cone",
    "nonlinear_decay": "slope of log|x - x_d| over the last 40 % of the samples above 1e-8 m (through the "
                       "local maxima when the error oscillates); 'steady': both halves of the window agree "
                       "within 1 %",
    "feasibility": "Eq. (33)-(35) with zeta0 of Eq. (32) at every 10th sample of the run's unsaturated tail, "
                   "beta scanned; the measured decay of V (Eq. 29) on the same tail against gamma (Eq. 38)",
}

WINDOW_SAMPLES = 400
"""At most this many samples of the decay window are evaluated for the sign pattern."""


def _pair(z) -> list[float] | None:
    return None if z is None else [float(np.real(z)), float(np.imag(z))]


def system_name(kind: str, label: str) -> str:
    """A python-control system name from a run id (which may hold '.', e.g. grid targets)."""
    return f"{kind}_" + "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in label)


def _rate(modes) -> float | None:
    tc = None if modes is None else modes.slowest_time_constant_s
    return None if tc is None else 1.0 / tc


@dataclass
class StabilityAnalysis:
    """The linear analysis of one run at the equilibrium its trajectory converges to.

    ``system`` is the closed loop linearised with the averaged muscle branch (c = 1.25/b,
    states theta[i], omega[i], input xd, output x), ``modes`` its
    :class:`~reacharm.analysis.modes.ModeAnalysis`; ``branch_system``/``branch_modes`` the
    one-sided linearisation on the cone the run stays in while it decays (``branch`` says
    which, whether the run keeps it and whether the branch is self-consistent); ``rest`` the
    continuation of the run to rest; ``decay`` the fit of the nonlinear run's late error
    decay; ``feasibility`` Eq. (32)-(35) and (38); ``monitors`` E(t), V(t) and their summary.
    """

    run_id: str
    equilibrium: Equilibrium
    rest: dict
    system: control.StateSpace
    modes: ModeAnalysis
    branch: dict
    branch_system: control.StateSpace | None
    branch_modes: ModeAnalysis | None
    decay: dict
    feasibility: dict
    monitors: dict

    @property
    def stable_on_manifold(self) -> bool:
        return bool(self.modes.stable_on_manifold)

    @property
    def branch_direction(self) -> np.ndarray | None:
        d = self.branch.get("direction")
        return None if d is None else np.asarray(d)

    def prediction(self) -> dict:
        """Which linear system predicts the run's decay, why, and how well.

        The branch when the motion keeps its sign pattern and the branch's slowest (real) mode
        lies in that cone; otherwise the averaged system (c = 1.25/b), the describing-function
        gain of a motion through vm = 0. ``steady`` repeats whether one mode is left in the
        fit window: where it is not, the fitted rate mixes modes and no linear rate matches it.
        """
        nl = self.decay["rate_per_s"]
        slow = self.modes.slowest_eigenvalue
        if self.branch.get("kept") and self.branch.get("self_consistent"):
            model, rate = "branch", self.branch["mode_rate_per_s"]
            why = ("the motion keeps its sign pattern over the decay window and the branch's slowest mode "
                   "lies in that cone")
        else:
            model, rate = "averaged", _rate(self.modes)
            if slow is not None and slow.imag != 0:
                why = ("the slowest mode oscillates: the muscle velocities pass through vm = 0, where the "
                       "describing-function gain is the mean c = 1.25/b")
            elif not self.branch.get("kept"):
                why = (f"the motion changes cone in the decay window "
                       f"({self.branch.get('patterns_in_window')} sign patterns)")
            else:
                why = "the branch's slowest mode leaves the branch's cone (not self-consistent)"
        return {"model": model, "why": why, "rate_per_s": rate, "steady": self.decay.get("steady"),
                "relative_error": (nl - rate) / rate if nl is not None and rate else None}

    def comparison(self) -> dict:
        """Linear against nonlinear decay rates (1/s) and their ratios."""
        lin, br, nl = _rate(self.modes), self.branch.get("mode_rate_per_s"), self.decay["rate_per_s"]
        slow = self.modes.slowest_eigenvalue
        window = self.decay["window_s"][1] - self.decay["window_s"][0]
        pred = self.prediction()
        return {
            "linear_rate_per_s": lin,
            "branch_rate_per_s": br,
            "nonlinear_rate_per_s": nl,
            "nonlinear_time_constant_s": self.decay["time_constant_s"],
            "ratio_nonlinear_to_linear": nl / lin if nl and lin else None,
            "ratio_nonlinear_to_branch": nl / br if nl and br else None,
            "predicted_by": pred["model"],
            "predicted_rate_per_s": pred["rate_per_s"],
            "prediction_relative_error": pred["relative_error"],
            "slowest_mode_periods_in_window": (None if slow is None or slow.imag == 0
                                               else abs(slow.imag) * window / (2 * np.pi)),
        }

    def describe(self) -> dict:
        """Plain data for ``stability.json`` (the monitors' series stay in :attr:`monitors`)."""
        eq = self.equilibrium
        out = {"equilibrium": eq.describe(), "theta": eq.theta.tolist(), "rest": self.rest, **self.modes.describe(),
               "nonlinear_decay": self.decay}
        branch = dict(self.branch)
        mb = self.branch_modes
        if mb is not None:
            branch.update({
                "eigenvalues": [_pair(l) for l in mb.eigenvalues],
                "self_motion_eigenvalue": _pair(mb.self_motion_eigenvalue),
                "stable_on_manifold": mb.stable_on_manifold,
                "slowest_eigenvalue": _pair(mb.slowest_eigenvalue),
                "slowest_time_constant_s": mb.slowest_time_constant_s,
            })
        out["branch"] = branch
        out["prediction"] = self.prediction()
        out["comparison"] = self.comparison()
        out["feasibility"] = self.feasibility
        out["monitors"] = self.monitors["summary"]
        return out


def _window_patterns(me, result, window) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample indices of the decay window and the sign pattern of vm (FMU output) at each."""
    from . import linear

    t0, t1 = window
    idx = np.flatnonzero((result.time >= t0) & (result.time <= t1))
    if len(idx) > WINDOW_SAMPLES:
        idx = idx[np.unique(np.linspace(0, len(idx) - 1, WINDOW_SAMPLES).round().astype(int))]
    if "W" in result:  # the run logged the moment arms
        W = np.asarray(result["W"])[idx]
    else:
        names = [f"W[{i},{j}]" for i in (1, 2, 3) for j in range(1, 10)]
        u = np.zeros(len(me.input_names))
        W = np.array([[me.outputs(np.concatenate([result.theta[i], result.omega[i]]), u, names)[n] for n in names]
                      for i in idx]).reshape(len(idx), 3, 9)
    return idx, W, linear.sign_pattern(W, result.omega[idx])


def _slowest_real(modes, rtol: float = 0.01) -> int | None:
    """The slowest mode if it is real; else a real mode decaying within ``rtol`` as slowly (a real
    mode and a complex pair at the same rate: a motion that keeps its cone follows the real one)."""
    slow = modes.slowest
    if slow is None:
        return None
    lam = modes.eigenvalues
    if lam[slow].imag == 0:
        return slow
    real = [i for i in range(len(lam)) if i != modes.self_motion and lam[i].imag == 0
            and lam[i].real >= (1 + rtol) * lam[slow].real]
    return max(real, key=lambda i: lam[i].real) if real else None


def _branch(me, result, decay, eq, J) -> tuple[dict, control.StateSpace | None, ModeAnalysis | None, dict]:
    """The cone the run stays in over its decay window, its linearisation and self-consistency.

    When the sign pattern changes inside the window but the last pattern holds over at least
    the later half of it, the decay is refitted on that final stretch: that is the cone the
    motion stays in. Returns the branch's description, system, modes and the decay fit used.
    """
    from . import linear, modes as eigen

    idx, W, patterns = _window_patterns(me, result, decay["window_s"])
    if len(idx) == 0 or not np.any(result.omega[idx[-1]]):
        return {"direction": None, "kept": False, "patterns_in_window": 0}, None, None, decay
    pattern = patterns[-1]
    distinct = {tuple(p) for p in patterns}
    differs = np.flatnonzero(np.any(patterns != pattern, axis=1))
    kept_from = float(result.time[idx[differs[-1] + 1]]) if differs.size else decay["window_s"][0]
    t0, t1 = decay["window_s"]
    kept = bool(np.all(pattern != 0)) and kept_from <= 0.5 * (t0 + t1)
    if kept and differs.size:
        k = int(np.searchsorted(result.time, kept_from))
        decay = {**eigen.nonlinear_decay(result.time[k:], result.x[k:], result.target, fraction=1.0),
                 "refitted_from_s": kept_from}
    direction = result.omega[idx[-1]] / np.linalg.norm(result.omega[idx[-1]])
    c, target = result.controller, np.asarray(result.target, dtype=float)
    sys_b = linear.linearize_closed_loop(me, c, target, eq.state, rest="one-sided", direction=direction,
                                         name=system_name("closed_loop_branch", result.run_id))
    modes_b = eigen.modes(sys_b, J)
    consistent, mode_pattern = False, None
    slow = _slowest_real(modes_b)
    if slow is not None:
        v = modes_b.eigenvectors[3:, slow]
        v = np.real(v * np.conj(v[np.argmax(np.abs(v))]))
        mode_pattern = linear.sign_pattern(W[-1], v)
        consistent = bool(np.array_equal(mode_pattern, pattern) or np.array_equal(mode_pattern, -pattern))
    info = {
        "direction": direction.tolist(),
        "sign_pattern": pattern.tolist(),
        "lengthening_muscles": [int(i) + 1 for i in np.flatnonzero(pattern < 0)],
        "kept": kept,
        "kept_from_s": kept_from,
        "patterns_in_window": len(distinct),
        "window_s": decay["window_s"],
        "self_consistent": consistent,
        "mode_eigenvalue": None if slow is None else _pair(modes_b.eigenvalues[slow]),
        "mode_rate_per_s": None if slow is None else float(-modes_b.eigenvalues[slow].real),
        "slowest_mode_sign_pattern": None if mode_pattern is None else mode_pattern.tolist(),
    }
    return info, sys_b, modes_b, decay


def analyze(result, plant=None, *, label: str = "", closed_loop=None) -> StabilityAnalysis:
    """Equilibrium, modes, branch, decay comparison, Eq. (32)-(38) and monitors of one finished run.

    ``plant`` is the plant FMU (path) or a :class:`ModelExchange` of it with the run's
    parameters; default: the default plant FMU. The run must have logged the Lyapunov
    monitor's outputs (:data:`reacharm.analysis.lyapunov.OUTPUTS`). ``closed_loop``, an fmu
    engine of the same arm, continues the run to rest in the FMU (:func:`~.linear.continue_on_engine`)
    instead of integrating the plant FMU's Model Exchange under the Python controller. Raises
    :class:`reacharm.analysis.linear.EquilibriumError` when the run cannot be continued to
    rest or there is no equilibrium where it comes to rest.
    """
    from . import linear, modes as eigen  # python-control takes ~1 s to import: only the analysis needs it

    missing = [n for n in lyapunov.OUTPUTS if n not in result]
    if missing:
        raise ValueError(f"run {result.run_id!r} did not log the FMU outputs {', '.join(missing)} the "
                         f"Lyapunov monitor reads: run it with outputs={list(lyapunov.OUTPUTS)}")
    own = not isinstance(plant, ModelExchange)
    if own:
        if plant is None:
            from ..engines import ArmModel

            plant = ArmModel.default().path
        me = ModelExchange(plant, parameters=result.parameters, instance_name="stability")
    else:
        me = plant
    try:
        c, target = result.controller, np.asarray(result.target, dtype=float)
        label = label or result.run_id
        end = np.concatenate([result.theta[-1], result.omega[-1]])
        if closed_loop is not None:  # the closed-loop FMU continues the run (l0 fixed: it would follow theta0)
            names = [f"l0[{i}]" for i in range(1, 10)]
            fixed = {**dict(result.parameters), **me.get_by_name(names)}
            cont = linear.continue_on_engine(closed_loop, c, target, end, fixed)
        else:
            cont = linear.continue_to_rest(me, c, target, end)
        eq = linear.find_equilibrium(me, c, target, cont["state"][:3], label=f"run {label!r}")
        rest = {
            "continued_s": cont["time_s"], "omega_norm_rad_s": cont["omega_norm"], "converged": cont["converged"],
            "run_end_distance_rad": float(np.linalg.norm(eq.theta - result.theta[-1])),
            "run_end_distance_deg": float(np.degrees(np.linalg.norm(eq.theta - result.theta[-1]))),
            "run_end_error_m": float(np.linalg.norm(result.x[-1] - target)),
            "run_end_omega_rad_s": float(np.linalg.norm(result.omega[-1])),
            "newton_from_run_end_theta_deg": None,
        }
        try:  # where Newton lands from the run's own end: the point the continuation corrects
            rest["newton_from_run_end_theta_deg"] = np.degrees(
                linear.find_equilibrium(me, c, target, result.theta[-1]).theta).tolist()
        except linear.EquilibriumError:
            pass
        y, _, _ = linear.operating_point(me, c, target, eq.state)
        J = linear.split_outputs(y)[2]
        system = linear.linearize_closed_loop(me, c, target, eq.state, name=system_name("closed_loop", label))
        modes = eigen.modes(system, J)
        decay = eigen.nonlinear_decay(result.time, result.x, target)
        branch, branch_sys, branch_modes, decay = _branch(me, result, decay, eq, J)
        feas = feasibility.evaluate(me, result)
        if feas["feasible"]:
            feas["eq38"] = feasibility.eq38_rate(result, feas["beta"], feas["from_s"])
        monitors = lyapunov.along_run(result)
        return StabilityAnalysis(result.run_id, eq, rest, system, modes, branch, branch_sys, branch_modes, decay,
                                 feas, monitors)
    finally:
        if own:
            me.close()
