/* Instances: the checks at instantiation that the model, fmu_config.h and modelDescription.xml
 * agree, allocation, defaults, and the modes common to both interfaces and both versions. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dopri5.h"
#include "layer.h"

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
    c->stop_defined = 0;
    c->stop_time = 0.0;
    c->x0_valid = 0;
    memset(c->run, 0, RUN_SIZE(c->nx) * sizeof(double)); /* the next step lands */
    c->quiet = 0;
    layer_invalidate(c);
}

/* Start values and bound parameters as written to modelDescription.xml (+ 1: C has no empty
 * arrays). */
static const double xml_u_start[FMU_NU + 1] = {FMU_U_START 0.0};
static const double xml_p_start[FMU_NP + 1] = {FMU_P_START 0.0};
static const int xml_bound[FMU_N_BOUND + 1] = {FMU_BOUND 0};

static int bound_parameters_differ(const Instantiation *how)
{
    int k, differ = model_info.n_bound != FMU_N_BOUND
                    || (model_info.n_bound > 0
                        && (!model_info.bound || !model_info.bound_defaults));
    for (k = 0; !differ && k < FMU_N_BOUND; k++)
        differ = model_info.bound[k] != xml_bound[k];
    if (differ)
        layer_log_error(how->log,
                          "%s: the model's %d bound parameters (bound, bound_defaults) differ from "
                          "the %d of modelDescription.xml",
                          how->function, model_info.n_bound, FMU_N_BOUND);
    return differ;
}

static ScalarRef start_ref(int i)
{
    return (ScalarRef)(i < FMU_NU ? 2 * FMU_NX + i : 2 * FMU_NX + FMU_NY + i);
}

/* The model's defaults must be the start values the XML announces: hosts rely on them. */
static int start_values_differ(const Instantiation *how)
{
    int i;
    for (i = 0; i < FMU_NU + FMU_NP; i++) {
        int is_input = i < FMU_NU;
        double model = is_input ? model_info.u_start[i] : model_info.p_start[i - FMU_NU];
        double xml = is_input ? xml_u_start[i] : xml_p_start[i - FMU_NU];
        if (model != xml) {
            layer_log_error(how->log,
                              "%s: default %.17g of '%s' in the model differs from its start "
                              "value %.17g in modelDescription.xml",
                              how->function, model, layer_var_name(start_ref(i)), xml);
            return 1;
        }
    }
    return 0;
}

/* A start value edited in modelDescription.xml obeys the declared range like a value set. */
static int start_value_outside_range(const Instantiation *how, const double *u_start,
                                     const double *p_start)
{
    char range[80];
    int i;
    for (i = 0; i < FMU_NU + FMU_NP; i++) {
        int is_input = i < FMU_NU, index = is_input ? i : i - FMU_NU;
        double start = is_input ? u_start[index] : p_start[index];
        if (layer_outside_range(is_input ? VAR_INPUT : VAR_PARAMETER, index, start, range,
                                sizeof range)) {
            layer_log_error(how->log,
                              "%s: start value %.15g of '%s' in modelDescription.xml is outside "
                              "its declared range %s",
                              how->function, start, layer_var_name(start_ref(i)), range);
            return 1;
        }
    }
    return 0;
}

static int model_differs(const Instantiation *how)
{
    if (!how->token || strcmp(how->token, FMU_GUID) != 0) {
        layer_log_error(how->log,
                          "%s: %s '%s' does not match this binary's '%s' (modelDescription.xml "
                          "and binary from different builds?)",
                          how->function, how->fmi_version == 3 ? "instantiationToken" : "fmuGUID",
                          how->token ? how->token : "(null)", FMU_GUID);
        return 1;
    }
    if (!model_info.guid || strcmp(model_info.guid, FMU_GUID) != 0) {
        layer_log_error(how->log,
                          "%s: the model's guid '%s' differs from the guid '%s' in "
                          "modelDescription.xml (FmuSpec.guid must be model_info.guid)",
                          how->function, model_info.guid ? model_info.guid : "(null)", FMU_GUID);
        return 1;
    }
    if (model_info.nx != FMU_NX || model_info.nu != FMU_NU || model_info.ny != FMU_NY
        || model_info.np != FMU_NP) {
        layer_log_error(how->log,
                          "%s: model sizes (nx=%d nu=%d ny=%d np=%d) differ from "
                          "modelDescription.xml (nx=%d nu=%d ny=%d np=%d)",
                          how->function, model_info.nx, model_info.nu, model_info.ny,
                          model_info.np, FMU_NX, FMU_NU, FMU_NY, FMU_NP);
        return 1;
    }
    return start_values_differ(how) || bound_parameters_differ(how);
}

