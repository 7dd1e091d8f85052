/* Logging, the call-rule check, argument checks, and the scalar variables of the FMI layer with
 * their declared ranges. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "layer.h"

const char *const layer_log_category_names[N_LOG_CATEGORIES] = {
    "logStatusError", "logStatusDiscard", "logFmiCall", "logIntegrator"};

/* ------------------------------------------------------------------------------------ */
/* logging                                                                                */

void layer_vlog(const LogTarget *target, Status status, unsigned category, const char *fmt,
                va_list ap)
{
    char text[1024];
    const char *category_name = "logStatusError";
    unsigned k;
    if (!target->logger)
        return;
    for (k = 0; k < N_LOG_CATEGORIES; k++)
        if (category == 1u << k)
            category_name = layer_log_category_names[k];
    vsnprintf(text, sizeof text, fmt, ap);
    target->emit(target, status, category_name, text);
}

void layer_log(const Instance *c, Status status, unsigned category, const char *fmt, ...)
{
    va_list ap;
    if (category != LOG_ERROR && !(c->log_mask & category))
        return;
    va_start(ap, fmt);
    layer_vlog(&c->log, status, category, fmt, ap);
    va_end(ap);
}

void layer_log_error(const LogTarget *target, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    layer_vlog(target, LAYER_ERROR, LOG_ERROR, fmt, ap);
    va_end(ap);
}

Status layer_reject(const Instance *c, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    layer_vlog(&c->log, LAYER_ERROR, LOG_ERROR, fmt, ap);
    va_end(ap);
    return LAYER_ERROR;
}

Status layer_fail(Instance *c, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    layer_vlog(&c->log, LAYER_ERROR, LOG_ERROR, fmt, ap);
    va_end(ap);
    c->mode = MODE_ERROR;
    return LAYER_ERROR;
}

const char *layer_mode_name(const Instance *c, Mode mode)
{
    switch (mode) {
    case MODE_INSTANTIATED: return "instantiated";
    case MODE_INIT: return "initialization mode";
    case MODE_EVENT: return "event mode";
    case MODE_CONTINUOUS: return "continuous-time mode";
    case MODE_STEP_COMPLETE: return c->fmi_version == 3 ? "step mode" : "step complete";
    case MODE_TERMINATED: return "terminated";
    case MODE_ERROR: return "error";
    }
    return "?";
}

Status layer_set_debug_logging(Instance *c, const char *function, int logging_on, size_t n,
                               const char *const categories[])
{
    unsigned mask = 0;
    size_t i;
    if (n == 0) {
        c->log_mask = logging_on ? LOG_ALL : 0;
        return LAYER_OK;
    }
    if (layer_null_arg(c, function, "categories", categories))
        return LAYER_ERROR;
    for (i = 0; i < n; i++) {
        unsigned k, found = 0;
        for (k = 0; k < N_LOG_CATEGORIES; k++)
            if (categories[i] && strcmp(categories[i], layer_log_category_names[k]) == 0)
                found = 1u << k;
        if (!found)
            return layer_reject(c,
                                "%s: unknown log category '%s' (see <LogCategories> in "
                                "modelDescription.xml)",
                                function, categories[i] ? categories[i] : "(null)");
        mask |= found;
    }
    c->log_mask = logging_on ? c->log_mask | mask : c->log_mask & ~mask;
    return LAYER_OK;
}

/* ------------------------------------------------------------------------------------ */
/* call sequence and arguments                                                            */


static const char *interface_name(Interface type)
{
    return type == INTERFACE_ME ? "Model Exchange" : "Co-Simulation";
}

/* NULL instances cannot even be told about it. */
int layer_allowed(const Instance *c, const CallRule *rule)
{
    if (!c)
        return 0;
    if (!(rule->interfaces & (1u << c->type))) {
        layer_reject(c, "%s: only for %s; this instance was instantiated for %s", rule->function,
                     interface_name(c->type == INTERFACE_ME ? INTERFACE_CS : INTERFACE_ME),
                     interface_name(c->type));
        return 0;
    }
    if (!(c->mode & rule->modes)) {
        layer_reject(c, "%s: illegal call sequence, not allowed in state '%s'", rule->function,
                     layer_mode_name(c, c->mode));
        return 0;
    }
    return 1;
}

int layer_null_arg(const Instance *c, const char *function, const char *arg, const void *p)
{
    if (p)
        return 0;
    layer_reject(c, "%s: argument '%s' must not be NULL", function, arg);
    return 1;
}

int layer_wrong_size(const Instance *c, const char *function, const char *arg, size_t given,
                     int expected)
{
    if (given == (size_t)expected)
        return 0;
    layer_reject(c, "%s: %s = %zu, but the model has %d", function, arg, given, expected);
    return 1;
}

/* ------------------------------------------------------------------------------------ */
/* variables                                                                              */

