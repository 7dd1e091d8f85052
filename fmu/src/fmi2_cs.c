/* FMI 2.0 Co-Simulation: fmi2DoStep (layer_step.c), input and output derivatives, and the
 * status calls. */
#include <math.h>

#include "fmi2_layer.h"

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

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    static const char *const fn = "fmi2GetRealOutputDerivatives";
    Instance *c = comp;
    size_t i;
    int index;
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
        layer_var_kind(c, vr[i], &index);
        value[i] = layer_output_derivative(c, index); /* dy/dt, see layer_step.c */
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *c = comp;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!ALLOWED(c, fmi2DoStep))
        return fmi2Error;
    return layer_do_step(c, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

/* Exactly the standard calls in a loop, so that a block gives the same bits, messages and
 * failures as the host's own loop of them, without a call from the host per step. */
fmi2Status reacharm_fmi2DoStepsLog(fmi2Component comp, fmi2Real t0, fmi2Real dt, size_t n_steps,
                                   const fmi2ValueReference vr[], size_t nvr, fmi2Real rows[],
                                   const size_t checked[], size_t n_checked, fmi2Real bound,
                                   int land, size_t *n_rows, int *stopped)
{
    static const char *const fn = "reacharm_fmi2DoStepsLog";
    Instance *c = comp;
    fmi2Status worst = fmi2OK, status;
    size_t i;
    if (!ALLOWED(c, reacharm_fmi2DoStepsLog)
        || layer_steps_refused(c, fn, n_steps, dt, vr, nvr, rows, nvr, checked, n_checked, bound,
                               n_rows, stopped))
        return fmi2Error;
    *n_rows = 0;
    *stopped = STEPS_DONE;
    for (i = 0; i < n_steps; i++) {
        fmi2Real *row = rows + i * nvr;
        if (land)
            layer_land_next_step(c);
        status = fmi2DoStep(c, t0 + (double)i * dt, dt, fmi2True);
        if (status > fmi2Warning) {
            *stopped = STEPS_STEP_FAILED;
            return status;
        }
        worst = status > worst ? status : worst;
        status = fmi2GetReal(c, vr, nvr, row);
        if (status > fmi2Warning) {
            *stopped = STEPS_GET_FAILED;
            return status;
        }
        worst = status > worst ? status : worst;
        *n_rows = i + 1;
        if (layer_row_outside(row, checked, n_checked, bound)) {
            *stopped = STEPS_OUT_OF_BOUND;
            break;
        }
    }
    return worst;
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
