/* Logging, call-sequence and argument checks, and the variable table of the FMI layer. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmi2_instance.h"

const char *const layer_log_category_names[N_LOG_CATEGORIES] = {
    "logStatusError", "logStatusDiscard", "logFmiCall", "logIntegrator"};

/* ------------------------------------------------------------------------------------ */
/* logging                                                                                */

void layer_vlog(fmi2CallbackLogger logger, fmi2ComponentEnvironment env, const char *name,
                fmi2Status status, unsigned category, const char *fmt, va_list ap)
{
    char text[1024], escaped[2 * sizeof text];
    const char *category_name = "logStatusError";
    size_t i, j = 0;
    unsigned k;
    if (!logger)
        return;
    for (k = 0; k < N_LOG_CATEGORIES; k++)
        if (category == 1u << k)
            category_name = layer_log_category_names[k];
    vsnprintf(text, sizeof text, fmt, ap);
    /* The logger treats the message as a printf format: escape '%' from names and values. */
    for (i = 0; text[i] != '\0'; i++) {
        if (text[i] == '%')
            escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    logger(env, name, status, category_name, escaped);
}

void layer_log(const Instance *c, fmi2Status status, unsigned category, const char *fmt, ...)
{
    va_list ap;
    if (category != LOG_ERROR && !(c->log_mask & category))
        return;
    va_start(ap, fmt);
    layer_vlog(c->logger, c->env, c->name, status, category, fmt, ap);
    va_end(ap);
}

fmi2Status layer_reject(const Instance *c, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    layer_vlog(c->logger, c->env, c->name, fmi2Error, LOG_ERROR, fmt, ap);
    va_end(ap);
    return fmi2Error;
}

fmi2Status layer_fail(Instance *c, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    layer_vlog(c->logger, c->env, c->name, fmi2Error, LOG_ERROR, fmt, ap);
    va_end(ap);
    c->mode = MODE_ERROR;
    return fmi2Error;
}

const char *layer_mode_name(Mode mode)
{
    switch (mode) {
    case MODE_INSTANTIATED: return "instantiated";
    case MODE_INIT: return "initialization mode";
    case MODE_EVENT: return "event mode";
    case MODE_CONTINUOUS: return "continuous-time mode";
    case MODE_STEP_COMPLETE: return "step complete";
    case MODE_TERMINATED: return "terminated";
    case MODE_ERROR: return "error";
    }
    return "?";
}

/* ------------------------------------------------------------------------------------ */
/* call sequence and arguments                                                            */

#define CALL_RULE(function, modes, types) {#function, modes, types},
const CallRule layer_call_rules[N_CALL_RULES] = {FMI2_CALL_RULES(CALL_RULE)};
#undef CALL_RULE

static const char *type_name(fmi2Type type)
{
    return type == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation";
}

/* NULL instances cannot even be told about it. */
int layer_allowed(const Instance *c, const CallRule *rule)
{
    if (!c)
        return 0;
    if (!(rule->types & (1u << c->type))) {
        layer_reject(c, "%s: only for %s; this instance was instantiated for %s", rule->function,
                     type_name(c->type == fmi2ModelExchange ? fmi2CoSimulation : fmi2ModelExchange),
                     type_name(c->type));
        return 0;
    }
    if (!(c->mode & rule->modes)) {
        layer_reject(c, "%s: illegal call sequence, not allowed in state '%s'", rule->function,
                     layer_mode_name(c->mode));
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

const char *layer_var_name(fmi2ValueReference vr)
{
    if (model_info.names && vr < (fmi2ValueReference)N_VARIABLES && model_info.names[vr])
        return model_info.names[vr];
    return "?";
}

VarKind layer_var_kind(const Instance *c, fmi2ValueReference vr, int *index)
{
    long k = (long)vr;
    if (k < c->nx) {
        *index = (int)k;
        return VAR_STATE;
    }
    k -= c->nx;
    if (k < c->nx) {
        *index = (int)k;
        return VAR_DERIVATIVE;
    }
    k -= c->nx;
    if (k < c->nu) {
        *index = (int)k;
        return VAR_INPUT;
    }
    k -= c->nu;
    if (k < c->ny) {
        *index = (int)k;
        return VAR_OUTPUT;
    }
    k -= c->ny;
    if (k < c->np) {
        *index = (int)k;
        return VAR_PARAMETER;
    }
    *index = -1;
    return VAR_UNKNOWN;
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
