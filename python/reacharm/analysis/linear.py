"""Linear analysis of the arm and of the closed reaching loop (Sections 3 and 6).

Three steps, each a function with plain inputs and a named ``control.StateSpace`` or a
plain data class out:

* :func:`linearize_plant`: A, B, C, D of the arm FMU at an operating point, from the
  FMU's directional derivatives (``fmi2GetDirectionalDerivative``, Model Exchange).
* :func:`linearize_controller` and :func:`linearize_closed_loop`: the static controller of
  Eq. (14)/(43) differentiated with respect to the plant outputs it reads
  (x, v, J, W, p) and the target, saturation included, closed around the plant with
  ``control.interconnect``. The controller is the Python block, so its gain comes from
  central differences; the plant part never does.
* :func:`continue_to_rest` (the continuous closed loop integrated on the FMU's derivatives
  until the motion has died out) and :func:`find_equilibrium` (Newton on der(omega) = 0 at
  rest from there): the equilibrium the trajectory converges to; the eigen-structure of
  the result (:func:`reacharm.analysis.modes.modes`) and the nonlinear run's decay
  (:func:`reacharm.analysis.modes.nonlinear_decay`) are in :mod:`reacharm.analysis.modes`.

Linearising at rest. The muscle law has kinks at vm = 0 (|vm| in p, the two branches of c).
At exactly omega = 0 the FMU's directional derivative takes one side of each: d|vm|/dvm =
sign(0) = 0 and the shortening branch c = 0.25/b, which gives dF/dvm = -(0.25 abar/b + c0)
instead of the one-sided slopes -(1.25 abar/b + c0) (equal on both sides, docs/model.md).
So at rest :func:`linearize_plant` evaluates the exact Jacobians at omega = +h d and
omega = -h d (h = :data:`REST_PROBE`, d a fixed direction with every vm_i != 0) and averages
them. For A and B the two sides agree; the output p = b/(b + |vm|) has one-sided slopes
-+1/b whose average is 0. In closed loop the controller cancels the |vm| kink of the P abar
term (W P abar = -J^T f for any P, Eq. 16), so what is left is the jump of c: the closed
loop at rest is piecewise linear, with damping W P (A C + C0) W^T that depends on which
muscles lengthen. The averaged Jacobian is the same for every direction d (each muscle
flips sign between +d and -d) and equals the closed loop with c_i = 1.25/b_i, the mean of
the two branches (the describing-function value for an oscillation through vm = 0).
``rest="one-sided"`` gives the branch of one direction instead: the cone of joint velocities
with the sign pattern :func:`sign_pattern` of that direction (e.g. the one the nonlinear run
keeps while it decays).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from ..arm import N_MUSCLES

__all__ = [
    "STATES",
    "INPUTS",
    "CONTROLLER_OUTPUTS",
    "TARGET_INPUTS",
    "REST_PROBE",
    "EquilibriumError",
    "Equilibrium",
    "split_outputs",
    "operating_point",
    "linearize_plant",
    "linearize_controller",
    "linearize_closed_loop",
    "closed_loop_matrix",
    "find_equilibrium",
    "continue_to_rest",
    "sign_pattern",
]

STATES = tuple(f"theta[{i}]" for i in (1, 2, 3)) + tuple(f"omega[{i}]" for i in (1, 2, 3))
INPUTS = tuple(f"abar[{i}]" for i in range(1, N_MUSCLES + 1))
# What the controller of Eq. (14)/(43) reads from the plant, matrices row by row.
CONTROLLER_OUTPUTS = (
    ("x[1]", "x[2]", "v[1]", "v[2]")
    + tuple(f"J[{i},{j}]" for i in (1, 2) for j in (1, 2, 3))
    + tuple(f"W[{i},{j}]" for i in (1, 2, 3) for j in range(1, N_MUSCLES + 1))
    + tuple(f"p[{i}]" for i in range(1, N_MUSCLES + 1))
)
TARGET_INPUTS = ("xd[1]", "xd[2]")
_DER_OMEGA = tuple(f"der(omega[{i}])" for i in (1, 2, 3))

REST_PROBE = 1e-6
"""|omega| (rad/s) of the two one-sided evaluation points used at rest; below it a state
counts as "at rest"."""

_REST_DIRECTIONS = (
    np.array([1.0, 0.618, 0.382]),
    np.array([0.577, -1.0, 0.733]),
    np.array([-0.81, 0.29, 1.0]),
)
_CONTROLLER_STEP = 1e-6  # central-difference step of the controller gain, scaled by max(1, |y|)


class EquilibriumError(RuntimeError):
    """No equilibrium near the end of a run: Newton failed or had to move far."""


def split_outputs(y) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x, v, J, W, p) from a vector ordered as :data:`CONTROLLER_OUTPUTS`."""
    y = np.asarray(y, dtype=float)
    return y[0:2], y[2:4], y[4:10].reshape(2, 3), y[10:37].reshape(3, N_MUSCLES), y[37:46]


