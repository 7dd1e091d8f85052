/* Instantiation, logging control and the modes common to Model Exchange and Co-Simulation:
 * the call-sequence state machine up to and after initialization. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dopri5.h"
#include "fmi2_instance.h"

static void set_defaults(Instance *c)
{
    int i;
    for (i = 0; i < c->nx; i++)
        c->x[i] = 0.0;
    for (i = 0; i < c->nu; i++) {
        c->u[i] = c->u_ref[i] = c->u_start[i];
        c->udot[i] = c->t_ref[i] = 0.0;
    }
    for (i = 0; i < c->np; i++)
        c->p[i] = c->p_start[i];
    for (i = 0; i < model_info.n_bound; i++)
        c->p_set[i] = c->p_set_start[i];
    c->bound_valid = 0; /* unchosen bound parameters follow their bindings of the start values */
    c->mode = MODE_INSTANTIATED;
    c->time = 0.0;
    c->tolerance = DEFAULT_TOLERANCE;
    c->h = 0.0;
    c->stop_defined = fmi2False;
    c->stop_time = 0.0;
    c->x0_valid = 0;
    layer_invalidate(c);
}

static void log_instantiate_error(const fmi2CallbackFunctions *functions, fmi2String name,
                                  const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    layer_vlog(functions->logger, functions->componentEnvironment, name ? name : "?",
               fmi2Error, LOG_ERROR, fmt, ap);
    va_end(ap);
}

/* Start values and bound parameters as written to modelDescription.xml (+ 1: C has no empty
 * arrays). */
static const double xml_u_start[FMU_NU + 1] = {FMU_U_START 0.0};
static const double xml_p_start[FMU_NP + 1] = {FMU_P_START 0.0};
static const int xml_bound[FMU_N_BOUND + 1] = {FMU_BOUND 0};

static int bound_parameters_differ(const fmi2CallbackFunctions *functions, fmi2String name)
{
    int k, differ = model_info.n_bound != FMU_N_BOUND
                    || (model_info.n_bound > 0
                        && (!model_info.bound || !model_info.bound_defaults));
    for (k = 0; !differ && k < FMU_N_BOUND; k++)
        differ = model_info.bound[k] != xml_bound[k];
    if (differ)
        log_instantiate_error(functions, name,
                              "fmi2Instantiate: the model's %d bound parameters (bound, "
                              "bound_defaults) differ from the %d of modelDescription.xml",
                              model_info.n_bound, FMU_N_BOUND);
    return differ;
}

/* A start value edited in modelDescription.xml obeys the declared range like a value set. */
static int start_value_outside_range(const fmi2CallbackFunctions *functions, fmi2String name,
                                     const double *u_start, const double *p_start)
{
    char range[80];
    int i;
    for (i = 0; i < FMU_NU + FMU_NP; i++) {
        int is_input = i < FMU_NU, index = is_input ? i : i - FMU_NU;
        double start = is_input ? u_start[index] : p_start[index];
        int vr = is_input ? 2 * FMU_NX + i : 2 * FMU_NX + FMU_NY + i;
        if (layer_outside_range(is_input ? VAR_INPUT : VAR_PARAMETER, index, start, range,
                                sizeof range)) {
            log_instantiate_error(functions, name,
                                  "fmi2Instantiate: start value %.15g of '%s' in "
                                  "modelDescription.xml is outside its declared range %s",
                                  start, layer_var_name((fmi2ValueReference)vr), range);
            return 1;
        }
    }
    return 0;
}

