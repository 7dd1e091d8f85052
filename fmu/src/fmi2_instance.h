/* Internal header of the generic FMI 2.0 layer: the instance, its modes and the helpers the
 * layer's files share. Not part of any model's contract (that is model_interface.h).
 *
 * As in the FMI project's Reference FMUs, one generic layer serves every model (which only
 * fills in model_interface.h) and one table, FMI2_CALL_RULES below, says in which modes each
 * function may be called. Unlike them (one fmi2Functions.c beside cosimulation.c), the layer
 * is split by job:
 *     fmi2_calls.c     logging, the call-rule check, argument checks, the variable table
 *     fmi2_eval.c      model evaluation with checks (x0, f, g, Jacobian) and its caches,
 *                      bound parameters, inputs and their first-order interpolation
 *     fmi2_api.c       instantiation, logging control and the common modes
 *     fmi2_start.c     start values from the FMU's modelDescription.xml
 *     fmi2_values.c    fmi2Get/Set of variables
 *     fmi2_me.c        Model Exchange
 *     fmi2_cs.c        Co-Simulation: fmi2DoStep with the integrator, input and output
 *                      derivatives, status
 *     fmi2_state.c     FMU state snapshots and their serialisation
 *     fmi2_jacobian.c  directional derivatives
 * fmu_config.h is written by the packager (reacharm.compiler.fmu_package) next to modelDescription.xml
 * and carries the GUID and sizes it wrote there, so that a binary and its
 * modelDescription.xml cannot silently disagree. All mutable data lives in the instance: any
 * number of instances may coexist.
 *
 * Error policy: a call that is rejected (illegal call sequence, unknown value reference,
 * non-finite value, NULL array, wrong size) returns fmi2Error and leaves the instance
 * untouched. A failed computation (model function returning non-zero or a non-finite
 * value, integrator failure) returns fmi2Error and puts the instance into the error
 * state, from which only fmi2Reset, fmi2SetFMUstate, fmi2FreeInstance and inspection
 * calls lead on, as the standard prescribes.
 */
#ifndef REACHARM_FMI2_INSTANCE_H
#define REACHARM_FMI2_INSTANCE_H

#include <stdarg.h>
#include <stddef.h>

#include "fmi2Functions.h"
#include "fmu_config.h"
#include "model_interface.h"

/* States of the FMI 2.0 state machines (ME and CS share the common ones). */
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

/* The interface types a function belongs to (bits 1 << fmi2Type). */
#define FOR_ME (1u << fmi2ModelExchange)
#define FOR_CS (1u << fmi2CoSimulation)
#define FOR_BOTH (FOR_ME | FOR_CS)

/* The call-sequence rules of every function that takes an instance, in one table: the modes it
 * may be called in and the interface types it belongs to (FMI 2.0, sections 3.2.3 and 4.2.4).
 * fmi2SetReal's further rule, parameters only before fmi2ExitInitializationMode, is a rule
 * about variables and lives with them (fmi2_values.c). */
