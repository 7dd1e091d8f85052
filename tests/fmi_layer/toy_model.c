/* Toy model for the FMI layer tests: a damped oscillator of unit mass,
 *     der(x) = v,   der(v) = F - d v - k x,   pos = x,   acc = der(v),
 *     x(0) = x0,   v(0) = 0,
 * with states (x, v), input F, outputs (pos, acc), parameters (k, d, x0).
 * Deliberate failure modes for the error-path tests: model_init fails for k <= 0, and
 * x0 = 1e308 overflows der(v) to -inf. */
#include "fmu_config.h"
#include "model_interface.h"

enum { K, D, X0 };

static const double u_start[] = {0.5};
static const double p_start[] = {4.0, 0.4, 1.0};
static const char *const names[] = {"x",   "v",   "der(x)", "der(v)", "F",
                                     "pos", "acc", "k",      "d",      "x0"};

const ModelInfo model_info = {"Oscillator", FMU_GUID, 2, 1, 2, 3, u_start, p_start, names,
                              0, NULL, NULL}; /* no bound parameters */

int model_init(const double *p, double *x0)
{
    if (!(p[K] > 0))
        return 1;
    x0[0] = p[X0];
    x0[1] = 0.0;
    return 0;
}

int model_rhs(double t, const double *x, const double *u, const double *p, double *xdot)
{
    (void)t;
    xdot[0] = x[1];
    xdot[1] = u[0] - p[D] * x[1] - p[K] * x[0];
    return 0;
}

int model_outputs(double t, const double *x, const double *u, const double *p, double *y)
{
    (void)t;
    y[0] = x[0];
    y[1] = u[0] - p[D] * x[1] - p[K] * x[0];
    return 0;
}

/* Rows (der(x), der(v), pos, acc), columns (x, v, F), column-major. */
int model_jacobian(double t, const double *x, const double *u, const double *p, double *jac)
{
    const double columns[3][4] = {
        {0.0, -p[K], 1.0, -p[K]},
        {1.0, -p[D], 0.0, -p[D]},
        {0.0, 1.0, 0.0, 1.0},
    };
    int r, c;
    (void)t;
    (void)x;
    (void)u;
    for (c = 0; c < 3; c++)
        for (r = 0; r < 4; r++)
            jac[c * 4 + r] = columns[c][r];
    return 0;
}