/* The model's defaults must be the start values the XML announces: hosts rely on them. */
static int start_values_differ(const fmi2CallbackFunctions *functions, fmi2String name)
{
    int i, offset = 2 * FMU_NX;
    for (i = 0; i < FMU_NU + FMU_NP; i++) {
        int is_input = i < FMU_NU;
        double model = is_input ? model_info.u_start[i] : model_info.p_start[i - FMU_NU];
        double xml = is_input ? xml_u_start[i] : xml_p_start[i - FMU_NU];
        int vr = is_input ? offset + i : offset + FMU_NY + i;
        if (model != xml) {
            log_instantiate_error(functions, name,
                                  "fmi2Instantiate: default %.17g of '%s' in the model differs "
                                  "from its start value %.17g in modelDescription.xml",
                                  model, layer_var_name((fmi2ValueReference)vr), xml);
            return 1;
        }
    }
    return 0;
}

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    fmi2CallbackAllocateMemory allocate;
    fmi2CallbackFreeMemory release;
    Instance *c;
    size_t n_values, n_doubles;
    (void)visible;

    if (!functions)
        return NULL;
    if (!instanceName || instanceName[0] == '\0') {
        log_instantiate_error(functions, instanceName, "fmi2Instantiate: missing instanceName");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        log_instantiate_error(functions, instanceName, "fmi2Instantiate: unknown fmuType %d",
                              (int)fmuType);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, FMU_GUID) != 0) {
        log_instantiate_error(functions, instanceName,
                              "fmi2Instantiate: fmuGUID '%s' does not match this binary's GUID "
                              "'%s' (modelDescription.xml and binary from different builds?)",
                              fmuGUID ? fmuGUID : "(null)", FMU_GUID);
        return NULL;
    }
    if (!model_info.guid || strcmp(model_info.guid, FMU_GUID) != 0) {
        log_instantiate_error(functions, instanceName,
                              "fmi2Instantiate: the model's guid '%s' differs from the guid '%s' "
                              "in modelDescription.xml (FmuSpec.guid must be model_info.guid)",
                              model_info.guid ? model_info.guid : "(null)", FMU_GUID);
        return NULL;
    }
    if (model_info.nx != FMU_NX || model_info.nu != FMU_NU || model_info.ny != FMU_NY
        || model_info.np != FMU_NP) {
        log_instantiate_error(functions, instanceName,
                              "fmi2Instantiate: model sizes (nx=%d nu=%d ny=%d np=%d) differ from "
                              "modelDescription.xml (nx=%d nu=%d ny=%d np=%d)",
                              model_info.nx, model_info.nu, model_info.ny, model_info.np, FMU_NX,
                              FMU_NU, FMU_NY, FMU_NP);
        return NULL;
    }
    if (start_values_differ(functions, instanceName)
        || bound_parameters_differ(functions, instanceName))
        return NULL;

    /* The standard asks for the environment's memory functions; fall back to the C library
     * only if it provides neither. */
    if (functions->allocateMemory && functions->freeMemory) {
        allocate = functions->allocateMemory;
        release = functions->freeMemory;
    } else if (!functions->allocateMemory && !functions->freeMemory) {
        allocate = calloc;
        release = free;
    } else {
        log_instantiate_error(functions, instanceName,
                              "fmi2Instantiate: allocateMemory and freeMemory must be given "
                              "together");
        return NULL;
    }

    c = allocate(1, sizeof *c);
    if (!c) {
        log_instantiate_error(functions, instanceName, "fmi2Instantiate: out of memory");
        return NULL;
    }
    c->logger = functions->logger;
    c->env = functions->componentEnvironment;
    c->allocate_memory = allocate;
    c->free_memory = release;
    c->type = fmuType;
    c->log_mask = loggingOn ? LOG_ALL : 0;
    c->nx = FMU_NX;
    c->nu = FMU_NU;
    c->ny = FMU_NY;
    c->np = FMU_NP;

    n_values = (size_t)(c->nx + 4 * c->nu + c->np + FMU_N_BOUND);
    n_doubles = n_values + (size_t)c->nx + (size_t)c->ny
                + (size_t)(c->nx + c->ny) * (size_t)(c->nx + c->nu) + (size_t)c->nu
                + FMU_N_BOUND + DP5_WORK_SIZE(c->nx) + (size_t)(c->nu + c->np) + FMU_N_BOUND;
    c->name = allocate(strlen(instanceName) + 1, 1);
    c->values = allocate(n_doubles + 1, sizeof(double)); /* + 1: never a zero-size request */
    if (!c->name || !c->values) {
        log_instantiate_error(functions, instanceName, "fmi2Instantiate: out of memory");
        release(c->name);
        release(c->values);
        release(c);
        return NULL;
    }
    strcpy(c->name, instanceName);
    c->x = c->values;
    c->u = c->x + c->nx;
    c->p = c->u + c->nu;
    c->udot = c->p + c->np;
    c->u_ref = c->udot + c->nu;
    c->t_ref = c->u_ref + c->nu;
    c->p_set = c->t_ref + c->nu;
    c->n_values = n_values;
    c->xdot = c->values + n_values;
    c->y = c->xdot + c->nx;
    c->jac = c->y + c->ny;
    c->u_t = c->jac + (size_t)(c->nx + c->ny) * (size_t)(c->nx + c->nu);
    c->p_bound = c->u_t + c->nu;
    c->work = c->p_bound + FMU_N_BOUND;
    c->u_start = c->work + DP5_WORK_SIZE(c->nx);
    c->p_start = c->u_start + c->nu;
    c->p_set_start = c->p_start + c->np;
    memcpy(c->u_start, model_info.u_start, (size_t)c->nu * sizeof(double));
    memcpy(c->p_start, model_info.p_start, (size_t)c->np * sizeof(double));
    if (layer_read_start_values(functions, instanceName, fmuResourceLocation, allocate, release,
                                c->u_start, c->p_start)
        || start_value_outside_range(functions, instanceName, c->u_start, c->p_start)
        || layer_bound_start_set(c, c->p_start, c->p_set_start)) {
        release(c->values);
        release(c->name);
        release(c);
        return NULL;
    }
    set_defaults(c);
    layer_log(c, fmi2OK, LOG_CALL, "fmi2Instantiate: %s instance of %s",
              fmuType == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation",
              FMU_MODEL_IDENTIFIER);
    return c;
}

