/* Internal header of the generic FMI layer: the instance, its modes and the helpers that the
 * FMI 2.0 front end (fmi2_*.c) and the FMI 3.0 front end (fmi3_*.c) share. Not part of any
 * model's contract (that is model_interface.h); nothing here knows a model or an FMI version.
 *
 * As in the FMI project's Reference FMUs, one generic layer serves every model (which only
 * fills in model_interface.h), and each front end keeps one table of the modes each of its
 * functions may be called in (FMI2_CALL_RULES in fmi2_layer.h, FMI3_CALL_RULES in
 * fmi3_layer.h), checked by layer_allowed. Unlike them (one fmi2Functions.c or
 * fmi3Functions.c beside cosimulation.c), the layer is split by job:
 *     layer_calls.c     logging, the call-rule check, argument checks, the scalar variables
 *                       and their declared ranges
 *     layer_eval.c      model evaluation with checks (x0, f, g, Jacobian) and its caches,
 *                       bound parameters, inputs and their first-order interpolation
 *     layer_instance.c  instantiation checks, allocation, defaults and the common modes
 *     layer_start.c     start values from the FMU's modelDescription.xml (2.0 or 3.0)
 *     layer_step.c      a Co-Simulation step with the integrator (landing on the
 *                       communication point, or dense output), output derivatives
 *     layer_state.c     FMU state snapshots and their serialisation
 *     dopri5.c          the Dormand-Prince integrator
 * and per version fmiN_api.c (instantiation, modes), fmiN_values.c (get/set), fmiN_me.c,
 * fmiN_cs.c, fmiN_state.c and fmiN_jacobian.c translate the standard's calls into these.
 *
 * Variables are scalars at their position in the layout of model_interface.h (a ScalarRef,
 * which FMI 2.0 uses as value reference; FMI 3.0 maps its array variables onto ranges of
 * them). fmu_config.h is written by the packager (reacharm.compiler.fmu_package) next to
 * modelDescription.xml and carries the GUID, sizes, start values and ranges it wrote there,
 * so that a binary and its modelDescription.xml cannot silently disagree. All mutable data
 * lives in the instance: any number of instances may coexist.
 *
 * Error policy: a call that is rejected (illegal call sequence, unknown value reference,
 * non-finite value or one outside its declared range, NULL array, wrong size) returns an
 * error and leaves the instance untouched. A failed computation (model function returning
 * non-zero or a non-finite value, integrator failure) returns an error and puts the instance
 * into the error state, from which only reset, setting an FMU state, freeing and inspection
 * calls lead on, as both standards prescribe.
 */
#ifndef REACHARM_LAYER_H
#define REACHARM_LAYER_H

#include <stdarg.h>
#include <stddef.h>

#include "fmu_config.h"
#include "model_interface.h"

/* fmi2Status and fmi3Status have the same values; an int converts to either without a cast. */
typedef int Status;
enum { LAYER_OK = 0, LAYER_WARNING = 1, LAYER_DISCARD = 2, LAYER_ERROR = 3 };

/* Co-Simulation steps (layer_step.c). A step whose integration starts from the communication
 * point lands on t + h: the integrator's last step is cut short to end there, as every step
 * did before dense output. A step lands when it is the first of the run (after
 * initialization or a reset) or when the host has set an input, an input derivative or a
 * parameter since the previous step; otherwise the integrator carries on along its own
 * trajectory from where the previous step left it, with the step sizes its error control
 * chooses, past the communication points, and the state at t + h comes from the 4th-order
 * continuous extension of its step that contains t + h (dense output, Hairer, Norsett and
 * Wanner I, II.6); the outputs are evaluated there. It never steps beyond a defined
 * stopTime: the step that would pass it lands on it. So a host that sets its inputs at some
 * communication points (a controller on its own, coarser grid) gets landing steps there and
 * dense output in between; a host that sets them at every communication point gets landing
 * steps only, exactly what every step computed before dense output existed. When carrying
 * on fails (a model evaluation or a step past the communication point), the step starts
 * again from the communication point and lands; only that landing's failure is an error.
 * The logIntegrator category tells for every step how it went: integrator steps,
 * evaluations, where the integrator is.
 *
 * Instance.run keeps the integrator's own trajectory between steps, inside Instance.values so
 * that FMU states (and their serialisation) hold it and a restored state goes on exactly as
 * the original did: */
