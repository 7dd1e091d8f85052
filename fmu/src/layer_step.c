/* A Co-Simulation step with the embedded Dormand-Prince integrator, and output derivatives. */
#include <math.h>

#include "dopri5.h"
#include "layer.h"

/* The standards forbid computing past stopTime; allow for the host's round-off. */
static int beyond_stop_time(const Instance *c, double t)
{
    return c->stop_defined && t > c->stop_time + 1e-12 * fmax(1.0, fabs(c->stop_time));
}

Status layer_do_step(Instance *c, const char *function, double t, double h)
{
    double t_end;
    Dp5Stats stats = {0, 0, 0};
    Dp5Status status;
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
    status = dp5_integrate(layer_checked_rhs, c, c->nx, c->tolerance, c->tolerance,
                           MAX_STEPS_PER_DOSTEP, &c->time, t_end, c->x, c->xdot,
                           &c->xdot_valid, &c->h, c->work, &stats);
    layer_advance_inputs(c); /* also after a failure: u belongs to the time reached */
    layer_log(c, LAYER_OK, LOG_INTEGRATOR,
              "%s: reached t = %.17g of %.17g; %ld accepted, %ld rejected steps, %ld "
              "evaluations, next h = %g",
              function, c->time, t_end, stats.accepted, stats.rejected, stats.evaluations, c->h);
    if (status == DP5_OK)
        return LAYER_OK; /* the integrator landed exactly on t_end */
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