def sign_pattern(W, omega) -> np.ndarray:
    """Signs (+1 shortening, -1 lengthening, 0) of the muscle velocities vm = W^T omega (Eq. 2).

    ``W`` is (3, 9) or a stack (n, 3, 9), ``omega`` (3,) or (n, 3). The closed loop at rest is
    one linear system per pattern (docs/model.md, section 4): a lengthening muscle damps with
    c = 2.25/b, a shortening one with c = 0.25/b.
    """
    vm = np.einsum("...ij,...i->...j", np.asarray(W, dtype=float), np.asarray(omega, dtype=float))
    return np.sign(vm).astype(int)


def _outputs(me, state, names=CONTROLLER_OUTPUTS) -> np.ndarray:
    # x, v, J, W, p do not depend on abar (D = 0), so any input will do here
    values = me.outputs(state, np.zeros(len(me.input_names)), names)
    return np.array([values[n] for n in names])


def operating_point(me, controller, target, state) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plant outputs y (:data:`CONTROLLER_OUTPUTS`), unsaturated and saturated abar at ``state``."""
    y = _outputs(me, state)
    x, v, J, W, p = split_outputs(y)
    a = np.asarray(controller.unsaturated(x, v, J, W, p, np.asarray(target, dtype=float)))
    return y, a, np.maximum(a, 0.0)


# ---------------------------------------------------------------------- plant
def _jacobians(me, state, abar, outputs):
    """Exact A, B, C, D at one point from the FMU's directional derivatives."""
    unknowns = list(me.derivative_names) + list(outputs)
    knowns = list(me.state_names) + list(me.input_names)
    M = me.jacobian(state, abar, unknowns, knowns)
    nx = len(me.state_names)
    return M[:nx, :nx], M[:nx, nx:], M[nx:, :nx], M[nx:, nx:]


def _rest_direction(me, state) -> np.ndarray:
    """A fixed unit joint velocity along which no muscle has zero shortening velocity."""
    W = split_outputs(_outputs(me, state))[3]
    for d in _REST_DIRECTIONS:
        d = d / np.linalg.norm(d)
        vm = W.T @ d
        if np.min(np.abs(vm)) > 1e-3 * np.max(np.abs(vm)):
            return d
    raise ValueError("no probing direction keeps every muscle velocity away from 0 at this posture")


