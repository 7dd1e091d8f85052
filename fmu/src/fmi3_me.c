/* FMI 3.0 Model Exchange: a purely continuous model, so no events, no event indicators. */
#include <math.h>
#include <string.h>

#include "fmi3_layer.h"

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3EnterContinuousTimeMode))
        return fmi3Error;
    c->mode = MODE_CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    static const char *const fn = "fmi3CompletedIntegratorStep";
    Instance *c = instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!ALLOWED(c, fmi3CompletedIntegratorStep))
        return fmi3Error;
    if (layer_null_arg(c, fn, "enterEventMode", enterEventMode)
        || layer_null_arg(c, fn, "terminateSimulation", terminateSimulation))
        return fmi3Error;
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3SetTime))
        return fmi3Error;
    /* stopTime is not enforced here: variable-step integrators evaluate beyond it and
     * interpolate back. */
    if (!isfinite(time))
        return layer_reject(c, "fmi3SetTime: time %g is not finite", time);
    if (layer_assign(&c->time, time))
        layer_invalidate(c);
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    static const char *const fn = "fmi3SetContinuousStates";
    Instance *c = instance;
    const double *x = continuousStates;
    int i, changed = 0;
    if (!ALLOWED(c, fmi3SetContinuousStates))
        return fmi3Error;
    if (layer_wrong_size(c, fn, "nContinuousStates", nContinuousStates, c->nx))
        return fmi3Error;
    if (c->nx > 0 && layer_null_arg(c, fn, "continuousStates", x))
        return fmi3Error;
    for (i = 0; i < c->nx; i++)
        if (!isfinite(x[i]))
            return layer_reject(c, "%s: value %g for state '%s' is not finite", fn, x[i],
                                layer_var_name((ScalarRef)i));
    for (i = 0; i < c->nx; i++)
        changed |= layer_assign(&c->x[i], x[i]);
    if (changed)
        layer_invalidate(c);
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    static const char *const fn = "fmi3GetContinuousStateDerivatives";
    Instance *c = instance;
    if (!ALLOWED(c, fmi3GetContinuousStateDerivatives))
        return fmi3Error;
    if (layer_wrong_size(c, fn, "nContinuousStates", nContinuousStates, c->nx))
        return fmi3Error;
    if (nContinuousStates == 0)
        return fmi3OK;
    if (layer_null_arg(c, fn, "derivatives", derivatives) || layer_ensure_rhs(c) != LAYER_OK)
        return fmi3Error;
    memcpy(derivatives, c->xdot, nContinuousStates * sizeof(double));
    return fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators)
{
    Instance *c = instance;
    (void)eventIndicators; /* there are none */
    if (!ALLOWED(c, fmi3GetEventIndicators))
        return fmi3Error;
    return layer_wrong_size(c, "fmi3GetEventIndicators", "nEventIndicators", nEventIndicators, 0)
               ? fmi3Error
               : fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    static const char *const fn = "fmi3GetContinuousStates";
    Instance *c = instance;
    if (!ALLOWED(c, fmi3GetContinuousStates))
        return fmi3Error;
    if (layer_wrong_size(c, fn, "nContinuousStates", nContinuousStates, c->nx))
        return fmi3Error;
    if (nContinuousStates == 0)
        return fmi3OK;
    if (layer_null_arg(c, fn, "continuousStates", continuousStates)
        || layer_ensure_x0(c) != LAYER_OK)
        return fmi3Error;
    memcpy(continuousStates, c->x, nContinuousStates * sizeof(double));
    return fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    static const char *const fn = "fmi3GetNominalsOfContinuousStates";
    Instance *c = instance;
    size_t i;
    if (!ALLOWED(c, fmi3GetNominalsOfContinuousStates))
        return fmi3Error;
    if (layer_wrong_size(c, fn, "nContinuousStates", nContinuousStates, c->nx))
        return fmi3Error;
    if (nContinuousStates > 0 && layer_null_arg(c, fn, "nominals", nominals))
        return fmi3Error;
    for (i = 0; i < nContinuousStates; i++)
        nominals[i] = 1.0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3GetNumberOfEventIndicators)
        || layer_null_arg(c, "fmi3GetNumberOfEventIndicators", "nEventIndicators",
                          nEventIndicators))
        return fmi3Error;
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3GetNumberOfContinuousStates)
        || layer_null_arg(c, "fmi3GetNumberOfContinuousStates", "nContinuousStates",
                          nContinuousStates))
        return fmi3Error;
    *nContinuousStates = (size_t)c->nx;
    return fmi3OK;
}