enum {
    RUN_CARRY,  /* 1: the next step carries on from the integrator's point, 0: it lands */
    RUN_T,      /* the integrator's point (>= the instance's time when RUN_CARRY) */
    RUN_T_OLD,  /* the start of its last step */
    RUN_H_OLD,  /* the length of its last step, 0: no step since it took over */
    RUN_X       /* then x | f(t, x) at RUN_T | the step's continuous extension (5 nx) */
};
#define RUN_SIZE(nx) (RUN_X + 7 * (size_t)(nx))

/* One non-standard function per front end, reacharm_fmi2DoStepsLog and
 * reacharm_fmi3DoStepsLog (declared in fmi2_layer.h and fmi3_layer.h; a host that does not
 * know them never calls them), does a block of communication steps in one call: step i of
 * n (i = 0, 1, ...) is the front end's DoStep from t0 + i dt over dt, then its Get of the
 * value references vr into row i of the caller's buffer (the row is the values the Get
 * writes, in its order). It stops at the first step or Get that fails (status worse than
 * warning, returned as is, with the FMU's messages logged as usual), or after the first row
 * whose values at the positions checked[0..n_checked) are not finite or have a sum of
 * squares above bound (that row counts as written). With land != 0 every one of its steps
 * starts from the communication point and lands, as a step always did before dense output:
 * for a host that needs the trajectory more accurate than the tolerance asks (the decay of a
 * motion far below it), whether or not it drives inputs; later steps carry on again. *n_rows says
 * how many rows it wrote and *stopped why it stopped: */
enum {
    STEPS_DONE = 0,        /* all n_steps done, n_steps rows written */
    STEPS_STEP_FAILED = 1, /* step i = *n_rows failed; the rows of the steps before it written */
    STEPS_GET_FAILED = 2,  /* step i = *n_rows succeeded, its Get failed */
    STEPS_OUT_OF_BOUND = 3 /* row *n_rows - 1, the last written, failed the check */
};

/* A scalar's position in the value-reference layout of model_interface.h. */
typedef unsigned int ScalarRef;

/* The interface an instance was created for (the values of fmi2Type). */
typedef enum { INTERFACE_ME = 0, INTERFACE_CS = 1 } Interface;

/* The modes of the state machines of both standards (ME and CS share the common ones;
 * FMI 3.0 calls "step complete" Step Mode). */
typedef enum {
    MODE_INSTANTIATED = 1 << 0,
    MODE_INIT = 1 << 1,
    MODE_EVENT = 1 << 2,      /* ME */
    MODE_CONTINUOUS = 1 << 3, /* ME */
    MODE_STEP_COMPLETE = 1 << 4, /* CS */
    MODE_TERMINATED = 1 << 5,
    MODE_ERROR = 1 << 6
} Mode;

#define MODES_ALL                                                                           \
    (MODE_INSTANTIATED | MODE_INIT | MODE_EVENT | MODE_CONTINUOUS | MODE_STEP_COMPLETE         \
     | MODE_TERMINATED | MODE_ERROR)
#define MODES_INITIALIZED (MODE_EVENT | MODE_CONTINUOUS | MODE_STEP_COMPLETE | MODE_TERMINATED)
#define MODES_GET (MODE_INIT | MODES_INITIALIZED | MODE_ERROR)
#define MODES_SET                                                                           \
    (MODE_INSTANTIATED | MODE_INIT | MODE_EVENT | MODE_CONTINUOUS | MODE_STEP_COMPLETE)
#define MODES_BEFORE_RUN (MODE_INSTANTIATED | MODE_INIT)
#define MODES_STATUS (MODE_STEP_COMPLETE | MODE_TERMINATED | MODE_ERROR) /* error: diagnosis */
#define MODES_ME_GET (MODE_INIT | MODE_EVENT | MODE_CONTINUOUS | MODE_TERMINATED | MODE_ERROR)

