/* FMI 3.0 Co-Simulation: fmi3DoStep (layer_step.c) and output derivatives. Inputs hold their
 * value over a step: FMI 3.0 has no input derivatives. */
#include "fmi3_layer.h"

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    Instance *c = instance;
    /* never allowed: without event mode the FMU goes from initialization to step mode */
    return ALLOWED(c, fmi3EnterStepMode) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    static const char *const fn = "fmi3GetOutputDerivatives";
    Instance *c = instance;
    size_t i, n, k = 0;
    int j, index;
    if (!ALLOWED(c, fmi3GetOutputDerivatives))
        return fmi3Error;
    if (nValueReferences == 0)
        return fmi3OK;
    if (layer_null_arg(c, fn, "valueReferences", valueReferences)
        || layer_null_arg(c, fn, "orders", orders) || layer_null_arg(c, fn, "values", values)
        || !fmi3_count(c, fn, valueReferences, nValueReferences, 0, &n)
        || layer_wrong_size(c, fn, "nValues", nValues, (int)n))
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++) {
        const Fmi3Variable *v = fmi3_variable(valueReferences[i]);
        if (layer_var_kind(c, fmi3_scalar(v, 0), &index) != VAR_OUTPUT)
            return layer_reject(c, "%s: value reference %u ('%s') is not an output", fn,
                                valueReferences[i], v->name);
        if (orders[i] != 1)
            return layer_reject(c,
                                "%s: order %d for '%s' is not provided; maxOutputDerivativeOrder "
                                "is 1",
                                fn, (int)orders[i], v->name);
    }
    if (layer_ensure_rhs(c) != LAYER_OK || layer_ensure_jacobian(c) != LAYER_OK)
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++) {
        const Fmi3Variable *v = fmi3_variable(valueReferences[i]);
        for (j = 0; j < v->count; j++) {
            layer_var_kind(c, fmi3_scalar(v, j), &index);
            values[k++] = layer_output_derivative(c, index);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    static const char *const fn = "fmi3DoStep";
    Instance *c = instance;
    Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!ALLOWED(c, fmi3DoStep))
        return fmi3Error;
    if (layer_null_arg(c, fn, "eventHandlingNeeded", eventHandlingNeeded)
        || layer_null_arg(c, fn, "terminateSimulation", terminateSimulation)
        || layer_null_arg(c, fn, "earlyReturn", earlyReturn)
        || layer_null_arg(c, fn, "lastSuccessfulTime", lastSuccessfulTime))
        return fmi3Error;
    status = layer_do_step(c, fn, currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = c->time; /* after a failure: the last point the integrator reached */
    return status;
}

/* Exactly the standard calls in a loop, as reacharm_fmi2DoStepsLog (fmi2_cs.c). */
fmi3Status reacharm_fmi3DoStepsLog(fmi3Instance instance, fmi3Float64 t0, fmi3Float64 dt,
                                   size_t n_steps, const fmi3ValueReference vr[], size_t nvr,
                                   fmi3Float64 rows[], size_t nValues, const size_t checked[],
                                   size_t n_checked, fmi3Float64 bound, int land,
                                   size_t *n_rows, int *stopped)
{
    static const char *const fn = "reacharm_fmi3DoStepsLog";
    Instance *c = instance;
    fmi3Status worst = fmi3OK, status;
    fmi3Boolean event, terminate, early;
    fmi3Float64 reached;
    size_t i;
    if (!ALLOWED(c, reacharm_fmi3DoStepsLog)
        || layer_steps_refused(c, fn, n_steps, dt, vr, nvr, rows, nValues, checked, n_checked,
                               bound, n_rows, stopped))
        return fmi3Error;
    *n_rows = 0;
    *stopped = STEPS_DONE;
    for (i = 0; i < n_steps; i++) {
        fmi3Float64 *row = rows + i * nValues;
        if (land)
            layer_land_next_step(c);
        status = fmi3DoStep(c, t0 + (double)i * dt, dt, fmi3True, &event, &terminate, &early,
                            &reached);
        if (status > fmi3Warning) {
            *stopped = STEPS_STEP_FAILED;
            return status;
        }
        worst = status > worst ? status : worst;
        status = fmi3GetFloat64(c, vr, nvr, row, nValues);
        if (status > fmi3Warning) {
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

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    Instance *c = instance;
    (void)clockReference;
    (void)activationTime;
    if (!ALLOWED(c, fmi3ActivateModelPartition))
        return fmi3Error;
    return layer_reject(c, "fmi3ActivateModelPartition: this FMU has no Scheduled Execution "
                           "interface");
}
