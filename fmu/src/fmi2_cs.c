/* Co-Simulation: fmi2DoStep with the embedded Dormand-Prince integrator, input and output
 * derivatives, and the status calls. */
#include <math.h>

#include "dopri5.h"
#include "fmi2_instance.h"

/* FMI 2.0, section 4.2.1: "Inputs and their derivatives are set with respect to the beginning
 * of a communication time step", and "Restrictions on using the function are the same as for
 * the fmi2SetReal function". So over the steps after communication point t_c the input is
 * u(t) = u(t_c) + du/dt (t - t_c). The standard does not let a derivative expire at the next
 * communication point: like a value set with fmi2SetReal it holds until the host sets it
 * again. A host that stops calling this function therefore keeps the input ramping with the
 * last slope, from the point where the value or the slope was last set; setting the slope to
 * 0 returns to a zero-order hold. Setting a value with fmi2SetReal keeps the slope. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    static const char *const fn = "fmi2SetRealInputDerivatives";
    Instance *c = comp;
    size_t i;
    int index;
    if (!ALLOWED(c, fmi2SetRealInputDerivatives))
        return fmi2Error;
    if (nvr == 0)
        return fmi2OK;
    if (layer_null_arg(c, fn, "vr", vr) || layer_null_arg(c, fn, "order", order)
        || layer_null_arg(c, fn, "value", value))
        return fmi2Error;
    /* Validate everything first so that a rejected call changes nothing. */
    for (i = 0; i < nvr; i++) {
        if (layer_var_kind(c, vr[i], &index) != VAR_INPUT)
            return layer_reject(c, "%s: value reference %u ('%s') is not an input", fn, vr[i],
                                layer_var_name(vr[i]));
        if (order[i] < 1)
            return layer_reject(c, "%s: order %d for '%s' must be >= 1", fn, (int)order[i],
                                layer_var_name(vr[i]));
        if (order[i] > 1)
            return layer_reject(c,
                                "%s: order %d for '%s' is not supported; this FMU interpolates "
                                "inputs to first order only (order 1)",
                                fn, (int)order[i], layer_var_name(vr[i]));
        if (!isfinite(value[i]))
            return layer_reject(c, "%s: value %g for '%s' is not finite", fn, value[i],
                                layer_var_name(vr[i]));
    }
    for (i = 0; i < nvr; i++) {
        layer_var_kind(c, vr[i], &index);
        layer_set_input_derivative(c, index, value[i]);
    }
    return fmi2OK;
}

/* dy/dt = (dy/dx) dx/dt + (dy/du) du/dt at the current time, from the model's Jacobian; du/dt
 * is the slope the inputs have from now on. The Jacobian has no time column, so an output
 * that depends on t explicitly would miss that part (generated models are autonomous). */
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    static const char *const fn = "fmi2GetRealOutputDerivatives";
    Instance *c = comp;
    size_t i;
    int index, k, rows = c ? c->nx + c->ny : 0;
    if (!ALLOWED(c, fmi2GetRealOutputDerivatives))
        return fmi2Error;
    if (nvr == 0)
        return fmi2OK;
    if (layer_null_arg(c, fn, "vr", vr) || layer_null_arg(c, fn, "order", order)
        || layer_null_arg(c, fn, "value", value))
        return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (layer_var_kind(c, vr[i], &index) != VAR_OUTPUT)
            return layer_reject(c, "%s: value reference %u ('%s') is not an output", fn, vr[i],
                                layer_var_name(vr[i]));
        if (order[i] < 1)
            return layer_reject(c, "%s: order %d for '%s' must be >= 1", fn, (int)order[i],
                                layer_var_name(vr[i]));
        if (order[i] > 1)
            return layer_reject(c,
                                "%s: order %d for '%s' is not provided; maxOutputDerivativeOrder "
                                "is 1",
                                fn, (int)order[i], layer_var_name(vr[i]));
    }
    if (layer_ensure_rhs(c) != fmi2OK || layer_ensure_jacobian(c) != fmi2OK)
        return fmi2Error;
    for (i = 0; i < nvr; i++) {
        double sum = 0.0;
        const double *row;
        layer_var_kind(c, vr[i], &index);
        row = c->jac + c->nx + index; /* row of output index, column stride rows */
        for (k = 0; k < c->nx; k++)
            sum += row[(size_t)k * rows] * c->xdot[k];
        for (k = 0; k < c->nu; k++)
            sum += row[(size_t)(c->nx + k) * rows] * c->udot[k];
        value[i] = sum;
    }
    return fmi2OK;
}

