/* Contract between a generated model (model.c) and the generic FMI layer (layer_*.c with its
 * FMI 2.0 and FMI 3.0 front ends fmi2_*.c, fmi3_*.c; see layer.h).
 *
 * The FMI layer knows nothing about any particular model: everything model specific is
 * behind this header. A model is an explicit ODE with outputs,
 *     der(x) = f(t, x, u, p),   y = g(t, x, u, p),   x(t0) = x0(p),
 * all variables real (fmi2Real, fmi3Float64). Value references (FMI 2.0; FMI 3.0 groups them
 * into arrays, see fmi3_layer.h) follow one fixed layout:
 *     [0, NX)                      states x
 *     [NX, 2 NX)                   derivatives der(x)  (derivative of state vr - NX)
 *     [2 NX, 2 NX + NU)            inputs u
 *     [2 NX + NU, 2 NX + NU + NY)  outputs y
 *     [2 NX + NU + NY, ... + NP)   parameters p (causality parameter, variability fixed)
 * The generator writes modelDescription.xml with exactly this layout, ScalarVariable
 * number k (1-based) having value reference k - 1.
 * (The XML itself is written by reacharm.compiler.fmu_package from the generator's FmuSpec. The
 * packager also generates "fmu_config.h" with what it wrote there - FMU_GUID, FMU_NX/NU/NY/NP,
 * the start values, the bound parameters - and the layer refuses to instantiate a model_info
 * that differs.)
 *
 * Bound parameters are parameters whose default is computed from other parameters (a
 * Modelica binding such as l0 = f(theta0)). They stay settable like any parameter. Until the
 * host sets one (after instantiation or fmi2Reset), the layer recomputes it from the current
 * parameters before it evaluates anything that uses p and before the host reads it; once set,
 * the host's value wins. Their start values are the defaults computed from the start values.
 *
 * The functions are shared by all instances of the FMU: they must not keep state between
 * calls. They are evaluated at integrator trial points too; a non-finite result is treated
 * like a failure (fmi2Error naming the variable).
 */
#ifndef REACHARM_MODEL_INTERFACE_H
#define REACHARM_MODEL_INTERFACE_H

#include <stddef.h> /* NULL */

typedef struct {
    const char *model_identifier;   /* also the shared library's file name */
    const char *guid;               /* must equal modelDescription.xml's guid: pass it as
                                       FmuSpec.guid, or leave that empty and use FMU_GUID
                                       from "fmu_config.h" */
    int nx, nu, ny, np;
    const double *u_start;          /* NU start values of the inputs */
    const double *p_start;          /* NP default parameter values */
    const char *const *names;       /* 2 NX + NU + NY + NP names, indexed by value reference */
    int n_bound;                    /* number of bound parameters (see above), 0 if none */
    const int *bound;               /* their n_bound indices into p (0-based), ascending */
    /* Their defaults from the current parameters: values[k] for p[bound[k]]. p holds all NP
     * values, bound ones included, so a binding may use another bound parameter (acyclic).
     * Returns 0 on success, like the functions below. NULL when n_bound is 0. */
    int (*bound_defaults)(const double *p, double *values);
} ModelInfo;

extern const ModelInfo model_info;

/* All functions return 0 on success, non-zero when the evaluation failed.
 * Arrays are contiguous doubles of the sizes in model_info. */

/* Initial state from the parameters. */
int model_init(const double *p, double *x0);

/* State derivatives f(t, x, u, p), NX values. */
int model_rhs(double t, const double *x, const double *u, const double *p, double *xdot);

/* Outputs g(t, x, u, p), NY values. */
int model_outputs(double t, const double *x, const double *u, const double *p, double *y);

/* Dense Jacobian of [xdot; y] (NX + NY rows) with respect to [x; u] (NX + NU columns),
 * stored column-major: jac[col * (NX + NY) + row]. It has no column for t: the output
 * derivatives of Co-Simulation, dy/dt = dy/dx xdot + dy/du udot, take f and g to depend on t
 * only through x and u (true of every generated model). */
int model_jacobian(double t, const double *x, const double *u, const double *p, double *jac);

#endif
