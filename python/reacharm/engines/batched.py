"""The python engine's loop, for one arm or many in lockstep.

Every run of the python engine (:meth:`CosimEngine.run <reacharm.engines.cosim.CosimEngine.run>`,
:func:`run_batch`) goes through :func:`lockstep`: N arm FMU instances, each running its own
reach, advanced together from controller point to controller point. The instances whose
controller step ends at the same sample are evaluated at once (:class:`~reacharm.controllers.Gains`:
one vectorised Eq. (14)/(43) and one vectorised rate for all of them), so the Python
controller's cost is shared by the batch; everything else stays per instance: its FMU, its
log, its first-order hold, its own step control (each run's controller steps follow its own
signal), its FMU messages and its failure. Between two controller points an instance does its
samples in one call of the FMU's ``reacharm_fmi2DoStepsLog`` (fmu/src/layer.h): the step after
the controller point lands, the later ones carry on with dense output, unless the engine was
opened with ``land`` (every step lands, one per call, as before dense output).

A run alone is a batch of one, and an instance due alone at a sample is evaluated by the scalar
controller, whose results are the batch's rows to the last bit (numpy's stacked ``matmul`` and
``linalg.inv`` treat each matrix of a stack alone; tests/test_batched.py): a run gives the same
samples in a batch or alone.
"""

from __future__ import annotations

import ctypes
import time as _time
from ctypes import c_double, c_int, c_size_t, c_void_p

import numpy as np

from ..arm import N_MUSCLES
from ..controllers import Gains, TaskSpaceController
from .errors import SimulationError
from .holds import DEFAULT_INPUT_TOL, DEFAULT_STEP, hold_refused, hold_samples
from .model import arm_reach
from .result import RunResult, step_count
from .session import GET_FAILED, STEP_FAILED, STEPS_DONE, FMICallException, resolve_outputs

__all__ = ["lockstep", "run_batch"]

_W_SHAPE = (3, N_MUSCLES)
_PTR = (c_void_p, c_void_p, c_size_t, c_void_p)  # component, value references, count, values
_PTR_ORDER = (c_void_p, c_void_p, c_size_t, c_void_p, c_void_p)  # ... with the derivative orders


class _Failed(Exception):
    """A run of the batch stopped (its outcome is set); the others go on."""