def linearize_plant(me, state, abar, *, outputs=CONTROLLER_OUTPUTS, rest: str = "average",
                    direction=None, probe: float = REST_PROBE, name: str = "arm") -> control.StateSpace:
    """Linearisation d(der(x), y)/d(x, u) of the arm FMU at (``state``, ``abar``).

    ``me`` is a :class:`reacharm.engines.modelexchange.ModelExchange`; ``state`` is
    (theta, omega) in the FMU's state order, ``abar`` the 9 inputs (N). A, B, C, D come from
    ``fmi2GetDirectionalDerivative``. ``rest`` says what to do at the kink vm = 0 (module
    docstring): ``"average"`` (default) averages the Jacobians at omega = +-probe d when
    |omega| <= probe, and evaluates exactly elsewhere; ``"exact"`` always takes the FMU's
    value at the point; ``"one-sided"`` evaluates at omega = probe * direction (the branch of
    that direction). Returns a ``control.StateSpace`` with states theta[i], omega[i],
    inputs abar[i] and the named ``outputs``.
    """
    state = np.asarray(state, dtype=float)
    abar = np.asarray(abar, dtype=float)
    outputs = tuple(outputs)
    nq = len(state) // 2
    if rest == "exact" or (rest == "average" and np.max(np.abs(state[nq:])) > probe):
        A, B, C, D = _jacobians(me, state, abar, outputs)
    elif rest == "average":
        d = _rest_direction(me, state)
        sides = []
        for sign in (1.0, -1.0):
            s = state.copy()
            s[nq:] = sign * probe * d
            sides.append(_jacobians(me, s, abar, outputs))
        A, B, C, D = (0.5 * (m1 + m2) for m1, m2 in zip(*sides))
    elif rest == "one-sided":
        if direction is None or not np.linalg.norm(direction) > 0:
            raise ValueError("rest='one-sided' needs a non-zero joint velocity direction")
        s = state.copy()
        s[nq:] = probe * np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        A, B, C, D = _jacobians(me, s, abar, outputs)
    else:
        raise ValueError(f"rest must be 'average', 'exact' or 'one-sided', got {rest!r}")
    return control.ss(A, B, C, D, states=list(me.state_names), inputs=list(me.input_names),
                      outputs=list(outputs), name=name)


# ---------------------------------------------------------------------- controller
def _controller_gain(controller, y, target) -> tuple[np.ndarray, np.ndarray]:
    """d sat(abar)/d(y, xd) (9 x 48) by central differences, and the unsaturated abar."""
    z0 = np.concatenate([np.asarray(y, dtype=float), np.asarray(target, dtype=float)])
    ny = len(CONTROLLER_OUTPUTS)

    def f(z):
        x, v, J, W, p = split_outputs(z[:ny])
        return np.asarray(controller.unsaturated(x, v, J, W, p, z[ny:]))

    a0 = f(z0)
    K = np.empty((len(a0), len(z0)))
    for j in range(len(z0)):
        h = _CONTROLLER_STEP * max(1.0, abs(z0[j]))
        zp, zm = z0.copy(), z0.copy()
        zp[j] += h
        zm[j] -= h
        K[:, j] = (f(zp) - f(zm)) / (2 * h)
    # max(0, abar) has zero slope where the unsaturated input is negative (Fig. 3)
    K[a0 < 0.0, :] = 0.0
    return K, a0


def linearize_controller(controller, y, target, *, name: str = "controller") -> control.StateSpace:
    """The controller of Eq. (14)/(43) linearised at plant outputs ``y`` and target ``target``.

    A static gain (D only) from :data:`CONTROLLER_OUTPUTS` and :data:`TARGET_INPUTS` to
    abar[1..9], saturation included: rows of inputs clamped at 0 are zero.
    ``controller`` is anything with ``unsaturated(x, v, J, W, p, target)``.
    """
    K, _ = _controller_gain(controller, y, target)
    return control.ss(np.zeros((0, 0)), np.zeros((0, K.shape[1])), np.zeros((K.shape[0], 0)), K,
                      inputs=list(CONTROLLER_OUTPUTS + TARGET_INPUTS), outputs=list(INPUTS), name=name)


def linearize_closed_loop(me, controller, target, state, *, rest: str = "average", direction=None,
                          probe: float = REST_PROBE, name: str = "closed_loop") -> control.StateSpace:
    """Closed reaching loop linearised at ``state``: states (theta, omega), inputs xd, outputs x.

    Plant (:func:`linearize_plant`) and controller (:func:`linearize_controller`) are
    joined by signal name with ``control.interconnect``; the target x_d is the external
    input, the end point x the output. Its A matrix is the Jacobian of the closed-loop
    vector field of Eq. (16)/(44).
    """
    y, _, abar = operating_point(me, controller, target, state)
    plant = linearize_plant(me, state, abar, rest=rest, direction=direction, probe=probe)
    ctrl = linearize_controller(controller, y, target)
    return control.interconnect(
        [plant, ctrl], inplist=list(TARGET_INPUTS), inputs=list(TARGET_INPUTS),
        outlist=["x[1]", "x[2]"], outputs=["x[1]", "x[2]"], states=list(STATES), name=name,
    )