#define FMI2_CALL_RULES(X)                                                                  \
    X(fmi2SetDebugLogging, MODES_ALL, FOR_BOTH)                                             \
    X(fmi2SetupExperiment, MODE_INSTANTIATED, FOR_BOTH)                                     \
    X(fmi2EnterInitializationMode, MODE_INSTANTIATED, FOR_BOTH)                             \
    X(fmi2ExitInitializationMode, MODE_INIT, FOR_BOTH)                                      \
    X(fmi2Terminate, MODE_EVENT | MODE_CONTINUOUS | MODE_STEP_COMPLETE, FOR_BOTH)           \
    X(fmi2Reset, MODES_ALL, FOR_BOTH)                                                       \
    X(fmi2GetReal, MODES_GET, FOR_BOTH)                                                     \
    X(fmi2GetInteger, MODES_GET, FOR_BOTH)                                                  \
    X(fmi2GetBoolean, MODES_GET, FOR_BOTH)                                                  \
    X(fmi2GetString, MODES_GET, FOR_BOTH)                                                   \
    X(fmi2SetReal, MODES_SET, FOR_BOTH)                                                     \
    X(fmi2SetInteger, MODES_SET, FOR_BOTH)                                                  \
    X(fmi2SetBoolean, MODES_SET, FOR_BOTH)                                                  \
    X(fmi2SetString, MODES_SET, FOR_BOTH)                                                   \
    X(fmi2GetFMUstate, MODES_ALL, FOR_BOTH)                                                 \
    X(fmi2SetFMUstate, MODES_ALL, FOR_BOTH)                                                 \
    X(fmi2FreeFMUstate, MODES_ALL, FOR_BOTH)                                                \
    X(fmi2SerializedFMUstateSize, MODES_ALL, FOR_BOTH)                                      \
    X(fmi2SerializeFMUstate, MODES_ALL, FOR_BOTH)                                           \
    X(fmi2DeSerializeFMUstate, MODES_ALL, FOR_BOTH)                                         \
    X(fmi2GetDirectionalDerivative, MODES_INITIALIZED, FOR_BOTH)                            \
    X(fmi2EnterEventMode, MODE_EVENT | MODE_CONTINUOUS, FOR_ME)                             \
    X(fmi2NewDiscreteStates, MODE_EVENT, FOR_ME)                                            \
    X(fmi2EnterContinuousTimeMode, MODE_EVENT, FOR_ME)                                      \
    X(fmi2CompletedIntegratorStep, MODE_CONTINUOUS, FOR_ME)                                 \
    X(fmi2SetTime, MODE_EVENT | MODE_CONTINUOUS, FOR_ME)                                    \
    X(fmi2SetContinuousStates, MODE_CONTINUOUS, FOR_ME)                                     \
    X(fmi2GetDerivatives, MODE_EVENT | MODE_CONTINUOUS | MODE_TERMINATED | MODE_ERROR, FOR_ME) \
    X(fmi2GetEventIndicators, MODES_ME_GET, FOR_ME)                                         \
    X(fmi2GetContinuousStates, MODES_ME_GET, FOR_ME)                                        \
    X(fmi2GetNominalsOfContinuousStates, MODE_INSTANTIATED | MODES_ME_GET, FOR_ME)          \
    X(fmi2SetRealInputDerivatives, MODE_INSTANTIATED | MODE_INIT | MODE_STEP_COMPLETE, FOR_CS) \
    X(fmi2GetRealOutputDerivatives, MODES_STATUS, FOR_CS)                                   \
    X(fmi2DoStep, MODE_STEP_COMPLETE, FOR_CS)                                               \
    X(fmi2CancelStep, MODES_ALL, FOR_CS)                                                    \
    X(fmi2GetStatus, MODES_STATUS, FOR_CS)                                                  \
    X(fmi2GetRealStatus, MODES_STATUS, FOR_CS)                                              \
    X(fmi2GetIntegerStatus, MODES_STATUS, FOR_CS)                                           \
    X(fmi2GetBooleanStatus, MODES_STATUS, FOR_CS)                                           \
    X(fmi2GetStringStatus, MODES_STATUS, FOR_CS)

typedef struct {
    const char *function;
    unsigned modes, types;
} CallRule;

#define CALL_RULE_INDEX(function, modes, types) CALL_##function,
typedef enum { FMI2_CALL_RULES(CALL_RULE_INDEX) N_CALL_RULES } CallRuleIndex;
#undef CALL_RULE_INDEX

/* Log categories; must match LOG_CATEGORIES in python/reacharm/compiler/fmu_package.py. */
enum { LOG_ERROR = 1, LOG_DISCARD = 2, LOG_CALL = 4, LOG_INTEGRATOR = 8 };
#define N_LOG_CATEGORIES 4
#define LOG_ALL ((1u << N_LOG_CATEGORIES) - 1)
extern const char *const layer_log_category_names[N_LOG_CATEGORIES];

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
    fmi2CallbackLogger logger;
    fmi2CallbackFreeMemory free_memory;
    fmi2CallbackAllocateMemory allocate_memory;
    fmi2ComponentEnvironment env;
    char *name;
    fmi2Type type;
    unsigned log_mask;
    int nx, nu, ny, np;

    /* simulation state: what an FMU state snapshot holds */
    Mode mode;
    double time, tolerance;
    double h; /* integrator's step-size proposal, 0 = estimate anew */
    fmi2Boolean stop_defined;
    double stop_time;
    /* x | u | p | udot | u_ref | t_ref | p_set, contiguous so that snapshots copy them at
     * once */
    double *values;
    size_t n_values;
    double *x, *u, *p; /* u: the inputs at the instance's time */
    /* Co-Simulation interpolates input i to first order about the point where it was last
     * set: u_i(t) = u_ref_i + udot_i (t - t_ref_i); udot is 0 unless the host sets it. */
    double *udot, *u_ref, *t_ref;
    /* p_set[k] is 1 once the host has set bound parameter k (model_info.bound[k]), else 0 */
    double *p_set;

    /* caches of functions of (t, x, u, p), valid while the flag is set */
    double *xdot, *y, *jac;
    int xdot_valid, y_valid, jac_valid;
    int x0_valid; /* in initialization mode x follows model_init(p) lazily */
    int bound_valid; /* unset bound parameters hold their defaults for the current p */
    double *p_bound; /* the defaults model_info.bound_defaults computes */
    double *u_t;  /* the inputs at an integrator trial time */
    double *work; /* integrator workspace */

    /* fixed at instantiation, restored by fmi2Reset: the start values of modelDescription.xml
     * (the compiled defaults where it has none) and which bound parameters they choose */
    double *u_start, *p_start, *p_set_start;
} Instance;