class _Reach:
    """One run of a batch on its own engine instance: the state of the python engine's loop."""

    def __init__(self, engine, target, controller: TaskSpaceController, *, t_end=5.0, dt=1e-3,
                 parameters=None, tolerance=1e-6, run_id="run", outputs=(), hold: str = "linear",
                 step: float | None = None, input_tol: float | None = None):
        if hold not in DEFAULT_STEP:
            raise ValueError(f"hold must be one of {', '.join(DEFAULT_STEP)}, got {hold!r}")
        if hold not in engine.holds:
            raise ValueError(hold_refused(engine.path))
        self.engine, self.controller, self.run_id = engine, controller, run_id
        self.parameters, self.t_end, self.dt, self.tolerance = parameters, t_end, dt, tolerance
        self.n = n = step_count(t_end, dt)
        self.m = hold_samples(step if step is not None else max(dt, DEFAULT_STEP[hold]), dt, t_end)
        self.linear = hold == "linear"
        self.input_tol = input_tol
        self.target = np.array(target, dtype=float).reshape(2)
        extra = resolve_outputs(engine.path, engine.model_description, outputs)
        if tuple(extra) != engine._outputs:
            engine._configure(extra)
        self.outcome: RunResult | SimulationError | None = None
        self.wall0 = _time.perf_counter()
        try:
            values = engine._start(parameters, tolerance)
        except FMICallException as e:
            engine._state = "error"
            self.outcome = engine.failure(run_id, 0.0, f"FMU initialisation failed: {e}", None)
            return
        self.reach = reach = arm_reach(values)
        self.reach2 = (reach * (1.0 + 1e-6)) ** 2
        # the FMU writes each sample straight into its row of the log (no copies per step)
        self.log = np.empty((n + 1, engine._n_out))
        self.base, self.row = self.log.ctypes.data, engine._n_out * 8
        self.adaptive = self.linear and input_tol is not None
        self.m_max = self.m
        if self.adaptive:
            self.m = 1  # start small: the first motion is the fastest
        self.held = np.empty((n + 1, N_MUSCLES))  # abar at each controller point ...
        self.slope = np.zeros((n + 1, N_MUSCLES))  # ... its rate (first-order hold) ...
        self.starts = np.zeros(n + 1, dtype=np.int64)  # ... and the sample it starts at
        self.next_c, self.hi = 0, -1
        self.comp = engine._slave.component
        f = engine.c_function
        self.get, self.put = f("fmi2GetReal", _PTR), f("fmi2SetReal", _PTR)
        self.steps_log = engine._steps_log()
        if self.steps_log is None:
            self.do_step = f("fmi2DoStep", (c_void_p, c_double, c_double, c_int))
        self.n_rows, self.why = c_size_t(0), c_int(STEPS_DONE)
        self.at_rows, self.at_why = ctypes.addressof(self.n_rows), ctypes.addressof(self.why)
        self.land = int(engine.land)
        addr = ctypes.addressof
        self.vr_pre, self.n_pre = addr(engine._vr_pre), engine._n_pre
        self.vr_post, self.n_post = addr(engine._vr_post), engine._n_post
        self.vr_all, self.n_all = addr(engine._vr_all), engine._n_out
        self.vr_in = addr(engine._vr_in)
        self.out, self.out_at = engine._out, addr(engine._out_buf)
        self.post_at = self.out_at + self.n_pre * 8
        self.u, self.u_at = engine._in, addr(engine._in_buf)
        if self.linear:
            self.put_rate = f("fmi2SetRealInputDerivatives", _PTR_ORDER)
            self.get_rate = f("fmi2GetRealOutputDerivatives", _PTR_ORDER)
            self.vr_rate, self.n_rate = addr(engine._vr_rate), len(engine._vr_rate)
            self.rate, self.rate_at = engine._rate, addr(engine._rate_buf)
            self.du, self.du_at = engine._du, addr(engine._du_buf)
            self.ones = addr(engine._ones)
        lay = engine._layout
        self.sx, self.sv, self.sJ, self.sW, self.sp = (lay[k][0] for k in ("x", "v", "J", "W", "p"))
        engine._messages.clear()

    # -- failures and the outcome
    def check(self, status, name, i) -> None:
        if status > 1:  # fmi2Error, fmi2Fatal: the FMU's logger has said why
            self.fail(i, f"FMU error: {name} failed with status {status}")

    def raw_inputs(self, count):
        """abar before saturation at the first ``count`` samples, from the holds."""
        k = np.arange(count)
        h = np.searchsorted(self.starts[:self.hi + 1], k, side="right") - 1
        return self.held[h] + self.slope[h] * ((k - self.starts[h]) * self.dt)[:, None]

    def _result(self, log, abar_raw) -> RunResult:
        return self.engine._result(self.run_id, self.target, self.controller, self.parameters, self.t_end,
                                   self.dt, self.tolerance, log, abar_raw, self.wall0)

    def fail(self, i, reason):
        partial = self._result(self.log[:i].copy(), self.raw_inputs(i))
        self.outcome = self.engine.failure(self.run_id, i * self.dt, reason, partial)
        raise _Failed

    def finish(self) -> None:
        abar_raw = self.raw_inputs(self.n + 1)
        log = self.log
        if not np.isfinite(log).all() or not np.isfinite(abar_raw).all():
            first = int(np.flatnonzero(~(np.isfinite(log).all(1) & np.isfinite(abar_raw).all(1)))[0])
            try:
                self.fail(first, "non-finite values in the outputs or the controller input")
            except _Failed:
                return
        self.outcome = self._result(log, abar_raw)

    # -- one controller point, in the order of the calls
    def read(self, i) -> None:
        """The controller's inputs at sample i (the values before F) into the output buffer."""
        self.check(self.get(self.comp, self.vr_pre, self.n_pre, self.out_at), "fmi2GetReal", i)
        self.hi += 1
        self.starts[self.hi] = i
        x = self.out[self.sx]
        if not (x[0] * x[0] + x[1] * x[1] <= self.reach2):  # also catches NaN
            self.log[i] = self.out
            self.fail(i, f"end point {x.tolist()} beyond reach {self.reach:.3f} m or not finite")

    def arm(self):
        """x, v, J, W, p of the last read (views of the output buffer)."""
        out = self.out
        return (out[self.sx], out[self.sv], out[self.sJ].reshape(2, 3), out[self.sW].reshape(_W_SHAPE),
                out[self.sp])

    def predicted(self, i):
        """Where the last ramp has the input at sample i (before saturation), or None when this
        controller point does not control the step."""
        if not (self.adaptive and self.hi > 0):
            return None
        h = self.hi - 1
        return self.held[h] + self.slope[h] * ((i - self.starts[h]) * self.dt)

    def apply(self, i, a, miss) -> None:
        """Hold the controller output ``a`` from sample i, the step from the last ramp's ``miss``
        (None: not controlled), and set the input (the first-order hold then reads the output
        derivatives its ramp needs)."""
        self.held[self.hi] = a
        if miss is not None:  # the miss is O(step^2), so scale by sqrt
            grow = 2.0 if miss == 0.0 else min(2.0, max(0.5, 0.9 * (self.input_tol / miss) ** 0.5))
            self.m = max(1, min(self.m_max, int(self.m * grow)))
        self.next_c = i + self.m
        if self.linear:  # the FMU clamps each input at 0 itself, continuously along the ramp
            self.u[:] = a
            self.check(self.put(self.comp, self.vr_in, N_MUSCLES, self.u_at), "fmi2SetReal", i)
            self.check(self.get_rate(self.comp, self.vr_rate, self.n_rate, self.ones, self.rate_at),
                       "fmi2GetRealOutputDerivatives", i)
        else:
            np.maximum(a, 0.0, out=self.u)
            self.check(self.put(self.comp, self.vr_in, N_MUSCLES, self.u_at), "fmi2SetReal", i)
            self.read_rest(i)

    def rates(self):
        """a, dJ, dW, dp of the output derivatives read by :meth:`apply` (first-order hold)."""
        r = self.rate
        return r[0:2], r[2:8].reshape(2, 3), r[8:35].reshape(_W_SHAPE), r[35:44]

    def ramp(self, i, du) -> None:
        """The first-order hold's slope ``du`` from sample i."""
        self.du[:] = self.slope[self.hi] = du
        self.check(self.put_rate(self.comp, self.vr_in, N_MUSCLES, self.ones, self.du_at),
                   "fmi2SetRealInputDerivatives", i)
        self.read_rest(i)

    def read_rest(self, i) -> None:
        """The outputs that depend on the input (F, the user's), then the sample into the log."""
        self.check(self.get(self.comp, self.vr_post, self.n_post, self.post_at), "fmi2GetReal", i)
        self.log[i] = self.out

    # -- the samples to the next controller point
    def advance(self, i) -> bool:
        """From controller point i to the next one (or the end); False when the run is over."""
        n, dt = self.n, self.dt
        if i == n:
            self.finish()
            return False
        end = min(self.next_c, n)
        if self.steps_log is None:  # one fmi2DoStep and one fmi2GetReal per sample
            for j in range(i, end):  # the sample times of a block, exactly
                self.check(self.do_step(self.comp, j * dt if self.land else i * dt + (j - i) * dt, dt, 1),
                           "fmi2DoStep", j)
                self.check(self.get(self.comp, self.vr_all, self.n_all, self.base + (j + 1) * self.row),
                           "fmi2GetReal", j + 1)
        elif self.land:  # one landing step per call: the sample times of a per-sample loop, exactly
            for j in range(i, end):
                self._block(j, 1)
        else:
            self._block(i, end - i)
        if end == n and self.next_c != n:
            self.finish()
            return False
        return True

    def _block(self, i, k) -> None:
        """Samples i + 1 .. i + k by one block call (steps from i dt, no bound checked); the run
        fails at the sample a per-sample loop would."""
        status = self.steps_log(self.comp, i * self.dt, self.dt, k, self.vr_all, self.n_all,
                                self.base + (i + 1) * self.row, None, 0, float("inf"), self.land,
                                self.at_rows, self.at_why)
        if status > 1:
            done = self.n_rows.value
            if self.why.value == STEP_FAILED:
                self.fail(i + done, f"FMU error: fmi2DoStep failed with status {status}")
            if self.why.value == GET_FAILED:
                self.fail(i + done + 1, f"FMU error: fmi2GetReal failed with status {status}")
            self.fail(i, f"FMU error: reacharm_fmi2DoStepsLog failed with status {status}")