def closed_loop_matrix(me, controller, target, state, *, rest: str = "exact", direction=None,
                       probe: float = REST_PROBE) -> np.ndarray:
    """A + B K C of the closed loop at ``state`` without building systems (used by Newton)."""
    y, _, abar = operating_point(me, controller, target, state)
    P = linearize_plant(me, state, abar, rest=rest, direction=direction, probe=probe)
    K, _ = _controller_gain(controller, y, target)
    return P.A + P.B @ K[:, : len(CONTROLLER_OUTPUTS)] @ P.C


# ---------------------------------------------------------------------- equilibrium
def continue_to_rest(me, controller, target, state, *, omega_tol: float = 1e-9, chunk: float = 5.0,
                     t_max: float = 600.0, rtol: float = 1e-10, atol: float = 1e-13) -> dict:
    """Integrate the continuous closed loop from ``state`` until ``|omega| <= omega_tol`` (rad/s).

    The vector field is the FMU's ``der(theta), der(omega)`` at the saturated input of the
    controller (Eq. 14/43) evaluated on the FMU's outputs at the same state, the loop the fmu
    engine runs; LSODA switches to its stiff method for the fast muscle modes. Checked every
    ``chunk`` seconds, for at most ``t_max`` seconds. Returns ``state`` (the last state),
    ``time_s`` (how long it took), ``omega_norm`` and ``converged``. A run that stopped before
    the motion died out ends on its way to rest; its own last state would put Newton on some
    other point of the self-motion manifold (the equilibria form a curve).
    """
    from scipy.integrate import solve_ivp

    target = np.asarray(target, dtype=float)
    s = np.asarray(state, dtype=float).copy()
    nq = len(s) // 2

    def f(_t, z):
        _, _, abar = operating_point(me, controller, target, z)
        return me.derivatives(z, abar)

    t = 0.0
    while np.linalg.norm(s[nq:]) > omega_tol and t < t_max:
        sol = solve_ivp(f, (0.0, chunk), s, method="LSODA", rtol=rtol, atol=atol)
        if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
            raise EquilibriumError(f"the closed loop could not be continued from t = {t:g} s: {sol.message}")
        s = sol.y[:, -1]
        t += chunk
    w = float(np.linalg.norm(s[nq:]))
    return {"state": s, "time_s": t, "omega_norm": w, "converged": w <= omega_tol}



def continue_on_engine(closed_loop, controller, target, state, parameters, *, omega_tol: float = 1e-9,
                       chunk: float = 5.0, t_max: float = 600.0, tolerance: float = 1e-10) -> dict:
    """:func:`continue_to_rest` on ``closed_loop``, an engine of the continuous closed loop (the fmu engine):
    chunks of ``chunk`` seconds started at the last state (``theta0``, ``omega0`` overrides),
    integrated in the FMU at ``tolerance``. ``parameters`` must fix every parameter that would
    otherwise follow ``theta0`` (the rest lengths ``l0``). Same result as :func:`continue_to_rest`
    (tests/test_stability.py), some ten times faster."""
    s = np.asarray(state, dtype=float).copy()
    nq = len(s) // 2
    t = 0.0
    while np.linalg.norm(s[nq:]) > omega_tol and t < t_max:
        start = {**parameters, **{f"theta0[{i + 1}]": float(v) for i, v in enumerate(s[:nq])},
                 **{f"omega0[{i + 1}]": float(v) for i, v in enumerate(s[nq:])}}
        try:
            r = closed_loop.run(target, controller, t_end=chunk, dt=chunk / 10, parameters=start, tolerance=tolerance,
                           run_id="continuation")
        except Exception as e:  # SimulationError, FMU errors
            raise EquilibriumError(f"the closed loop could not be continued from t = {t:g} s: {e}") from None
        s = np.concatenate([r.theta[-1], r.omega[-1]])
        t += chunk
    w = float(np.linalg.norm(s[nq:]))
    return {"state": s, "time_s": t, "omega_norm": w, "converged": w <= omega_tol}