/* The interfaces a function belongs to, in a call rule. */
#define FOR_ME (1u << INTERFACE_ME)
#define FOR_CS (1u << INTERFACE_CS)
#define FOR_BOTH (FOR_ME | FOR_CS)

/* One line of a front end's call-rule table: the modes a function may be called in and the
 * interfaces it belongs to. */
typedef struct {
    const char *function;
    unsigned modes, interfaces;
} CallRule;

/* Log categories; must match LOG_CATEGORIES in python/reacharm/compiler/fmu_description.py. */
enum { LOG_ERROR = 1, LOG_DISCARD = 2, LOG_CALL = 4, LOG_INTEGRATOR = 8 };
#define N_LOG_CATEGORIES 4
#define LOG_ALL ((1u << N_LOG_CATEGORIES) - 1)
extern const char *const layer_log_category_names[N_LOG_CATEGORIES];

/* Where messages go: the front end's emit passes them to the host's logger, whose type only
 * it knows (stored as a generic function pointer). */
typedef void (*AnyFunction)(void);
typedef struct LogTarget {
    void (*emit)(const struct LogTarget *target, Status status, const char *category,
                 const char *message);
    AnyFunction logger;
    void *env;
    const char *name;
} LogTarget;

typedef void *(*Allocate)(size_t n, size_t size);
typedef void (*Release)(void *p);

#define DEFAULT_TOLERANCE 1e-6
#define MAX_STEPS_PER_DOSTEP 1000000L

#define N_VARIABLES (2 * FMU_NX + FMU_NU + FMU_NY + FMU_NP)

typedef enum {
    VAR_STATE,
    VAR_DERIVATIVE,
    VAR_INPUT,
    VAR_OUTPUT,
    VAR_PARAMETER,
    VAR_UNKNOWN
} VarKind;

typedef struct {
    /* fixed at instantiation */
    LogTarget log;
    Release free_memory;
    Allocate allocate_memory;
    char *name;
    Interface type;
    int fmi_version; /* 2 or 3: only for the names of modes in messages */
    unsigned log_mask;
    int nx, nu, ny, np;

    /* simulation state: what an FMU state snapshot holds */
    Mode mode;
    double time, tolerance;
    double h; /* integrator's step-size proposal, 0 = estimate anew */
    int stop_defined;
    double stop_time;
    /* x | u | p | udot | u_ref | t_ref | p_set | run, contiguous so that snapshots copy them
     * at once */
    double *values;
    size_t n_values;
    double *x, *u, *p; /* u: the inputs at the instance's time */
    /* Co-Simulation interpolates input i to first order about the point where it was last
     * set: u_i(t) = u_ref_i + udot_i (t - t_ref_i); udot is 0 unless the host sets it. */
    double *udot, *u_ref, *t_ref;
    /* p_set[k] is 1 once the host has set bound parameter k (model_info.bound[k]), else 0 */
    double *p_set;
    double *run; /* RUN_SIZE(nx): the integrator's own trajectory (RUN_* above) */

    /* caches of functions of (t, x, u, p), valid while the flag is set */
    double *xdot, *y, *jac;
    int xdot_valid, y_valid, jac_valid;
    int x0_valid; /* in initialization mode x follows model_init(p) lazily */
    int bound_valid; /* unset bound parameters hold their defaults for the current p */
    double *p_bound; /* the defaults model_info.bound_defaults computes */
    double *u_t;  /* the inputs at an integrator trial time */
    double *work; /* integrator workspace */
    int quiet;    /* 1 while the integrator tries to carry on: a failure is not an error yet */

    /* fixed at instantiation, restored by a reset: the start values of modelDescription.xml
     * (the compiled defaults where it has none) and which bound parameters they choose */
    double *u_start, *p_start, *p_set_start;
} Instance;

/* How a front end's modelDescription.xml gives start values (layer_start.c): the element
 * that carries valueReference, whether start sits on it or on its first child (FMI 2.0's
 * <ScalarVariable><Real start=.../>), whether start is a list, and the scalars a value
 * reference stands for. */
