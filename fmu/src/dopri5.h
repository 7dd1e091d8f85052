/* Adaptive Dormand-Prince 5(4) integrator with FSAL and error control, used by the
 * Co-Simulation part of the FMI layer. It knows nothing about FMI: the right-hand side
 * is a callback and all memory is provided by the caller, so instances stay independent.
 */
#ifndef REACHARM_DOPRI5_H
#define REACHARM_DOPRI5_H

#include <stddef.h>

/* Right-hand side xdot = f(t, x); returns 0 on success, non-zero on failure. */
typedef int (*Dp5Rhs)(void *ctx, double t, const double *x, double *xdot);

typedef enum {
    DP5_OK = 0,
    DP5_RHS_FAILED,     /* the callback returned non-zero */
    DP5_TOO_MANY_STEPS, /* more than max_steps step attempts */
    DP5_STEP_TOO_SMALL  /* step size fell below round-off level of t */
} Dp5Status;

typedef struct {
    long accepted, rejected, evaluations;
} Dp5Stats;

/* Doubles of workspace dp5_integrate needs for n states. */
#define DP5_WORK_SIZE(n) (8 * (size_t)(n))

/* Integrates x' = f(t, x) from *t to t_end (> *t), landing exactly on t_end.
 *
 * x      n states, advanced in place at every accepted step.
 * f      n values of f(*t, x); used as is when *f_valid, computed otherwise. On return it
 *        holds f at the returned (*t, x) (first same as last) and *f_valid says whether it
 *        does: callers keep it as a cache, the next call starts without an evaluation.
 * h      in: proposed step size, <= 0 to let the integrator estimate one;
 *        out: proposal for the next call (not shrunk by the landing on t_end).
 * Error norm: RMS over i of err_i / (atol + rtol * max(|x_i|, |x_new_i|)), accepted <= 1.
 * On failure *t and x hold the last accepted point. stats are accumulated, not reset. */
Dp5Status dp5_integrate(Dp5Rhs rhs, void *ctx, int n, double rtol, double atol, long max_steps,
                        double *t, double t_end, double *x, double *f, int *f_valid,
                        double *h, double *work, Dp5Stats *stats);

/* The integrator's own trajectory for dense output, kept between calls of dp5_continue: the
 * point it has reached and the continuous extension of its last accepted step (Hairer,
 * Norsett, Wanner I, section II.6: the 4th-order dense output of DOPRI5). All memory is the
 * caller's. */
typedef struct {
    double t;     /* the point reached */
    double t_old; /* the last accepted step is [t_old, t] ... */
    double h_old; /* ... of length h_old; 0: no step yet (then only x(t) is known) */
    double *x;    /* n: x(t) */
    double *f;    /* n: f(t, x(t)), the first stage of the next step (first same as last) */
    double *cont; /* 5 n: coefficients of the continuous extension of the last step */
} Dp5Run;

/* Doubles of Dp5Run.cont for n states. */
#define DP5_CONT_SIZE(n) (5 * (size_t)(n))

/* Advances `run` with the step sizes the controller chooses (not shortened to meet t_out)
 * until run->t >= t_out, landing exactly on t_max (>= t_out; HUGE_VAL: no limit) if a step
 * would pass it, and writes x(t_out) to x_out: run->x itself when t_out is the point
 * reached, else the continuous extension of the step that contains t_out. t_out must not
 * lie before run->t_old (run->t when there is no step yet). h, rtol, atol, max_steps, work
 * and stats as for dp5_integrate (max_steps counts this call's attempts). On failure the run
 * holds its last accepted point and x_out is unchanged. */
Dp5Status dp5_continue(Dp5Rhs rhs, void *ctx, int n, double rtol, double atol, long max_steps,
                       Dp5Run *run, double t_out, double t_max, double *x_out, double *h,
                       double *work, Dp5Stats *stats);

#endif
