/* Dormand-Prince 5(4) with standard step-size control (Hairer, Norsett, Wanner,
 * "Solving Ordinary Differential Equations I", section II.4 and II.5), and its continuous
 * extension for dense output (section II.6). */
#include "dopri5.h"

#include <float.h>
#include <math.h>
#include <string.h>

/* Step-size controller: new h = h * clamp(SAFETY * err^(-1/5), FAC_MIN, FAC_MAX). */
#define SAFETY 0.9
#define FAC_MIN 0.2
#define FAC_MAX 5.0

/* Butcher tableau; the 5th-order weights equal the last row (FSAL). */
static const double C2 = 1.0 / 5, C3 = 3.0 / 10, C4 = 4.0 / 5, C5 = 8.0 / 9;
static const double A21 = 1.0 / 5;
static const double A31 = 3.0 / 40, A32 = 9.0 / 40;
static const double A41 = 44.0 / 45, A42 = -56.0 / 15, A43 = 32.0 / 9;
static const double A51 = 19372.0 / 6561, A52 = -25360.0 / 2187, A53 = 64448.0 / 6561,
                    A54 = -212.0 / 729;
static const double A61 = 9017.0 / 3168, A62 = -355.0 / 33, A63 = 46732.0 / 5247,
                    A64 = 49.0 / 176, A65 = -5103.0 / 18656;
static const double A71 = 35.0 / 384, A73 = 500.0 / 1113, A74 = 125.0 / 192,
                    A75 = -2187.0 / 6784, A76 = 11.0 / 84;
/* Differences between the 5th- and the embedded 4th-order weights. */
static const double E1 = 71.0 / 57600, E3 = -71.0 / 16695, E4 = 71.0 / 1920,
                    E5 = -17253.0 / 339200, E6 = 22.0 / 525, E7 = -1.0 / 40;
/* The 4th-order continuous extension (Hairer et al., II.6, and their code DOPRI5): the
 * coefficients of its last term. */
static const double D1 = -12715105075.0 / 11282082432, D3 = 87487479700.0 / 32700410799,
                    D4 = -10690763975.0 / 1880347072, D5 = 701980252875.0 / 199316789632,
                    D6 = -1453857185.0 / 822651844, D7 = 69997945.0 / 29380423;

static double scale(double rtol, double atol, double a, double b)
{
    return atol + rtol * fmax(fabs(a), fabs(b));
}

/* Starting step from the local behaviour of f (Hairer et al., II.4, "starting step size"),
 * needing one extra evaluation; x1 and f1 are scratch. */
static Dp5Status initial_step(Dp5Rhs rhs, void *ctx, int n, double rtol, double atol, double t,
                              const double *x, const double *f0, double hmax, double *x1,
                              double *f1, Dp5Stats *stats, double *h_out)
{
    double d0 = 0, d1 = 0, d2 = 0, h0, h1;
    int i;
    for (i = 0; i < n; i++) {
        double sk = scale(rtol, atol, x[i], x[i]);
        d0 += (x[i] / sk) * (x[i] / sk);
        d1 += (f0[i] / sk) * (f0[i] / sk);
    }
    d0 = sqrt(d0 / n);
    d1 = sqrt(d1 / n);
    h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    h0 = fmin(h0, hmax);
    for (i = 0; i < n; i++)
        x1[i] = x[i] + h0 * f0[i];
    stats->evaluations++;
    if (rhs(ctx, t + h0, x1, f1) != 0)
        return DP5_RHS_FAILED;
    for (i = 0; i < n; i++) {
        double sk = scale(rtol, atol, x[i], x[i]);
        d2 += ((f1[i] - f0[i]) / sk) * ((f1[i] - f0[i]) / sk);
    }
    d2 = sqrt(d2 / n) / h0;
    d1 = fmax(d1, d2);
    h1 = d1 <= 1e-15 ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / d1, 0.2);
    *h_out = fmin(fmin(100 * h0, h1), hmax);
    return DP5_OK;
}

/* Stages 2..7 of one step of size hs from (t, x) with k[0] = f(t, x); the 5th-order
 * solution goes to xn. Returns non-zero as soon as an evaluation fails. */