def _guard(r: _Reach, f, *args) -> bool:
    """``f(*args)``; False when it stopped the run ``r``."""
    try:
        f(*args)
        return True
    except _Failed:
        return False


def _control_one(r: _Reach, i: int) -> None:
    """The controller's turn of one instance alone: the scalar controller (the same bits as its
    row of a batch, at a fraction of a batch's overhead). Raises _Failed when the run stops."""
    x, v, J, W, p = r.arm()
    c = r.controller
    try:
        a, state = c.solve(x, v, J, W, p, r.target)
    except np.linalg.LinAlgError as e:
        r.fail(i, f"singular Wbar Wbar^T in the controller ({e})")
    pred = r.predicted(i)
    miss = None if pred is None else np.max(np.abs(np.maximum(a, 0.0) - np.maximum(pred, 0.0)))
    r.apply(i, a, miss)
    if r.linear:
        r.ramp(i, c.rate(state, v, J, W, p, *r.rates()))


def _control(gains: Gains, rows: np.ndarray, due: list[_Reach], i: int) -> list[_Reach]:
    """The controller's turn of every instance in ``due`` at sample i (``rows``: their rows of
    the batch's ``gains``), then each one's samples to its next controller point; returns those
    still running. Per instance the FMU sees the calls of a run alone, in the same order."""
    live = []
    for r in due:
        try:
            r.read(i)
            live.append(r)
        except _Failed:
            pass
    if len(live) <= 1:
        return [r for r in live if _guard(r, _control_one_and_advance, r, i)]
    P = np.array([r.out[:r.n_pre] for r in live])  # the same layout in every instance
    r0 = live[0]
    x, v, p = P[:, r0.sx], P[:, r0.sv], P[:, r0.sp]
    J, W = P[:, r0.sJ].reshape(-1, 2, 3), P[:, r0.sW].reshape((-1,) + _W_SHAPE)
    target = np.array([r.target for r in live])
    g = gains.take(rows if len(live) == len(due) else [rows[j] for j, r in enumerate(due) if r in live])
    try:
        a, state = g.solve(x, v, J, W, p, target)
    except np.linalg.LinAlgError:  # one of them (or more) is singular: each alone, as it would be
        return [r for r in live if _guard(r, _control_one_and_advance, r, i)]
    # the step control: how far each last ramp misses the new output (the scalar formula, row by row)
    ctl = [j for j, r in enumerate(live) if r.adaptive and r.hi > 0]
    misses = [None] * len(live)
    if ctl:
        held = np.array([live[j].held[live[j].hi - 1] for j in ctl])
        slope = np.array([live[j].slope[live[j].hi - 1] for j in ctl])
        span = np.array([(i - live[j].starts[live[j].hi - 1]) * live[j].dt for j in ctl])
        miss = np.max(np.abs(np.maximum(a[ctl], 0.0) - np.maximum(held + slope * span[:, None], 0.0)), axis=1)
        for j, value in zip(ctl, miss):
            misses[j] = value
    going, ramped = [], []
    for j, r in enumerate(live):
        try:
            r.apply(i, a[j], misses[j])
            if r.linear:
                ramped.append(j)
            elif r.advance(i):
                going.append(r)
        except _Failed:
            pass
    if ramped:
        if len(ramped) < len(live):
            g, state = g.take(ramped), tuple(z[ramped] for z in state)
            x, v, J, W, p = x[ramped], v[ramped], J[ramped], W[ramped], p[ramped]
        R = np.array([live[j].rate for j in ramped])
        du = g.rate(state, v, J, W, p, R[:, 0:2], R[:, 2:8].reshape(-1, 2, 3),
                    R[:, 8:35].reshape((-1,) + _W_SHAPE), R[:, 35:44])
        for k, j in enumerate(ramped):
            r = live[j]
            try:
                r.ramp(i, du[k])
                if r.advance(i):
                    going.append(r)
            except _Failed:
                pass
    return going


