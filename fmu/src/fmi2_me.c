/* Model Exchange: a purely continuous model, so no events, no event indicators. */
#include <math.h>
#include <string.h>

#include "fmi2_layer.h"

fmi2Status fmi2EnterEventMode(fmi2Component comp)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2EnterEventMode))
        return fmi2Error;
    c->mode = MODE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *eventInfo)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2NewDiscreteStates))
        return fmi2Error;
    if (layer_null_arg(c, "fmi2NewDiscreteStates", "eventInfo", eventInfo))
        return fmi2Error;
    /* A purely continuous model: no discrete states, no time events. */
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2EnterContinuousTimeMode))
        return fmi2Error;
    c->mode = MODE_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    Instance *c = comp;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!ALLOWED(c, fmi2CompletedIntegratorStep))
        return fmi2Error;
    if (layer_null_arg(c, "fmi2CompletedIntegratorStep", "enterEventMode", enterEventMode)
        || layer_null_arg(c, "fmi2CompletedIntegratorStep", "terminateSimulation",
                          terminateSimulation))
        return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2SetTime))
        return fmi2Error;
    /* stopTime is not enforced here: variable-step integrators such as CVode evaluate
     * beyond it and interpolate back. */
    if (!isfinite(time))
        return layer_reject(c, "fmi2SetTime: time %g is not finite", time);
    if (layer_assign(&c->time, time))
        layer_invalidate(c);
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx)
{
    Instance *c = comp;
    int i, changed = 0;
    if (!ALLOWED(c, fmi2SetContinuousStates))
        return fmi2Error;
    if (layer_wrong_size(c, "fmi2SetContinuousStates", "nx", nx, c->nx))
        return fmi2Error;
    if (nx > 0 && layer_null_arg(c, "fmi2SetContinuousStates", "x", x))
        return fmi2Error;
    for (i = 0; i < c->nx; i++)
        if (!isfinite(x[i]))
            return layer_reject(c, "fmi2SetContinuousStates: value %g for state '%s' is not finite",
                                x[i], layer_var_name((fmi2ValueReference)i));
    for (i = 0; i < c->nx; i++)
        changed |= layer_assign(&c->x[i], x[i]);
    if (changed)
        layer_invalidate(c);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real derivatives[], size_t nx)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2GetDerivatives))
        return fmi2Error;
    if (layer_wrong_size(c, "fmi2GetDerivatives", "nx", nx, c->nx))
        return fmi2Error;
    if (nx == 0)
        return fmi2OK;
    if (layer_null_arg(c, "fmi2GetDerivatives", "derivatives", derivatives)
        || layer_ensure_rhs(c) != fmi2OK)
        return fmi2Error;
    memcpy(derivatives, c->xdot, nx * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real eventIndicators[], size_t ni)
{
    Instance *c = comp;
    (void)eventIndicators; /* there are none */
    if (!ALLOWED(c, fmi2GetEventIndicators))
        return fmi2Error;
    return layer_wrong_size(c, "fmi2GetEventIndicators", "ni", ni, 0) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2GetContinuousStates))
        return fmi2Error;
    if (layer_wrong_size(c, "fmi2GetContinuousStates", "nx", nx, c->nx))
        return fmi2Error;
    if (nx == 0)
        return fmi2OK;
    if (layer_null_arg(c, "fmi2GetContinuousStates", "x", x) || layer_ensure_x0(c) != fmi2OK)
        return fmi2Error;
    memcpy(x, c->x, nx * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x_nominal[], size_t nx)
{
    Instance *c = comp;
    size_t i;
    if (!ALLOWED(c, fmi2GetNominalsOfContinuousStates))
        return fmi2Error;
    if (layer_wrong_size(c, "fmi2GetNominalsOfContinuousStates", "nx", nx, c->nx))
        return fmi2Error;
    if (nx > 0 && layer_null_arg(c, "fmi2GetNominalsOfContinuousStates", "x_nominal", x_nominal))
        return fmi2Error;
    for (i = 0; i < nx; i++)
        x_nominal[i] = 1.0;
    return fmi2OK;
}