static int stages(Dp5Rhs rhs, void *ctx, int n, double t, double hs, double t_new,
                  const double *x, double *const k[7], double *xs, double *xn, Dp5Stats *stats)
{
    const double *k1 = k[0], *k2 = k[1], *k3 = k[2], *k4 = k[3], *k5 = k[4], *k6 = k[5];
    int i;
    for (i = 0; i < n; i++)
        xs[i] = x[i] + hs * A21 * k1[i];
    stats->evaluations++;
    if (rhs(ctx, t + C2 * hs, xs, k[1]) != 0)
        return 1;
    for (i = 0; i < n; i++)
        xs[i] = x[i] + hs * (A31 * k1[i] + A32 * k2[i]);
    stats->evaluations++;
    if (rhs(ctx, t + C3 * hs, xs, k[2]) != 0)
        return 1;
    for (i = 0; i < n; i++)
        xs[i] = x[i] + hs * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
    stats->evaluations++;
    if (rhs(ctx, t + C4 * hs, xs, k[3]) != 0)
        return 1;
    for (i = 0; i < n; i++)
        xs[i] = x[i] + hs * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
    stats->evaluations++;
    if (rhs(ctx, t + C5 * hs, xs, k[4]) != 0)
        return 1;
    for (i = 0; i < n; i++)
        xs[i] = x[i] + hs * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
    stats->evaluations++;
    if (rhs(ctx, t + hs, xs, k[5]) != 0)
        return 1;
    for (i = 0; i < n; i++)
        xn[i] = x[i] + hs * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
    /* Evaluated at t_new itself (not t + hs) so that a restart from (t_new, xn) reproduces
     * k7 bit for bit: FSAL must not change results after fmi2SetFMUstate. */
    stats->evaluations++;
    return rhs(ctx, t_new, xn, k[6]) != 0;
}

/* One attempt: the stages of a step of size hs from (t, x) and the RMS of its scaled error
 * estimate into *err; non-zero when an evaluation failed. */
static int attempt(Dp5Rhs rhs, void *ctx, int n, double rtol, double atol, double t, double hs,
                   double t_new, const double *x, double *const k[7], double *xs, double *xn,
                   Dp5Stats *stats, double *err)
{
    double sum = 0;
    int i;
    if (stages(rhs, ctx, n, t, hs, t_new, x, k, xs, xn, stats) != 0)
        return 1;
    for (i = 0; i < n; i++) {
        double e = hs * (E1 * k[0][i] + E3 * k[2][i] + E4 * k[3][i] + E5 * k[4][i]
                         + E6 * k[5][i] + E7 * k[6][i]);
        double r = e / scale(rtol, atol, x[i], xn[i]);
        sum += r * r;
    }
    *err = sqrt(sum / n);
    return 0;
}

/* The proposal after an accepted step of size hs (proposal hp, truncated: cut short to land
 * on a point) with error err. */
static double grown(double hp, double hs, int truncated, double err, int last_rejected)
{
    double fac = err > 0 ? SAFETY * pow(err, -0.2) : FAC_MAX;
    fac = fmax(FAC_MIN, fmin(fac, last_rejected ? 1.0 : FAC_MAX));
    /* A step cut short to land on a point says nothing against the longer proposal. */
    return truncated ? fmax(hp, hs * fac) : hs * fac;
}

/* The proposal after a rejected step of size hs with error err. */
static double shrunk(double hs, double err)
{
    /* An overflowing error estimate (inf or NaN) gets the strongest reduction. */
    double fac = err < HUGE_VAL ? SAFETY * pow(err, -0.2) : FAC_MIN;
    return hs * fmax(FAC_MIN, fac);
}

Dp5Status dp5_integrate(Dp5Rhs rhs, void *ctx, int n, double rtol, double atol, long max_steps,
                        double *t, double t_end, double *x, double *f, int *f_valid,
                        double *h, double *work, Dp5Stats *stats)
{
    double *const k[7] = {f, work, work + n, work + 2 * n, work + 3 * n, work + 4 * n,
                          work + 5 * n};
    double *xs = work + 6 * n, *xn = work + 7 * n;
    double hp = *h; /* controller proposal */
    int last_rejected = 0;
    long attempts = 0;
    Dp5Status status = DP5_OK;

    if (n == 0) {
        *t = t_end;
        *f_valid = 1;
        return DP5_OK;
    }
    if (!*f_valid) {
        stats->evaluations++;
        if (rhs(ctx, *t, x, f) != 0)
            return DP5_RHS_FAILED;
        *f_valid = 1;
    }
    if (!(hp > 0)) {
        status = initial_step(rhs, ctx, n, rtol, atol, *t, x, f, t_end - *t, xs, k[1], stats, &hp);
        if (status != DP5_OK)
            return status;
    }

    while (*t < t_end) {
        double hs, t_new, err;
        int truncated;
        if (++attempts > max_steps) {
            status = DP5_TOO_MANY_STEPS;
            break;
        }
        /* Land exactly on t_end; stretch by up to 1 % rather than leave a sliver step. */
        truncated = *t + 1.01 * hp >= t_end;
        t_new = truncated ? t_end : *t + hp;
        hs = truncated ? t_end - *t : hp;
        if (hs <= 16 * DBL_EPSILON * fmax(fabs(*t), fabs(t_end)) || *t + hs == *t) {
            status = DP5_STEP_TOO_SMALL;
            break;
        }
        if (attempt(rhs, ctx, n, rtol, atol, *t, hs, t_new, x, k, xs, xn, stats, &err) != 0) {
            status = DP5_RHS_FAILED;
            break;
        }
        if (err <= 1.0) {
            *t = t_new;
            memcpy(x, xn, (size_t)n * sizeof(double));
            memcpy(f, k[6], (size_t)n * sizeof(double));
            stats->accepted++;
            hp = grown(hp, hs, truncated, err, last_rejected);
            last_rejected = 0;
        } else {
            stats->rejected++;
            hp = shrunk(hs, err);
            last_rejected = 1;
        }
    }
    *h = hp;
    return status;
}

