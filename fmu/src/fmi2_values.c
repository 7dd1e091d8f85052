/* fmi2Get/fmi2Set of variables. Everything is fmi2Real; the Integer, Boolean and String
 * calls exist only to refuse references. */
#include "fmi2_layer.h"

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
    for (i = 0; i < nvr; i++)
        if (layer_get_value(c, vr[i], &value[i]) != LAYER_OK)
            return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    Instance *c = comp;
    size_t i;
    if (!ALLOWED(c, fmi2SetReal))
        return fmi2Error;
    if (nvr == 0)
        return fmi2OK;
    if (layer_null_arg(c, "fmi2SetReal", "vr", vr)
        || layer_null_arg(c, "fmi2SetReal", "value", value))
        return fmi2Error;
    /* Validate everything first so that a rejected call changes nothing. */
    for (i = 0; i < nvr; i++)
        if (layer_refuse_value(c, "fmi2SetReal", vr[i], value[i]))
            return fmi2Error;
    for (i = 0; i < nvr; i++)
        layer_set_value(c, vr[i], value[i]);
    return fmi2OK;
}

/* The model has only Real variables: any Integer, Boolean or String reference is unknown. */
static fmi2Status no_such_variables(Instance *c, CallRuleIndex rule,
                                    const fmi2ValueReference vr[], size_t nvr, const void *value)
{
    const char *function = fmi2_call_rules[rule].function;
    if (!layer_allowed(c, &fmi2_call_rules[rule]))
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

