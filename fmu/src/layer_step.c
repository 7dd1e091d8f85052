/* A Co-Simulation step with the embedded Dormand-Prince integrator, landing on the
 * communication point or carrying on past it with dense output (the rules are in layer.h,
 * before RUN_CARRY), and output derivatives. */
#include <math.h>
#include <string.h>

#include "dopri5.h"
#include "layer.h"

/* The standards forbid computing past stopTime; allow for the host's round-off. */
static int beyond_stop_time(const Instance *c, double t)
{
    return c->stop_defined && t > c->stop_time + 1e-12 * fmax(1.0, fabs(c->stop_time));
}

void layer_land_next_step(Instance *c)
{
    c->run[RUN_CARRY] = 0.0;
}

/* The integrator's own trajectory of the instance, as dp5_continue takes it. */
static Dp5Run run_of(Instance *c)
{
    Dp5Run run;
    run.t = c->run[RUN_T];
    run.t_old = c->run[RUN_T_OLD];
    run.h_old = c->run[RUN_H_OLD];
    run.x = c->run + RUN_X;
    run.f = run.x + c->nx;
    run.cont = run.f + c->nx;
    return run;
}

/* After a step that landed on the communication point: the integrator may carry on from
 * there at the next step, unless the host sets something before it (layer_land_next_step); the
 * FSAL derivative is valid after every successful integration. */
static void take_over(Instance *c)
{
    if (c->nx == 0 || !c->xdot_valid)
        return;
    c->run[RUN_CARRY] = 1.0;
    c->run[RUN_T] = c->run[RUN_T_OLD] = c->time;
    c->run[RUN_H_OLD] = 0.0;
    memcpy(c->run + RUN_X, c->x, (size_t)c->nx * sizeof(double));
    memcpy(c->run + RUN_X + c->nx, c->xdot, (size_t)c->nx * sizeof(double));
}

/* The step as it always was: integrate from the communication point (c->time, c->x, its
 * cached derivative, the carried step-size proposal) and land exactly on t_end. */
static Status land(Instance *c, const char *function, double t_end)
{
    Dp5Stats stats = {0, 0, 0};
    Dp5Status status;
    c->run[RUN_CARRY] = 0.0;
    status = dp5_integrate(layer_checked_rhs, c, c->nx, c->tolerance, c->tolerance,
                           MAX_STEPS_PER_DOSTEP, &c->time, t_end, c->x, c->xdot,
                           &c->xdot_valid, &c->h, c->work, &stats);
    layer_advance_inputs(c); /* also after a failure: u belongs to the time reached */
    layer_log(c, LAYER_OK, LOG_INTEGRATOR,
              "%s: reached t = %.17g of %.17g; %ld accepted, %ld rejected steps, %ld "
              "evaluations, next h = %g",
              function, c->time, t_end, stats.accepted, stats.rejected, stats.evaluations, c->h);
    if (status == DP5_OK) {
        take_over(c);
        return LAYER_OK; /* the integrator landed exactly on t_end */
    }
    if (status == DP5_TOO_MANY_STEPS)
        return layer_fail(c,
                          "%s: more than %ld integrator steps before t = %.17g (stopped at t = "
                          "%.17g; stiff or unstable?)",
                          function, MAX_STEPS_PER_DOSTEP, t_end, c->time);
    if (status == DP5_STEP_TOO_SMALL)
        return layer_fail(c, "%s: step size fell to round-off level at t = %.17g", function,
                          c->time);
    /* DP5_RHS_FAILED: checked_rhs has logged the cause */
    return layer_fail(c, "%s: integration stopped at t = %.17g", function, c->time);
}

/* Dense output: the integrator carries on from its own point with its own step sizes (never
 * past stopTime) until it has passed t_end, and the state at t_end comes from the continuous
 * extension of its step there. LAYER_OK; LAYER_DISCARD when it could not (a failed
 * evaluation or step beyond the communication point says nothing yet about the step the host
 * asked for): then nothing has changed and the step has to land instead. */