Instance *layer_instantiate(const Instantiation *how)
{
    Instance *c;
    size_t n_values, n_doubles;
    const char *name = how->log->name;
    if (model_differs(how))
        return NULL;
    c = how->allocate(1, sizeof *c);
    if (!c) {
        layer_log_error(how->log, "%s: out of memory", how->function);
        return NULL;
    }
    c->log = *how->log;
    c->allocate_memory = how->allocate;
    c->free_memory = how->release;
    c->type = how->type;
    c->fmi_version = how->fmi_version;
    c->log_mask = how->logging_on ? LOG_ALL : 0;
    c->nx = FMU_NX;
    c->nu = FMU_NU;
    c->ny = FMU_NY;
    c->np = FMU_NP;

    n_values = (size_t)(c->nx + 4 * c->nu + c->np + FMU_N_BOUND) + RUN_SIZE(c->nx);
    n_doubles = n_values + (size_t)c->nx + (size_t)c->ny
                + (size_t)(c->nx + c->ny) * (size_t)(c->nx + c->nu) + (size_t)c->nu
                + FMU_N_BOUND + DP5_WORK_SIZE(c->nx) + (size_t)(c->nu + c->np) + FMU_N_BOUND;
    c->name = how->allocate(strlen(name) + 1, 1);
    c->values = how->allocate(n_doubles + 1, sizeof(double)); /* + 1: never a zero-size request */
    if (!c->name || !c->values) {
        layer_log_error(how->log, "%s: out of memory", how->function);
        how->release(c->name);
        how->release(c->values);
        how->release(c);
        return NULL;
    }
    strcpy(c->name, name);
    c->log.name = c->name;
    c->x = c->values;
    c->u = c->x + c->nx;
    c->p = c->u + c->nu;
    c->udot = c->p + c->np;
    c->u_ref = c->udot + c->nu;
    c->t_ref = c->u_ref + c->nu;
    c->p_set = c->t_ref + c->nu;
    c->run = c->p_set + FMU_N_BOUND;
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
    if (layer_read_start_values(how, c->u_start, c->p_start)
        || start_value_outside_range(how, c->u_start, c->p_start)
        || layer_bound_start_set(c, how->function, c->p_start, c->p_set_start)) {
        layer_free(c);
        return NULL;
    }
    set_defaults(c);
    layer_log(c, LAYER_OK, LOG_CALL, "%s: %s instance of %s", how->function,
              how->type == INTERFACE_ME ? "Model Exchange" : "Co-Simulation",
              FMU_MODEL_IDENTIFIER);
    return c;
}

void layer_free(Instance *c)
{
    Release release;
    if (!c)
        return;
    release = c->free_memory;
    release(c->values);
    release(c->name);
    release(c);
}

void layer_reset(Instance *c)
{
    set_defaults(c);
}

Status layer_setup(Instance *c, const char *function, int tolerance_defined, double tolerance,
                   double start_time, int stop_time_defined, double stop_time)
{
    if (tolerance_defined && !(isfinite(tolerance) && tolerance > 0))
        return layer_reject(c, "%s: tolerance must be finite and > 0, got %g", function,
                            tolerance);
    if (!isfinite(start_time))
        return layer_reject(c, "%s: startTime must be finite, got %g", function, start_time);
    if (stop_time_defined && !(isfinite(stop_time) && stop_time >= start_time))
        return layer_reject(c, "%s: stopTime must be finite and >= startTime %g, got %g",
                            function, start_time, stop_time);
    c->tolerance = tolerance_defined ? tolerance : DEFAULT_TOLERANCE;
    c->time = start_time;
    layer_anchor_inputs(c, start_time); /* inputs set so far hold from the start time on */
    c->stop_defined = stop_time_defined ? 1 : 0;
    c->stop_time = stop_time_defined ? stop_time : 0.0;
    layer_invalidate(c);
    return LAYER_OK;
}

Status layer_exit_initialization(Instance *c, const char *function)
{
    c->x0_valid = 0; /* states always start from model_init of the final parameters */
    if (layer_ensure_x0(c) != LAYER_OK)
        return LAYER_ERROR;
    c->h = 0.0;
    /* the run starts here: its first step lands; what was set before are its start values */
    c->run[RUN_CARRY] = 0.0;
    c->mode = c->type == INTERFACE_ME ? MODE_EVENT : MODE_STEP_COMPLETE;
    layer_log(c, LAYER_OK, LOG_CALL, "%s: t = %.17g", function, c->time);
    return LAYER_OK;
}