/* The standard forbids computing past stopTime; allow for the host's round-off. */
static int beyond_stop_time(const Instance *c, double t)
{
    return c->stop_defined && t > c->stop_time + 1e-12 * fmax(1.0, fabs(c->stop_time));
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *c = comp;
    double t_end;
    Dp5Stats stats = {0, 0, 0};
    Dp5Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!ALLOWED(c, fmi2DoStep))
        return fmi2Error;
    if (!isfinite(currentCommunicationPoint) || !(communicationStepSize > 0)
        || !isfinite(communicationStepSize))
        return layer_reject(c,
                            "fmi2DoStep: need a finite currentCommunicationPoint and a finite "
                            "communicationStepSize > 0, got %g and %g",
                            currentCommunicationPoint, communicationStepSize);
    /* Hosts accumulate communication points in their own way: allow round-off. */
    if (fabs(currentCommunicationPoint - c->time) > 1e-9 * fmax(1.0, fabs(c->time)))
        return layer_reject(c,
                            "fmi2DoStep: currentCommunicationPoint %.17g does not match the "
                            "FMU's time %.17g",
                            currentCommunicationPoint, c->time);
    t_end = currentCommunicationPoint + communicationStepSize;
    if (!(t_end > c->time))
        return layer_reject(c, "fmi2DoStep: step to %.17g does not advance time %.17g", t_end,
                            c->time);
    if (beyond_stop_time(c, t_end))
        return layer_reject(c, "fmi2DoStep: step to %.17g goes beyond stopTime %.17g", t_end,
                            c->stop_time);

    c->y_valid = c->jac_valid = 0;
    status = dp5_integrate(layer_checked_rhs, c, c->nx, c->tolerance, c->tolerance,
                           MAX_STEPS_PER_DOSTEP, &c->time, t_end, c->x, c->xdot,
                           &c->xdot_valid, &c->h, c->work, &stats);
    layer_advance_inputs(c); /* also after a failure: u belongs to the time reached */
    layer_log(c, fmi2OK, LOG_INTEGRATOR,
              "fmi2DoStep: reached t = %.17g of %.17g; %ld accepted, %ld rejected steps, %ld "
              "evaluations, next h = %g",
              c->time, t_end, stats.accepted, stats.rejected, stats.evaluations, c->h);
    if (status == DP5_OK)
        return fmi2OK; /* the integrator landed exactly on t_end */
    if (status == DP5_TOO_MANY_STEPS)
        return layer_fail(c,
                          "fmi2DoStep: more than %ld integrator steps before t = %.17g (stopped "
                          "at t = %.17g; stiff or unstable?)",
                          MAX_STEPS_PER_DOSTEP, t_end, c->time);
    if (status == DP5_STEP_TOO_SMALL)
        return layer_fail(c, "fmi2DoStep: step size fell to round-off level at t = %.17g",
                          c->time);
    /* DP5_RHS_FAILED: checked_rhs has logged the cause */
    return layer_fail(c, "fmi2DoStep: integration stopped at t = %.17g", c->time);
}

fmi2Status fmi2CancelStep(fmi2Component comp)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2CancelStep))
        return fmi2Error;
    return layer_reject(c,
                        "fmi2CancelStep: fmi2DoStep never runs asynchronously, nothing to cancel");
}

static fmi2Status status_not_available(Instance *c, const char *function, fmi2StatusKind s)
{
    layer_log(c, fmi2Discard, LOG_DISCARD,
              "%s: status kind %d is not available (fmi2DoStep is synchronous)", function,
              (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2GetStatus) || layer_null_arg(c, "fmi2GetStatus", "value", value))
        return fmi2Error;
    return status_not_available(c, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2GetRealStatus) || layer_null_arg(c, "fmi2GetRealStatus", "value", value))
        return fmi2Error;
    if (s != fmi2LastSuccessfulTime)
        return status_not_available(c, "fmi2GetRealStatus", s);
    *value = c->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2GetIntegerStatus) || layer_null_arg(c, "fmi2GetIntegerStatus", "value", value))
        return fmi2Error;
    return status_not_available(c, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2GetBooleanStatus) || layer_null_arg(c, "fmi2GetBooleanStatus", "value", value))
        return fmi2Error;
    if (s != fmi2Terminated)
        return status_not_available(c, "fmi2GetBooleanStatus", s);
    *value = fmi2False; /* the slave never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2GetStringStatus) || layer_null_arg(c, "fmi2GetStringStatus", "value", value))
        return fmi2Error;
    return status_not_available(c, "fmi2GetStringStatus", s);
}