/* Internal helpers are shared between the layer's files but never exported from the FMU. */
#if defined(__GNUC__)
#pragma GCC visibility push(hidden)
#endif

extern const CallRule layer_call_rules[N_CALL_RULES];

/* fmi2_calls.c: logging */
void layer_vlog(fmi2CallbackLogger logger, fmi2ComponentEnvironment env, const char *name,
                fmi2Status status, unsigned category, const char *fmt, va_list ap);
void layer_log(const Instance *c, fmi2Status status, unsigned category, const char *fmt, ...);
/* Rejects a call: logs, leaves the instance as it was, returns fmi2Error. */
fmi2Status layer_reject(const Instance *c, const char *fmt, ...);
/* A computation failed: logs, enters the error state, returns fmi2Error. */
fmi2Status layer_fail(Instance *c, const char *fmt, ...);
const char *layer_mode_name(Mode mode);

/* fmi2_calls.c: call sequence and arguments; each logs the reason when it says no */
/* ALLOWED(c, fmi2DoStep): c is not NULL and the rule of that function (FMI2_CALL_RULES) lets
 * it be called in c's mode and for c's interface type. */
#define ALLOWED(c, function) layer_allowed(c, &layer_call_rules[CALL_##function])
int layer_allowed(const Instance *c, const CallRule *rule);
int layer_null_arg(const Instance *c, const char *function, const char *arg, const void *p);
int layer_wrong_size(const Instance *c, const char *function, const char *arg, size_t given,
                     int expected);

/* fmi2_calls.c: variables */
const char *layer_var_name(fmi2ValueReference vr);
/* 1 when `value` is outside the declared min/max of input or parameter `index` (kind VAR_INPUT
 * or VAR_PARAMETER), with that range as text ("[0, 1]", "min 0", "max 1") in range[size]. */
int layer_outside_range(VarKind kind, int index, double value, char *range, size_t size);
VarKind layer_var_kind(const Instance *c, fmi2ValueReference vr, int *index);
void layer_invalidate(Instance *c);
/* Bitwise, so that re-setting an unchanged value keeps the caches (and -0.0 != 0.0). */
int layer_assign(double *dst, double value);

/* fmi2_eval.c: model evaluation at the instance's (time, x, u, p) with checks */
fmi2Status layer_ensure_parameters(Instance *c); /* bound parameters follow their bindings */
fmi2Status layer_ensure_x0(Instance *c);
fmi2Status layer_ensure_rhs(Instance *c);
fmi2Status layer_ensure_outputs(Instance *c);
fmi2Status layer_ensure_jacobian(Instance *c);
/* f(t, x, u(t), p) as the integrator's callback (ctx is the instance); logs a failure. */
int layer_checked_rhs(void *ctx, double t, const double *x, double *xdot);

/* fmi2_start.c: start values of inputs and parameters from the modelDescription.xml beside
 * the resources directory into u_start, p_start (left as they are when there is none);
 * returns non-zero after logging why the description cannot be used. */
int layer_read_start_values(const fmi2CallbackFunctions *functions, fmi2String name,
                            fmi2String resource_location, fmi2CallbackAllocateMemory allocate,
                            fmi2CallbackFreeMemory release, double *u_start, double *p_start);
/* p_set[k] = 1 where the start value of bound parameter k is not its binding's value. */
int layer_bound_start_set(Instance *c, const double *p_start, double *p_set);

/* fmi2_eval.c: parameters; a set bound parameter is marked, so it keeps the host's value */
void layer_set_parameter(Instance *c, int j, double value);

/* fmi2_eval.c: inputs and their first-order interpolation */
void layer_set_input(Instance *c, int i, double value);
void layer_set_input_derivative(Instance *c, int i, double derivative);
/* Re-anchors every input at time t without changing its value (fmi2SetupExperiment). */
void layer_anchor_inputs(Instance *c, double t);
/* Moves u to the inputs at the instance's time, after the integrator advanced it. */
void layer_advance_inputs(Instance *c);

#if defined(__GNUC__)
#pragma GCC visibility pop
#endif

#endif