const char *layer_var_name(ScalarRef vr)
{
    if (model_info.names && vr < (ScalarRef)N_VARIABLES && model_info.names[vr])
        return model_info.names[vr];
    return "?";
}

/* The declared ranges of the inputs, then of the parameters (+ 1: C has no empty arrays). */
static const double declared_min[FMU_NU + FMU_NP + 1] = {FMU_MIN 0.0};
static const double declared_max[FMU_NU + FMU_NP + 1] = {FMU_MAX 0.0};

int layer_outside_range(VarKind kind, int index, double value, char *range, size_t size)
{
    int k = kind == VAR_INPUT ? index : FMU_NU + index;
    double lo = declared_min[k], hi = declared_max[k];
    if (value >= lo && value <= hi)
        return 0;
    if (isinf(hi))
        snprintf(range, size, "min %.15g", lo);
    else if (isinf(lo))
        snprintf(range, size, "max %.15g", hi);
    else
        snprintf(range, size, "[%.15g, %.15g]", lo, hi);
    return 1;
}

int layer_refuse_value(const Instance *c, const char *function, ScalarRef vr, double value)
{
    char range[80];
    int index;
    switch (layer_var_kind(c, vr, &index)) {
    case VAR_UNKNOWN:
        layer_reject(c, "%s: unknown value reference %u", function, vr);
        return 1;
    case VAR_STATE:
        layer_reject(c,
                     "%s: '%s' is a state (initial=\"calculated\"); states follow the parameters, "
                     "or are set with SetContinuousStates in Model Exchange",
                     function, layer_var_name(vr));
        return 1;
    case VAR_DERIVATIVE:
    case VAR_OUTPUT:
        layer_reject(c, "%s: '%s' is calculated by the model and cannot be set", function,
                     layer_var_name(vr));
        return 1;
    case VAR_PARAMETER:
        if (!(c->mode & MODES_BEFORE_RUN)) {
            layer_reject(c,
                         "%s: parameter '%s' has variability=\"fixed\" and can only be set before "
                         "the end of initialization mode (state is '%s')",
                         function, layer_var_name(vr), layer_mode_name(c, c->mode));
            return 1;
        }
        break;
    case VAR_INPUT:
        break;
    }
    if (!isfinite(value)) {
        layer_reject(c, "%s: value %g for '%s' is not finite", function, value, layer_var_name(vr));
        return 1;
    }
    if (layer_outside_range(layer_var_kind(c, vr, &index), index, value, range, sizeof range)) {
        layer_reject(c,
                     "%s: value %.15g for '%s' is outside its declared range %s (min/max in "
                     "modelDescription.xml)",
                     function, value, layer_var_name(vr), range);
        return 1;
    }
    return 0;
}

void layer_set_value(Instance *c, ScalarRef vr, double value)
{
    int index;
    VarKind kind = layer_var_kind(c, vr, &index);
    if (kind == VAR_INPUT)
        layer_set_input(c, index, value);
    else if (kind == VAR_PARAMETER)
        layer_set_parameter(c, index, value);
}

/* The bound parameters and (in initialization mode) the states follow what they depend on:
 * layer_ensure_x0 would change nothing. */
static int settled(const Instance *c)
{
    return c->bound_valid && (c->mode != MODE_INIT || c->x0_valid);
}

Status layer_get_value(Instance *c, ScalarRef vr, double *value)
{
    int index;
    /* A host reads many values per call: skip the ensure calls that would do nothing. Valid
     * outputs were computed after the parameters and states settled, and whatever unsettles
     * them clears the caches; the integrator's derivative can be valid before they settle. */
    switch (layer_var_kind(c, vr, &index)) {
    case VAR_STATE:
        if (!settled(c) && layer_ensure_x0(c) != LAYER_OK)
            return LAYER_ERROR;
        *value = c->x[index];
        break;
    case VAR_DERIVATIVE:
        if (!(c->xdot_valid && settled(c)) && layer_ensure_rhs(c) != LAYER_OK)
            return LAYER_ERROR;
        *value = c->xdot[index];
        break;
    case VAR_INPUT:
        *value = c->u[index];
        break;
    case VAR_OUTPUT:
        if (!c->y_valid && layer_ensure_outputs(c) != LAYER_OK)
            return LAYER_ERROR;
        *value = c->y[index];
        break;
    case VAR_PARAMETER:
        if (layer_ensure_parameters(c) != LAYER_OK)
            return LAYER_ERROR;
        *value = c->p[index];
        break;
    case VAR_UNKNOWN:
        return layer_reject(c, "unknown value reference %u", vr);
    }
    return LAYER_OK;
}

void layer_invalidate(Instance *c)
{
    c->xdot_valid = c->y_valid = c->jac_valid = 0;
}

int layer_assign(double *dst, double value)
{
    if (memcmp(dst, &value, sizeof value) == 0)
        return 0;
    *dst = value;
    return 1;
}