typedef struct {
    const char *element;
    int start_on_child;
    int start_lists; /* start lists an array's values (FMI 3.0), else it is one number */
    /* the number of scalars of value reference vr, 0 when it has no start value to read */
    int (*count)(unsigned long vr);
    /* its k-th scalar, in the order of its start list */
    ScalarRef (*scalar)(unsigned long vr, int k);
} StartFormat;

/* What a front end passes to layer_instantiate. */
typedef struct {
    const LogTarget *log; /* also the instance's, with its name copied */
    const char *function; /* for messages */
    Interface type;
    int fmi_version;
    const char *token; /* the GUID or instantiation token the host passes */
    const char *resource_location; /* URI (2.0) or path (3.0) of resources/, may be NULL */
    Allocate allocate;
    Release release;
    const StartFormat *format;
    int logging_on;
} Instantiation;

/* Internal helpers are shared between the layer's files but never exported from the FMU. */
#if defined(__GNUC__)
#pragma GCC visibility push(hidden)
#endif

/* layer_calls.c: logging */
void layer_vlog(const LogTarget *target, Status status, unsigned category, const char *fmt,
                va_list ap);
void layer_log(const Instance *c, Status status, unsigned category, const char *fmt, ...);
/* An error before there is an instance (instantiation). */
void layer_log_error(const LogTarget *target, const char *fmt, ...);
/* Rejects a call: logs, leaves the instance as it was, returns LAYER_ERROR. */
Status layer_reject(const Instance *c, const char *fmt, ...);
/* A computation failed: logs, enters the error state, returns LAYER_ERROR. */
Status layer_fail(Instance *c, const char *fmt, ...);
const char *layer_mode_name(const Instance *c, Mode mode);
/* Sets the log categories by name (all of them when n is 0). */
Status layer_set_debug_logging(Instance *c, const char *function, int logging_on, size_t n,
                               const char *const categories[]);

/* layer_calls.c: call sequence and arguments; each logs the reason when it says no */
/* 1 when c is not NULL and the rule lets the function be called in c's mode and for c's
 * interface. */
int layer_allowed(const Instance *c, const CallRule *rule);
int layer_null_arg(const Instance *c, const char *function, const char *arg, const void *p);
int layer_wrong_size(const Instance *c, const char *function, const char *arg, size_t given,
                     int expected);

/* layer_calls.c: scalar variables */
const char *layer_var_name(ScalarRef vr);
/* The kind of scalar vr and its index among its kind (inline: every Get and Set asks, per value). */
static inline VarKind layer_var_kind(const Instance *c, ScalarRef vr, int *index)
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

/* 1 when `value` is outside the declared min/max of input or parameter `index` (kind VAR_INPUT
 * or VAR_PARAMETER), with that range as text ("[0, 1]", "min 0", "max 1") in range[size]. */
int layer_outside_range(VarKind kind, int index, double value, char *range, size_t size);
/* Checks the value for scalar vr as a set would (a settable kind, finite, in range, a
 * parameter only before the run); logs and returns 1 when it must be refused. */
int layer_refuse_value(const Instance *c, const char *function, ScalarRef vr, double value);
/* Sets an input or parameter that layer_refuse_value accepted. */
void layer_set_value(Instance *c, ScalarRef vr, double value);
/* The current value of any scalar, evaluating the model as needed. */
Status layer_get_value(Instance *c, ScalarRef vr, double *value);
void layer_invalidate(Instance *c);
/* Bitwise, so that re-setting an unchanged value keeps the caches (and -0.0 != 0.0). */
int layer_assign(double *dst, double value);

/* layer_instance.c: instances and the modes common to both interfaces */
/* A new instance after checking that the model, fmu_config.h and modelDescription.xml agree;
 * NULL after logging why not. */
Instance *layer_instantiate(const Instantiation *how);
void layer_free(Instance *c);
/* Back to the state after instantiation. */
void layer_reset(Instance *c);
Status layer_setup(Instance *c, const char *function, int tolerance_defined, double tolerance,
                   double start_time, int stop_time_defined, double stop_time);
