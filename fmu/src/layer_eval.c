/* Model evaluation with checks: every call of a model_interface.h function goes through here,
 * so that a failure or a non-finite result names the function, the variable and the time. */
#include <math.h>

#include "layer.h"

/* ------------------------------------------------------------------------------------ */
/* parameters                                                                             */

static int bound_slot(int j)
{
    int k;
    for (k = 0; k < model_info.n_bound; k++)
        if (model_info.bound[k] == j)
            return k;
    return -1;
}

void layer_set_parameter(Instance *c, int j, double value)
{
    int k = bound_slot(j);
    layer_land_next_step(c); /* the host has set something: the next step starts from here */
    if (k >= 0)
        c->p_set[k] = 1.0; /* even if the value equals the default: the host has chosen it */
    if (layer_assign(&c->p[j], value)) {
        layer_invalidate(c);
        c->x0_valid = 0;
        c->bound_valid = 0; /* a binding may use it */
    }
}

static ScalarRef bound_vr(const Instance *c, int k)
{
    return (ScalarRef)(2 * c->nx + c->nu + c->ny + model_info.bound[k]);
}

Status layer_ensure_parameters(Instance *c)
{
    int n = model_info.n_bound, pass, k, changed = 0, moved = 1;
    char range[80];
    if (c->bound_valid || n == 0)
        return LAYER_OK;
    /* A binding may use another bound parameter: repeat until nothing moves. An acyclic
     * chain of n bindings settles within n + 1 passes. */
    for (pass = 0; pass <= n && moved; pass++) {
        moved = 0;
        if (model_info.bound_defaults(c->p, c->p_bound) != 0)
            return layer_fail(c, "bound_defaults failed for the current parameters");
        for (k = 0; k < n; k++) {
            if (c->p_set[k] != 0.0)
                continue;
            if (!isfinite(c->p_bound[k]))
                return layer_fail(c, "bound_defaults returned %g for parameter '%s'",
                                  c->p_bound[k], layer_var_name(bound_vr(c, k)));
            moved |= layer_assign(&c->p[model_info.bound[k]], c->p_bound[k]);
        }
        changed |= moved;
    }
    if (moved)
        return layer_fail(c, "bound parameters do not settle after %d passes (cyclic bindings?)",
                          n + 1);
    for (k = 0; k < n; k++) {
        int j = model_info.bound[k];
        if (c->p_set[k] == 0.0
            && layer_outside_range(VAR_PARAMETER, j, c->p[j], range, sizeof range))
            return layer_fail(c, "the binding of parameter '%s' gives %.15g, outside its "
                              "declared range %s; set it or the parameters it is computed from",
                              layer_var_name(bound_vr(c, k)), c->p[j], range);
    }
    if (changed) {
        layer_invalidate(c);
        c->x0_valid = 0;
    }
    c->bound_valid = 1;
    return LAYER_OK;
}

/* ------------------------------------------------------------------------------------ */
/* model functions                                                                        */

Status layer_ensure_x0(Instance *c)
{
    int i;
    if (layer_ensure_parameters(c) != LAYER_OK)
        return LAYER_ERROR;
    if (c->mode != MODE_INIT || c->x0_valid)
        return LAYER_OK;
    if (model_init(c->p, c->x) != 0)
        return layer_fail(c, "model_init failed for the current parameters");
    for (i = 0; i < c->nx; i++)
        if (!isfinite(c->x[i]))
            return layer_fail(c, "model_init returned %g for state '%s'", c->x[i],
                              layer_var_name((ScalarRef)i));
    c->x0_valid = 1;
    layer_invalidate(c);
    return LAYER_OK;
}

static int any_ramp(const Instance *c)
{
    int i;
    for (i = 0; i < c->nu; i++)
        if (c->udot[i] != 0.0)
            return 1;
    return 0;
}

static double input_at(const Instance *c, int i, double t)
{
    return c->udot[i] == 0.0 ? c->u_ref[i] : c->u_ref[i] + c->udot[i] * (t - c->t_ref[i]);
}

/* Inputs at time t; c->u itself unless some input ramps (the zero-order hold stays exact). */
static const double *inputs_at(Instance *c, double t)
{
    int i;
    if (!any_ramp(c))
        return c->u;
    for (i = 0; i < c->nu; i++)
        c->u_t[i] = input_at(c, i, t);
    return c->u_t;
}

static int rhs_at(Instance *c, double t, const double *x, const double *u, double *xdot)
{
    int i;
    if (model_rhs(t, x, u, c->p, xdot) != 0) {
        if (!c->quiet)
            layer_reject(c, "model_rhs failed at t = %.17g", t);
        return 1;
    }
    for (i = 0; i < c->nx; i++)
        if (!isfinite(xdot[i])) {
            if (!c->quiet)
                layer_reject(c, "model_rhs returned %g for '%s' at t = %.17g", xdot[i],
                             layer_var_name((ScalarRef)(c->nx + i)), t);
            return 1;
        }
    return 0;
}