void fmi2FreeInstance(fmi2Component comp)
{
    Instance *c = comp;
    if (!c)
        return;
    c->free_memory(c->values);
    c->free_memory(c->name);
    c->free_memory(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *c = comp;
    unsigned mask = 0;
    size_t i;
    if (!ALLOWED(c, fmi2SetDebugLogging))
        return fmi2Error;
    if (nCategories == 0) {
        c->log_mask = loggingOn ? LOG_ALL : 0;
        return fmi2OK;
    }
    if (layer_null_arg(c, "fmi2SetDebugLogging", "categories", categories))
        return fmi2Error;
    for (i = 0; i < nCategories; i++) {
        unsigned k, found = 0;
        for (k = 0; k < N_LOG_CATEGORIES; k++)
            if (categories[i] && strcmp(categories[i], layer_log_category_names[k]) == 0)
                found = 1u << k;
        if (!found)
            return layer_reject(c,
                                "fmi2SetDebugLogging: unknown log category '%s' (see "
                                "<LogCategories> in modelDescription.xml)",
                                categories[i] ? categories[i] : "(null)");
        mask |= found;
    }
    c->log_mask = loggingOn ? c->log_mask | mask : c->log_mask & ~mask;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2SetupExperiment))
        return fmi2Error;
    if (toleranceDefined && !(isfinite(tolerance) && tolerance > 0))
        return layer_reject(c, "fmi2SetupExperiment: tolerance must be finite and > 0, got %g",
                            tolerance);
    if (!isfinite(startTime))
        return layer_reject(c, "fmi2SetupExperiment: startTime must be finite, got %g", startTime);
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime))
        return layer_reject(c,
                            "fmi2SetupExperiment: stopTime must be finite and >= startTime %g, "
                            "got %g",
                            startTime, stopTime);
    c->tolerance = toleranceDefined ? tolerance : DEFAULT_TOLERANCE;
    c->time = startTime;
    layer_anchor_inputs(c, startTime); /* inputs set so far hold from the start time on */
    c->stop_defined = stopTimeDefined ? fmi2True : fmi2False;
    c->stop_time = stopTimeDefined ? stopTime : 0.0;
    layer_invalidate(c);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2EnterInitializationMode))
        return fmi2Error;
    c->mode = MODE_INIT;
    c->x0_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2ExitInitializationMode))
        return fmi2Error;
    c->x0_valid = 0; /* states always start from model_init of the final parameters */
    if (layer_ensure_x0(c) != fmi2OK)
        return fmi2Error;
    c->h = 0.0;
    c->mode = c->type == fmi2ModelExchange ? MODE_EVENT : MODE_STEP_COMPLETE;
    layer_log(c, fmi2OK, LOG_CALL, "fmi2ExitInitializationMode: t = %.17g", c->time);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2Terminate))
        return fmi2Error;
    c->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2Reset))
        return fmi2Error;
    set_defaults(c);
    return fmi2OK;
}