/* Leaves initialization mode into event mode (ME) or step mode (CS). */
Status layer_exit_initialization(Instance *c, const char *function);

/* layer_eval.c: model evaluation at the instance's (time, x, u, p) with checks */
Status layer_ensure_parameters(Instance *c); /* bound parameters follow their bindings */
Status layer_ensure_x0(Instance *c);
Status layer_ensure_rhs(Instance *c);
Status layer_ensure_outputs(Instance *c);
Status layer_ensure_jacobian(Instance *c);
/* f(t, x, u(t), p) as the integrator's callback (ctx is the instance); logs a failure. */
int layer_checked_rhs(void *ctx, double t, const double *x, double *xdot);
/* d unknown / d known of the current Jacobian (after layer_ensure_jacobian): unknown a state,
 * derivative or output, known a state or input (0 for other pairs: states do not depend on
 * inputs, and d x_i / d x_j is the identity). */
double layer_partial(const Instance *c, VarKind unknown, int unknown_index, VarKind known,
                     int known_index);

/* layer_start.c: start values of inputs and parameters from the modelDescription.xml beside
 * the resources directory into u_start, p_start (left as they are when there is none);
 * returns non-zero after logging why the description cannot be used. */
int layer_read_start_values(const Instantiation *how, double *u_start, double *p_start);
/* p_set[k] = 1 where the start value of bound parameter k is not its binding's value. */
int layer_bound_start_set(Instance *c, const char *function, const double *p_start,
                          double *p_set);

/* layer_eval.c: parameters; a set bound parameter is marked, so it keeps the host's value */
void layer_set_parameter(Instance *c, int j, double value);

/* layer_eval.c: inputs and their first-order interpolation */
void layer_set_input(Instance *c, int i, double value);
void layer_set_input_derivative(Instance *c, int i, double derivative);
/* Re-anchors every input at time t without changing its value (experiment set-up). */
void layer_anchor_inputs(Instance *c, double t);
/* Moves u to the inputs at the instance's time, after the integrator advanced it. */
void layer_advance_inputs(Instance *c);

/* layer_step.c: Co-Simulation */
/* Integrates from the instance's time, which must be t (up to round-off), to t + h: landing
 * there, or carrying on past it with dense output (see RUN_* above). */
Status layer_do_step(Instance *c, const char *function, double t, double h);
/* The next step starts from the communication point and lands (the integrator may carry on
 * again after it): after the host has set an input, an input derivative or a parameter, and
 * for a block of steps told to land. */
void layer_land_next_step(Instance *c);
/* The argument checks of a DoStepsLog call (row_size values per row); logs and returns 1 when
 * it must be refused. */
int layer_steps_refused(const Instance *c, const char *function, size_t n_steps, double dt,
                        const void *vr, size_t nvr, const double *rows, size_t row_size,
                        const size_t checked[], size_t n_checked, double bound,
                        const size_t *n_rows, const int *stopped);
/* 1 when the row's values at the checked positions are not finite or their sum of squares
 * exceeds bound. */
int layer_row_outside(const double *row, const size_t checked[], size_t n_checked,
                      double bound);
/* d output / dt at the current time from the Jacobian, the derivatives and the inputs'
 * slopes (after layer_ensure_rhs and layer_ensure_jacobian). */
double layer_output_derivative(const Instance *c, int output);

/* layer_state.c: FMU states (opaque snapshots) and their serialisation */
Status layer_get_state(Instance *c, const char *function, void **state);
Status layer_set_state(Instance *c, const char *function, void *state);
Status layer_free_state(Instance *c, const char *function, void **state);
Status layer_serialized_size(Instance *c, const char *function, void *state, size_t *size);
Status layer_serialize(Instance *c, const char *function, void *state, char *out, size_t size);
Status layer_deserialize(Instance *c, const char *function, const char *in, size_t size,
                         void **state);

#if defined(__GNUC__)
#pragma GCC visibility pop
#endif

#endif