@dataclass(frozen=True)
class Equilibrium:
    """A rest state of the closed loop: omega = 0 and der(omega) = 0."""

    theta: np.ndarray  # rad
    x: np.ndarray  # end point (m)
    error_m: float  # |x - x_d|
    residual: float  # max |der(omega)| (rad/s^2) after Newton
    iterations: int
    shift_rad: float  # |theta - theta at the end of the run|
    abar: np.ndarray  # saturated input at the equilibrium (N)
    saturated: np.ndarray  # inputs clamped at 0

    @property
    def state(self) -> np.ndarray:
        return np.concatenate([self.theta, np.zeros(3)])

    def describe(self) -> dict:
        return {
            "theta_rad": self.theta.tolist(), "theta_deg": np.degrees(self.theta).tolist(),
            "x_m": self.x.tolist(), "error_m": self.error_m, "residual_rad_s2": self.residual,
            "newton_iterations": self.iterations, "shift_from_run_end_rad": self.shift_rad,
            "abar_N": self.abar.tolist(), "saturated_inputs": [int(i) + 1 for i in np.flatnonzero(self.saturated)],
        }


def find_equilibrium(me, controller, target, theta_start, *, tol: float = 1e-9, max_iter: int = 30,
                     max_shift: float = 0.1, max_step: float = 0.02, label: str = "") -> Equilibrium:
    """Refine ``theta_start`` (the end of a run) to a rest point of the closed loop.

    Solves der(omega)(theta, 0, sat(abar(theta))) = 0, three equations in theta, by Newton's
    method with minimum-norm steps (pseudo-inverse): the equilibria of the redundant arm
    form a curve (the self-motion manifold), and the minimum-norm step lands on it near
    the run's end point. The Jacobian is the theta block of the closed-loop linearisation
    (FMU directional derivatives and the controller gain). Raises
    :class:`EquilibriumError` (prefixed by ``label``) when Newton does not converge to
    ``tol`` (rad/s^2) in ``max_iter`` steps or moves theta by more than ``max_shift`` rad.
    """
    where = f"{label}: " if label else ""
    theta0 = np.asarray(theta_start, dtype=float)
    if not np.all(np.isfinite(theta0)):
        raise EquilibriumError(f"{where}the run ended in a non-finite state {theta0.tolist()}")
    target = np.asarray(target, dtype=float)
    theta = theta0.copy()
    nq = len(theta)

    def residual(th):
        s = np.concatenate([th, np.zeros(nq)])
        _, _, abar = operating_point(me, controller, target, s)
        return me.derivatives(s, abar)[nq:]

    g = residual(theta)
    it = 0
    while np.max(np.abs(g)) > tol:
        if it == max_iter:
            raise EquilibriumError(
                f"{where}Newton did not reach max|der(omega)| <= {tol:g} rad/s^2 in {max_iter} "
                f"iterations (residual {np.max(np.abs(g)):.3g}): no rest point near the end of the run")
        G = closed_loop_matrix(me, controller, target, np.concatenate([theta, np.zeros(nq)]))[nq:, :nq]
        step = -np.linalg.pinv(G, rcond=1e-10) @ g
        n = np.linalg.norm(step)
        if n > max_step:
            step *= max_step / n
        theta = theta + step
        it += 1
        shift = np.linalg.norm(theta - theta0)
        if shift > max_shift or not np.all(np.isfinite(theta)):
            raise EquilibriumError(
                f"{where}Newton moved theta by {shift:.3g} rad from the end of the run (limit "
                f"{max_shift:g} rad): the run had not come to rest near an equilibrium")
        g = residual(theta)
    s = np.concatenate([theta, np.zeros(nq)])
    y, a, abar = operating_point(me, controller, target, s)
    x = split_outputs(y)[0]
    return Equilibrium(theta=theta, x=x, error_m=float(np.linalg.norm(x - target)),
                       residual=float(np.max(np.abs(g))), iterations=it,
                       shift_rad=float(np.linalg.norm(theta - theta0)), abar=abar, saturated=a < 0.0)