/* The continuous extension of the step of size hs from x to xn with stages k (Hairer et al.,
 * II.6, as their DOPRI5 stores it): x(t + s hs) = c0 + s (c1 + (1 - s) (c2 + s (c3 + (1 - s)
 * c4))), which meets x and xn with the slopes k[0] and k[6]. */
static void store_extension(int n, double hs, const double *x, const double *xn,
                            double *const k[7], double *cont)
{
    int i;
    for (i = 0; i < n; i++) {
        double dx = xn[i] - x[i], bspl = hs * k[0][i] - dx;
        cont[i] = x[i];
        cont[n + i] = dx;
        cont[2 * n + i] = bspl;
        cont[3 * n + i] = dx - hs * k[6][i] - bspl;
        cont[4 * n + i] = hs * (D1 * k[0][i] + D3 * k[2][i] + D4 * k[3][i] + D5 * k[4][i]
                                + D6 * k[5][i] + D7 * k[6][i]);
    }
}

Dp5Status dp5_continue(Dp5Rhs rhs, void *ctx, int n, double rtol, double atol, long max_steps,
                       Dp5Run *run, double t_out, double t_max, double *x_out, double *h,
                       double *work, Dp5Stats *stats)
{
    double *const k[7] = {run->f, work, work + n, work + 2 * n, work + 3 * n, work + 4 * n,
                          work + 5 * n};
    double *xs = work + 6 * n, *xn = work + 7 * n, *c = run->cont;
    double hp = *h;
    int last_rejected = 0, i;
    long attempts = 0;
    Dp5Status status = DP5_OK;

    if (run->t < t_out && !(hp > 0)) {
        status = initial_step(rhs, ctx, n, rtol, atol, run->t, run->x, run->f,
                              fmin(t_out, t_max) - run->t, xs, k[1], stats, &hp);
        if (status != DP5_OK)
            return status;
    }
    while (run->t < t_out) {
        double t = run->t, hs, t_new, err;
        int truncated;
        if (++attempts > max_steps) {
            status = DP5_TOO_MANY_STEPS;
            break;
        }
        /* The controller's own step; only t_max is landed on (stretched by up to 1 %). */
        truncated = t + 1.01 * hp >= t_max;
        t_new = truncated ? t_max : t + hp;
        hs = truncated ? t_max - t : hp;
        if (hs <= 16 * DBL_EPSILON * fmax(fabs(t), fabs(t_new)) || t + hs == t) {
            status = DP5_STEP_TOO_SMALL;
            break;
        }
        if (attempt(rhs, ctx, n, rtol, atol, t, hs, t_new, run->x, k, xs, xn, stats, &err) != 0) {
            status = DP5_RHS_FAILED;
            break;
        }
        if (err <= 1.0) {
            store_extension(n, hs, run->x, xn, k, c);
            run->t_old = t;
            run->h_old = hs;
            run->t = t_new;
            memcpy(run->x, xn, (size_t)n * sizeof(double));
            memcpy(run->f, k[6], (size_t)n * sizeof(double));
            stats->accepted++;
            hp = grown(hp, hs, truncated, err, last_rejected);
            last_rejected = 0;
        } else {
            stats->rejected++;
            hp = shrunk(hs, err);
            last_rejected = 1;
        }
    }
    *h = hp;
    if (status != DP5_OK)
        return status;
    if (t_out == run->t) {
        memcpy(x_out, run->x, (size_t)n * sizeof(double));
    } else {
        double s = (t_out - run->t_old) / run->h_old, s1 = 1.0 - s;
        for (i = 0; i < n; i++)
            x_out[i] = c[i] + s * (c[n + i] + s1 * (c[2 * n + i]
                                                    + s * (c[3 * n + i] + s1 * c[4 * n + i])));
    }
    return DP5_OK;
}
