/* FMI 3.0 variables: the array table, fmi3Get/SetFloat64, and the other types' and the clocks'
 * functions, which exist only to refuse references. */
#include "fmi3_layer.h"

/* Value reference k + 1 is entry k (fmu_config.h); + 1: C has no empty arrays. */
static const Fmi3Variable variables[FMU3_N_VARIABLES + 1] = {FMU3_VARIABLES {0, 0, "?"}};
static const int scalars[N_VARIABLES + 1] = {FMU3_SCALARS 0};

const Fmi3Variable *fmi3_variable(fmi3ValueReference vr)
{
    return vr >= 1 && vr <= FMU3_N_VARIABLES ? &variables[vr - 1] : NULL;
}

ScalarRef fmi3_scalar(const Fmi3Variable *v, int k)
{
    return (ScalarRef)scalars[v->offset + k];
}

int fmi3_count(const Instance *c, const char *function, const fmi3ValueReference vr[],
               size_t nvr, int time_allowed, size_t *n)
{
    size_t i;
    *n = 0;
    for (i = 0; i < nvr; i++) {
        const Fmi3Variable *v = fmi3_variable(vr[i]);
        if (vr[i] == FMI3_TIME && time_allowed) {
            *n += 1;
            continue;
        }
        if (!v) {
            layer_reject(c, vr[i] == FMI3_TIME ? "%s: value reference %u is the independent "
                                                 "variable time, which is not allowed here"
                                               : "%s: unknown value reference %u",
                         function, vr[i]);
            return 0;
        }
        *n += (size_t)v->count;
    }
    return 1;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    static const char *const fn = "fmi3GetFloat64";
    Instance *c = instance;
    size_t i, n, k = 0;
    int j;
    if (!ALLOWED(c, fmi3GetFloat64))
        return fmi3Error;
    if (nValueReferences == 0)
        return fmi3OK;
    if (layer_null_arg(c, fn, "valueReferences", valueReferences)
        || layer_null_arg(c, fn, "values", values)
        || !fmi3_count(c, fn, valueReferences, nValueReferences, 1, &n)
        || layer_wrong_size(c, fn, "nValues", nValues, (int)n))
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++) {
        const Fmi3Variable *v = fmi3_variable(valueReferences[i]);
        if (!v) {
            values[k++] = c->time;
            continue;
        }
        for (j = 0; j < v->count; j++)
            if (layer_get_value(c, fmi3_scalar(v, j), &values[k++]) != LAYER_OK)
                return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    static const char *const fn = "fmi3SetFloat64";
    Instance *c = instance;
    size_t i, n, k;
    int j;
    if (!ALLOWED(c, fmi3SetFloat64))
        return fmi3Error;
    if (nValueReferences == 0)
        return fmi3OK;
    if (layer_null_arg(c, fn, "valueReferences", valueReferences)
        || layer_null_arg(c, fn, "values", values)
        || !fmi3_count(c, fn, valueReferences, nValueReferences, 0, &n)
        || layer_wrong_size(c, fn, "nValues", nValues, (int)n))
        return fmi3Error;
    /* Validate everything first so that a rejected call changes nothing. */
    for (i = 0, k = 0; i < nValueReferences; i++) {
        const Fmi3Variable *v = fmi3_variable(valueReferences[i]);
        for (j = 0; j < v->count; j++)
            if (layer_refuse_value(c, fn, fmi3_scalar(v, j), values[k++]))
                return fmi3Error;
    }
    for (i = 0, k = 0; i < nValueReferences; i++) {
        const Fmi3Variable *v = fmi3_variable(valueReferences[i]);
        for (j = 0; j < v->count; j++)
            layer_set_value(c, fmi3_scalar(v, j), values[k++]);
    }
    return fmi3OK;
}

/* Every variable is Float64: any reference of another type is unknown. */
static fmi3Status no_such_variables(Instance *c, const CallRule *rule,
                                    const fmi3ValueReference vr[], size_t nvr)
{
    if (!layer_allowed(c, rule))
        return fmi3Error;
    if (nvr == 0)
        return fmi3OK;
    if (layer_null_arg(c, rule->function, "valueReferences", vr))
        return fmi3Error;
    return layer_reject(c, "%s: unknown value reference %u (this FMU has only Float64 variables)",
                        rule->function, vr[0]);
}

#define REFUSE_GET(name, type)                                                               \
    fmi3Status fmi3Get##name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                             type values[], size_t nValues)                                 \
    {                                                                                        \
        (void)values;                                                                        \
        (void)nValues;                                                                       \
        return no_such_variables(instance, RULE(fmi3Get##name), vr, nvr);                   \
    }
#define REFUSE_SET(name, type)                                                               \
    fmi3Status fmi3Set##name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                             const type values[], size_t nValues)                           \
    {                                                                                        \
        (void)values;                                                                        \
        (void)nValues;                                                                       \
        return no_such_variables(instance, RULE(fmi3Set##name), vr, nvr);                   \
    }
#define REFUSE(name, type) REFUSE_GET(name, type) REFUSE_SET(name, type)

REFUSE(Float32, fmi3Float32)
REFUSE(Int8, fmi3Int8)
REFUSE(UInt8, fmi3UInt8)
REFUSE(Int16, fmi3Int16)
REFUSE(UInt16, fmi3UInt16)
REFUSE(Int32, fmi3Int32)
REFUSE(UInt32, fmi3UInt32)
REFUSE(Int64, fmi3Int64)
REFUSE(UInt64, fmi3UInt64)
REFUSE(Boolean, fmi3Boolean)
REFUSE(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_such_variables(instance, RULE(fmi3GetBinary), vr, nvr);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_such_variables(instance, RULE(fmi3SetBinary), vr, nvr);
}

/* -- clocks: there are none ----------------------------------------------------------- */

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[])
{
    (void)values;
    return no_such_variables(instance, RULE(fmi3GetClock), vr, nvr);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[])
{
    (void)values;
    return no_such_variables(instance, RULE(fmi3SetClock), vr, nvr);
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)intervals;
    (void)qualifiers;
    return no_such_variables(instance, RULE(fmi3GetIntervalDecimal), vr, nvr);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return no_such_variables(instance, RULE(fmi3GetIntervalFraction), vr, nvr);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[])
{
    (void)shifts;
    return no_such_variables(instance, RULE(fmi3GetShiftDecimal), vr, nvr);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)counters;
    (void)resolutions;
    return no_such_variables(instance, RULE(fmi3GetShiftFraction), vr, nvr);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, const fmi3Float64 intervals[])
{
    (void)intervals;
    return no_such_variables(instance, RULE(fmi3SetIntervalDecimal), vr, nvr);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)counters;
    (void)resolutions;
    return no_such_variables(instance, RULE(fmi3SetIntervalFraction), vr, nvr);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[])
{
    (void)shifts;
    return no_such_variables(instance, RULE(fmi3SetShiftDecimal), vr, nvr);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)counters;
    (void)resolutions;
    return no_such_variables(instance, RULE(fmi3SetShiftFraction), vr, nvr);
}