static Status carry_on(Instance *c, const char *function, double t_end)
{
    Dp5Stats stats = {0, 0, 0};
    Dp5Status status;
    Dp5Run run = run_of(c);
    double h = c->h, t_max = c->stop_defined ? fmax(c->stop_time, t_end) : HUGE_VAL;
    if (t_end < (run.h_old > 0 ? run.t_old : run.t))
        return LAYER_DISCARD; /* not on this trajectory (a corrupt state): start over */
    c->quiet = 1;
    status = dp5_continue(layer_checked_rhs, c, c->nx, c->tolerance, c->tolerance,
                          MAX_STEPS_PER_DOSTEP, &run, t_end, t_max, c->x, &h, c->work, &stats);
    c->quiet = 0;
    if (status != DP5_OK) {
        layer_log(c, LAYER_OK, LOG_INTEGRATOR,
                  "%s: carrying on from t = %.17g failed at t = %.17g (%s); %ld accepted, %ld "
                  "rejected steps, %ld evaluations; the step starts again from t = %.17g",
                  function, c->run[RUN_T], run.t,
                  status == DP5_RHS_FAILED        ? "model evaluation failed"
                  : status == DP5_TOO_MANY_STEPS ? "too many steps"
                                                 : "step size at round-off level",
                  stats.accepted, stats.rejected, stats.evaluations, c->time);
        c->run[RUN_CARRY] = 0.0;
        return LAYER_DISCARD;
    }
    c->run[RUN_T] = run.t;
    c->run[RUN_T_OLD] = run.t_old;
    c->run[RUN_H_OLD] = run.h_old;
    c->h = h;
    c->time = t_end;
    c->xdot_valid = t_end == run.t; /* there the derivative is the integrator's own */
    if (c->xdot_valid)
        memcpy(c->xdot, run.f, (size_t)c->nx * sizeof(double));
    layer_advance_inputs(c);
    layer_log(c, LAYER_OK, LOG_INTEGRATOR,
              "%s: reached t = %.17g by dense output, the integrator at t = %.17g; %ld "
              "accepted, %ld rejected steps, %ld evaluations, next h = %g",
              function, c->time, run.t, stats.accepted, stats.rejected, stats.evaluations,
              c->h);
    return LAYER_OK;
}

Status layer_do_step(Instance *c, const char *function, double t, double h)
{
    double t_end;
    if (!isfinite(t) || !(h > 0) || !isfinite(h))
        return layer_reject(c,
                            "%s: need a finite currentCommunicationPoint and a finite "
                            "communicationStepSize > 0, got %g and %g",
                            function, t, h);
    /* Hosts accumulate communication points in their own way: allow round-off. */
    if (fabs(t - c->time) > 1e-9 * fmax(1.0, fabs(c->time)))
        return layer_reject(c,
                            "%s: currentCommunicationPoint %.17g does not match the FMU's time "
                            "%.17g",
                            function, t, c->time);
    t_end = t + h;
    if (!(t_end > c->time))
        return layer_reject(c, "%s: step to %.17g does not advance time %.17g", function, t_end,
                            c->time);
    if (beyond_stop_time(c, t_end))
        return layer_reject(c, "%s: step to %.17g goes beyond stopTime %.17g", function, t_end,
                            c->stop_time);

    c->y_valid = c->jac_valid = 0;
    if (c->run[RUN_CARRY] != 0.0 && carry_on(c, function, t_end) == LAYER_OK)
        return LAYER_OK;
    return land(c, function, t_end);
}

int layer_steps_refused(const Instance *c, const char *function, size_t n_steps, double dt,
                        const void *vr, size_t nvr, const double *rows, size_t row_size,
                        const size_t checked[], size_t n_checked, double bound,
                        const size_t *n_rows, const int *stopped)
{
    size_t j;
    if (layer_null_arg(c, function, "nRows", n_rows)
        || layer_null_arg(c, function, "stopped", stopped))
        return 1;
    if (n_steps == 0)
        return 0;
    if ((nvr > 0 && layer_null_arg(c, function, "vr", vr))
        || (row_size > 0 && layer_null_arg(c, function, "rows", rows))
        || (n_checked > 0 && layer_null_arg(c, function, "checked", checked)))
        return 1;
    if (!(dt > 0) || !isfinite(dt)) {
        layer_reject(c, "%s: need a finite step size dt > 0, got %g", function, dt);
        return 1;
    }
    if (isnan(bound)) {
        layer_reject(c, "%s: the bound must not be NaN", function);
        return 1;
    }
    for (j = 0; j < n_checked; j++)
        if (checked[j] >= row_size) {
            layer_reject(c, "%s: checked[%zu] = %zu is beyond a row of %zu values", function, j,
                         checked[j], row_size);
            return 1;
        }
    return 0;
}

int layer_row_outside(const double *row, const size_t checked[], size_t n_checked,
                      double bound)
{
    double sum = 0.0;
    size_t j;
    for (j = 0; j < n_checked; j++)
        sum += row[checked[j]] * row[checked[j]];
    return n_checked > 0 && !(sum <= bound); /* NaN and infinity compare false */
}

/* dy/dt = (dy/dx) dx/dt + (dy/du) du/dt at the current time, from the model's Jacobian; du/dt
 * is the slope the inputs have from now on. The Jacobian has no time column, so an output
 * that depends on t explicitly would miss that part (generated models are autonomous). */
double layer_output_derivative(const Instance *c, int output)
{
    int k, rows = c->nx + c->ny;
    const double *row = c->jac + c->nx + output; /* row of the output, column stride rows */
    double sum = 0.0;
    for (k = 0; k < c->nx; k++)
        sum += row[(size_t)k * rows] * c->xdot[k];
    for (k = 0; k < c->nu; k++)
        sum += row[(size_t)(c->nx + k) * rows] * c->udot[k];
    return sum;
}