int layer_checked_rhs(void *ctx, double t, const double *x, double *xdot)
{
    Instance *c = ctx;
    return rhs_at(c, t, x, inputs_at(c, t), xdot);
}

Status layer_ensure_rhs(Instance *c)
{
    if (layer_ensure_x0(c) != LAYER_OK)
        return LAYER_ERROR;
    if (c->xdot_valid)
        return LAYER_OK;
    if (rhs_at(c, c->time, c->x, c->u, c->xdot) != 0) {
        c->mode = MODE_ERROR;
        return LAYER_ERROR;
    }
    c->xdot_valid = 1;
    return LAYER_OK;
}

Status layer_ensure_outputs(Instance *c)
{
    int i;
    if (layer_ensure_x0(c) != LAYER_OK)
        return LAYER_ERROR;
    if (c->y_valid)
        return LAYER_OK;
    if (model_outputs(c->time, c->x, c->u, c->p, c->y) != 0)
        return layer_fail(c, "model_outputs failed at t = %.17g", c->time);
    for (i = 0; i < c->ny; i++)
        if (!isfinite(c->y[i]))
            return layer_fail(c, "model_outputs returned %g for '%s' at t = %.17g", c->y[i],
                              layer_var_name((ScalarRef)(2 * c->nx + c->nu + i)),
                              c->time);
    c->y_valid = 1;
    return LAYER_OK;
}

Status layer_ensure_jacobian(Instance *c)
{
    int rows = c->nx + c->ny, cols = c->nx + c->nu, r, k;
    if (layer_ensure_x0(c) != LAYER_OK)
        return LAYER_ERROR;
    if (c->jac_valid)
        return LAYER_OK;
    if (model_jacobian(c->time, c->x, c->u, c->p, c->jac) != 0)
        return layer_fail(c, "model_jacobian failed at t = %.17g", c->time);
    for (k = 0; k < cols; k++)
        for (r = 0; r < rows; r++) {
            double v = c->jac[(size_t)k * rows + r];
            if (!isfinite(v)) {
                int row_vr = r < c->nx ? c->nx + r : c->nx + c->nu + r;
                int col_vr = k < c->nx ? k : c->nx + k;
                return layer_fail(c, "model_jacobian returned %g for d(%s)/d(%s) at t = %.17g",
                                  v, layer_var_name((ScalarRef)row_vr),
                                  layer_var_name((ScalarRef)col_vr), c->time);
            }
        }
    c->jac_valid = 1;
    return LAYER_OK;
}

double layer_partial(const Instance *c, VarKind unknown, int unknown_index, VarKind known,
                     int known_index)
{
    int rows = c->nx + c->ny, row, col;
    if (unknown == VAR_STATE)
        return known == VAR_STATE && known_index == unknown_index ? 1.0 : 0.0;
    if ((unknown != VAR_DERIVATIVE && unknown != VAR_OUTPUT)
        || (known != VAR_STATE && known != VAR_INPUT))
        return 0.0;
    row = unknown == VAR_DERIVATIVE ? unknown_index : c->nx + unknown_index;
    col = known == VAR_INPUT ? c->nx + known_index : known_index;
    return c->jac[(size_t)col * rows + row];
}

/* ------------------------------------------------------------------------------------ */
/* inputs                                                                                 */

/* A value set now is the value at the start of the next communication step; the slope set
 * before (if any) goes on from here. */
void layer_set_input(Instance *c, int i, double value)
{
    layer_land_next_step(c); /* even an unchanged value: the host is driving the inputs */
    if (layer_assign(&c->u[i], value))
        layer_invalidate(c);
    c->u_ref[i] = value;
    c->t_ref[i] = c->time;
}

/* Keeps u(t) continuous: the new slope starts from the value the input has now. */
void layer_set_input_derivative(Instance *c, int i, double derivative)
{
    layer_land_next_step(c);
    c->u_ref[i] = c->u[i];
    c->t_ref[i] = c->time;
    c->udot[i] = derivative;
}

void layer_anchor_inputs(Instance *c, double t)
{
    int i;
    for (i = 0; i < c->nu; i++) {
        c->u_ref[i] = c->u[i];
        c->t_ref[i] = t;
    }
}

/* Same formula as the integrator's evaluations, so the FSAL derivative cache stays exact. */
void layer_advance_inputs(Instance *c)
{
    int i;
    for (i = 0; i < c->nu; i++)
        if (layer_assign(&c->u[i], input_at(c, i, c->time)))
            c->y_valid = c->jac_valid = 0;
}