def _control_one_and_advance(r: _Reach, i: int) -> None:
    _control_one(r, i)
    if not r.advance(i):
        raise _Failed  # over (finished or failed): its outcome is set


def lockstep(reaches: list[_Reach]) -> None:
    """Advance the runs ``reaches`` together to their ends: each gets its :attr:`_Reach.outcome`."""
    active = [r for r in reaches if r.outcome is None]
    if not active:
        return
    gains = Gains.of(r.controller for r in active)
    index = {id(r): k for k, r in enumerate(active)}
    while active:
        i = min(r.next_c for r in active)
        due = [r for r in active if r.next_c == i]
        waiting = [r for r in active if r.next_c != i]
        active = waiting + _control(gains, [index[id(r)] for r in due], due, i)


def run_batch(engines, requests) -> list[RunResult | SimulationError]:
    """Run ``requests[k]`` (keyword arguments of :meth:`CosimEngine.run
    <reacharm.engines.cosim.CosimEngine.run>` with ``target`` and ``controller``) on
    ``engines[k]`` (distinct instances), all in lockstep: one :class:`RunResult` or
    :class:`SimulationError` per request, in order, each the same as the run made alone. An
    argument error (ValueError, KeyError) of a request is raised before any run starts."""

    engines, requests = list(engines), [dict(q) for q in requests]
    if len(engines) != len(requests) or len({id(e) for e in engines}) != len(engines):
        raise ValueError("run_batch needs one distinct engine instance per request")
    for q in requests:
        q.setdefault("input_tol", DEFAULT_INPUT_TOL)
    reaches = [_Reach(e, **q) for e, q in zip(engines, requests)]
    lockstep(reaches)
    return [r.outcome for r in reaches]
