/* fmi2Get/fmi2Set of variables. Everything is fmi2Real; the Integer, Boolean and String
 * calls exist only to refuse references. */
#include <math.h>

#include "fmi2_instance.h"

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    Instance *c = comp;
    size_t i;
    int index;
    if (!ALLOWED(c, fmi2GetReal))
        return fmi2Error;
    if (nvr == 0)
        return fmi2OK;
    if (layer_null_arg(c, "fmi2GetReal", "vr", vr)
        || layer_null_arg(c, "fmi2GetReal", "value", value))
        return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (layer_var_kind(c, vr[i], &index) == VAR_UNKNOWN)
            return layer_reject(c, "fmi2GetReal: unknown value reference %u", vr[i]);
    for (i = 0; i < nvr; i++) {
        switch (layer_var_kind(c, vr[i], &index)) {
        case VAR_STATE:
            if (layer_ensure_x0(c) != fmi2OK)
                return fmi2Error;
            value[i] = c->x[index];
            break;
        case VAR_DERIVATIVE:
            if (layer_ensure_rhs(c) != fmi2OK)
                return fmi2Error;
            value[i] = c->xdot[index];
            break;
        case VAR_INPUT:
            value[i] = c->u[index];
            break;
        case VAR_OUTPUT:
            if (layer_ensure_outputs(c) != fmi2OK)
                return fmi2Error;
            value[i] = c->y[index];
            break;
        case VAR_PARAMETER:
            if (layer_ensure_parameters(c) != fmi2OK)
                return fmi2Error;
            value[i] = c->p[index];
            break;
        case VAR_UNKNOWN:
            break; /* excluded above */
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    Instance *c = comp;
    char range[80];
    size_t i;
    int index;
    if (!ALLOWED(c, fmi2SetReal))
        return fmi2Error;
    if (nvr == 0)
        return fmi2OK;
    if (layer_null_arg(c, "fmi2SetReal", "vr", vr)
        || layer_null_arg(c, "fmi2SetReal", "value", value))
        return fmi2Error;
    /* Validate everything first so that a rejected call changes nothing. */
    for (i = 0; i < nvr; i++) {
        switch (layer_var_kind(c, vr[i], &index)) {
        case VAR_UNKNOWN:
            return layer_reject(c, "fmi2SetReal: unknown value reference %u", vr[i]);
        case VAR_STATE:
            return layer_reject(c,
                                "fmi2SetReal: '%s' is a state (initial=\"calculated\"); states "
                                "follow the parameters, or fmi2SetContinuousStates in Model "
                                "Exchange",
                                layer_var_name(vr[i]));
        case VAR_DERIVATIVE:
        case VAR_OUTPUT:
            return layer_reject(c, "fmi2SetReal: '%s' is calculated by the model and cannot be set",
                                layer_var_name(vr[i]));
        case VAR_PARAMETER:
            if (!(c->mode & MODES_BEFORE_RUN))
                return layer_reject(c,
                                    "fmi2SetReal: parameter '%s' has variability=\"fixed\" and "
                                    "can only be set before fmi2ExitInitializationMode (state "
                                    "is '%s')",
                                    layer_var_name(vr[i]), layer_mode_name(c->mode));
            break;
        case VAR_INPUT:
            break;
        }
        if (!isfinite(value[i]))
            return layer_reject(c, "fmi2SetReal: value %g for '%s' is not finite", value[i],
                                layer_var_name(vr[i]));
        if (layer_outside_range(layer_var_kind(c, vr[i], &index), index, value[i], range,
                                sizeof range))
            return layer_reject(c,
                                "fmi2SetReal: value %.15g for '%s' is outside its declared range "
                                "%s (min/max in modelDescription.xml)",
                                value[i], layer_var_name(vr[i]), range);
    }
    for (i = 0; i < nvr; i++) {
        VarKind kind = layer_var_kind(c, vr[i], &index);
        if (kind == VAR_INPUT)
            layer_set_input(c, index, value[i]);
        else if (kind == VAR_PARAMETER)
            layer_set_parameter(c, index, value[i]);
    }
    return fmi2OK;
}

/* The model has only Real variables: any Integer, Boolean or String reference is unknown. */
static fmi2Status no_such_variables(Instance *c, CallRuleIndex rule,
                                    const fmi2ValueReference vr[], size_t nvr, const void *value)
{
    const char *function = layer_call_rules[rule].function;
    if (!layer_allowed(c, &layer_call_rules[rule]))
        return fmi2Error;
    if (nvr == 0)
        return fmi2OK;
    if (layer_null_arg(c, function, "vr", vr) || layer_null_arg(c, function, "value", value))
        return fmi2Error;
    return layer_reject(c, "%s: unknown value reference %u (this FMU has only Real variables)",
                        function, vr[0]);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    return no_such_variables(c, CALL_fmi2GetInteger, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    return no_such_variables(c, CALL_fmi2GetBoolean, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    return no_such_variables(c, CALL_fmi2GetString, vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    return no_such_variables(c, CALL_fmi2SetInteger, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    return no_such_variables(c, CALL_fmi2SetBoolean, vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    return no_such_variables(c, CALL_fmi2SetString, vr, nvr, value);
}

