"""Linear stability of a finished reach on its self-motion manifold (Sections 3, 5, 6).

:func:`analyze` takes a run's result (:class:`reacharm.engines.RunResult`): it refines the
end state to an equilibrium with Newton on the FMU's derivatives, linearises the closed
loop there (plant from the FMU's directional derivatives, controller of Eq. 14/43 with its
saturation, joined by ``control.interconnect``) and returns a :class:`StabilityAnalysis`:

* the closed-loop ``control.StateSpace`` and its eigen-structure (eigenvalues sorted by
  real part, ``control.damp``'s natural frequencies and damping ratios, time constants);
* the self-motion eigenvalue (zero, eigenvector along null(J)) and whether every other
  eigenvalue has Re < 0: "stable on a manifold" (Section 3);
* the slowest mode's time constant beside the late-time decay rate of |x - x_d| of the
  nonlinear run; also the slowest mode of the one-sided linearisation on the branch the
  run moves in at its end (see :mod:`reacharm.analysis.linear` on the kink at vm = 0);
* E(t) (Eq. 19) and V(t) (Eq. 29) monitors (:mod:`reacharm.analysis.lyapunov`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..engines.modelexchange import ModelExchange
from . import lyapunov

__all__ = ["METHOD", "StabilityAnalysis", "analyze"]

METHOD = {
    "plant": "A, B, C, D from fmi2GetDirectionalDerivative (Model Exchange) at the equilibrium; at rest "
             "the average of the exact Jacobians at omega = +-1e-6 rad/s d (d with every vm_i != 0), "
             "because the FMU's derivative at exactly vm = 0 takes sign(0) = 0 and the shortening branch",
    "controller": "Eq. (14)/(43) differentiated by central differences with respect to x, v, J, W, p and x_d; "
                  "rows of inputs saturated at 0 are zero",
    "closed_loop": "control.interconnect of plant and controller, states theta[1..3], omega[1..3]",
    "equilibrium": "Newton with minimum-norm (pseudo-inverse) steps on der(omega)(theta, 0) = 0 from the "
                   "run's end state",
    "self_motion": "eigenvalue of smallest modulus, |lambda| <= zero tolerance, theta part of its eigenvector "
                   "within 2 deg of null(J)",
    "stable_on_manifold": "every eigenvalue other than the self-motion one has Re < -zero tolerance",
    "branch": "closed loop on the one-sided branch of the run's final joint velocity direction (the muscles "
              "that lengthen there keep c = 2.25/b); the averaged linearisation equals c = 1.25/b for all",
    "nonlinear_decay": "slope of log|x - x_d| over the last 40 % of the samples above 1e-8 m (through the "
                       "local maxima when the error oscillates)",
}


def _pair(z) -> list[float] | None:
    return None if z is None else [float(np.real(z)), float(np.imag(z))]


@dataclass
class StabilityAnalysis:
    """The linear analysis of one run at the equilibrium it comes to rest at.

    ``system`` is the closed loop linearised with the averaged muscle branch (c = 1.25/b,
    states theta[i], omega[i], input xd, output x), ``modes`` its
    :class:`~reacharm.analysis.linear.ModeAnalysis`; ``branch_system``/``branch_modes`` the
    one-sided linearisation on the branch of the run's final velocity (None at rest);
    ``decay`` the fit of the nonlinear run's late error decay; ``monitors`` E(t), V(t) and
    their summary.
    """

    run_id: str
    equilibrium: object  # reacharm.analysis.linear.Equilibrium
    system: object  # control.StateSpace
    modes: object  # reacharm.analysis.linear.ModeAnalysis
    branch_direction: np.ndarray | None
    branch_system: object | None
    branch_modes: object | None
    decay: dict
    monitors: dict

    @property
    def stable_on_manifold(self) -> bool:
        return bool(self.modes.stable_on_manifold)

    def comparison(self) -> dict:
        """Linear against nonlinear decay rates (1/s) and their ratios."""
        m, mb = self.modes, self.branch_modes
        lin_rate = None if m.slowest_time_constant_s is None else 1.0 / m.slowest_time_constant_s
        br_rate = (None if mb is None or mb.slowest_time_constant_s is None
                   else 1.0 / mb.slowest_time_constant_s)
        nl = self.decay["rate_per_s"]
        slow = m.slowest_eigenvalue
        window = self.decay["window_s"][1] - self.decay["window_s"][0]
        return {
            "linear_rate_per_s": lin_rate,
            "branch_rate_per_s": br_rate,
            "nonlinear_rate_per_s": nl,
            "nonlinear_time_constant_s": self.decay["time_constant_s"],
            "ratio_nonlinear_to_linear": nl / lin_rate if nl and lin_rate else None,
            "ratio_nonlinear_to_branch": nl / br_rate if nl and br_rate else None,
            "slowest_mode_periods_in_window": (None if slow is None or slow.imag == 0
                                               else abs(slow.imag) * window / (2 * math.pi)),
        }

    def describe(self) -> dict:
        """Plain data for ``stability.json`` (series under ``_series``, which the JSON leaves out)."""
        eq = self.equilibrium
        out = {"equilibrium": eq.describe(), "theta": eq.theta.tolist(), **self.modes.describe(),
               "nonlinear_decay": self.decay}
        branch = None
        mb = self.branch_modes
        if mb is not None:
            branch = {
                "direction": self.branch_direction.tolist(),
                "eigenvalues": [_pair(l) for l in mb.eigenvalues],
                "self_motion_eigenvalue": _pair(mb.self_motion_eigenvalue),
                "stable_on_manifold": mb.stable_on_manifold,
                "slowest_eigenvalue": _pair(mb.slowest_eigenvalue),
                "slowest_time_constant_s": mb.slowest_time_constant_s,
            }
        out["branch"] = branch
        out["comparison"] = self.comparison()
        out["monitors"] = self.monitors["summary"]
        out["_series"] = {"E": self.monitors["E"], "V": self.monitors["V"], "time": self.monitors["time"]}
        return out


def analyze(result, fmu=None, *, label: str = "") -> StabilityAnalysis:
    """Equilibrium, modes, decay comparison and monitors of one finished run.

    ``fmu`` is the plant FMU (path) or a :class:`ModelExchange` of it with the run's
    parameters; default: the default plant FMU. Raises
    :class:`reacharm.analysis.linear.EquilibriumError` when there is no equilibrium near
    the end of the run.
    """
    from . import linear  # python-control takes ~1 s to import: only the analysis needs it

    own = not isinstance(fmu, ModelExchange)
    if own:
        if fmu is None:
            from ..engines import ArmModel

            fmu = ArmModel.default().path
        me = ModelExchange(fmu, parameters=result.parameters, instance_name="stability")
    else:
        me = fmu
    try:
        c, target = result.controller, np.asarray(result.target, dtype=float)
        label = label or result.run_id
        eq = linear.find_equilibrium(me, c, target, result.theta[-1], label=f"run {label!r}")
        y, _, _ = linear.operating_point(me, c, target, eq.state)
        J = linear.split_outputs(y)[2]
        system = linear.linearize_closed_loop(me, c, target, eq.state, name=f"closed_loop_{label}")
        modes = linear.modes(system, J)
        decay = linear.nonlinear_decay(result.time, result.x, target)
        w_end = result.omega[-1]
        direction = branch_sys = branch_modes = None
        if np.linalg.norm(w_end) > 0:
            direction = w_end / np.linalg.norm(w_end)
            branch_sys = linear.linearize_closed_loop(me, c, target, eq.state, rest="one-sided", direction=w_end,
                                                      name=f"closed_loop_branch_{label}")
            branch_modes = linear.modes(branch_sys, J)
        missing = [n for n in lyapunov.OUTPUTS if n not in result]
        if missing:
            raise ValueError(f"run {result.run_id!r} did not log the FMU outputs {', '.join(missing)} the "
                             f"Lyapunov monitor reads: run it with outputs={list(lyapunov.OUTPUTS)}")
        monitors = lyapunov.along_run(result)
        return StabilityAnalysis(result.run_id, eq, system, modes, direction, branch_sys, branch_modes, decay,
                                 monitors)
    finally:
        if own:
            me.close()
