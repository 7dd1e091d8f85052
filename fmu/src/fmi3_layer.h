/* Internal header of the FMI 3.0 front end (fmi3_*.c) of the generic layer (layer.h): its
 * call-rule table, its variables and the helpers its files share.
 *
 * FMI 3.0 variables are arrays: value reference 0 is the independent variable time, value
 * reference k >= 1 the k-th entry of FMU3_VARIABLES (fmu_config.h), a list of scalars of the
 * layout of model_interface.h in the array's row-major order (its <Dimension>s multiply to
 * its count). The packager groups the scalars so, and the table lets the layer keep working
 * on scalars. Everything is Float64: the other types' functions exist only to refuse
 * references. There are no clocks, no event mode in Co-Simulation and no Scheduled
 * Execution. */
#ifndef REACHARM_FMI3_LAYER_H
#define REACHARM_FMI3_LAYER_H

#include "fmi3Functions.h"
#include "layer.h"

/* The call-sequence rules of every function that takes an instance, in one table: the modes it
 * may be called in and the interfaces it belongs to (the state machines of FMI 3.0's Model
 * Exchange and Co-Simulation; the table itself is in fmi3_api.c). Setting a parameter only before the end of initialization
 * mode is a rule about variables and lives with them (layer_refuse_value). */
#define FMI3_GET_RULES(X, name) X(fmi3Get##name, MODES_GET, FOR_BOTH)
#define FMI3_SET_RULES(X, name) X(fmi3Set##name, MODES_SET, FOR_BOTH)
#define FMI3_TYPED_RULES(X, name) FMI3_GET_RULES(X, name) FMI3_SET_RULES(X, name)
#define FMI3_CALL_RULES(X)                                                                  \
    X(fmi3SetDebugLogging, MODES_ALL, FOR_BOTH)                                             \
    X(fmi3EnterInitializationMode, MODE_INSTANTIATED, FOR_BOTH)                             \
    X(fmi3ExitInitializationMode, MODE_INIT, FOR_BOTH)                                      \
    X(fmi3EnterEventMode, MODE_CONTINUOUS, FOR_ME)                                          \
    X(fmi3Terminate, MODE_EVENT | MODE_CONTINUOUS | MODE_STEP_COMPLETE, FOR_BOTH)           \
    X(fmi3Reset, MODES_ALL, FOR_BOTH)                                                       \
    FMI3_TYPED_RULES(X, Float32) FMI3_TYPED_RULES(X, Float64) FMI3_TYPED_RULES(X, Int8)     \
    FMI3_TYPED_RULES(X, UInt8) FMI3_TYPED_RULES(X, Int16) FMI3_TYPED_RULES(X, UInt16)       \
    FMI3_TYPED_RULES(X, Int32) FMI3_TYPED_RULES(X, UInt32) FMI3_TYPED_RULES(X, Int64)       \
    FMI3_TYPED_RULES(X, UInt64) FMI3_TYPED_RULES(X, Boolean) FMI3_TYPED_RULES(X, String)    \
    FMI3_TYPED_RULES(X, Binary) FMI3_TYPED_RULES(X, Clock)                                  \
    X(fmi3GetNumberOfVariableDependencies, MODES_ALL, FOR_BOTH)                             \
    X(fmi3GetVariableDependencies, MODES_ALL, FOR_BOTH)                                     \
    X(fmi3GetFMUState, MODES_ALL, FOR_BOTH)                                                 \
    X(fmi3SetFMUState, MODES_ALL, FOR_BOTH)                                                 \
    X(fmi3FreeFMUState, MODES_ALL, FOR_BOTH)                                                \
    X(fmi3SerializedFMUStateSize, MODES_ALL, FOR_BOTH)                                      \
    X(fmi3SerializeFMUState, MODES_ALL, FOR_BOTH)                                           \
    X(fmi3DeserializeFMUState, MODES_ALL, FOR_BOTH)                                         \
    X(fmi3GetDirectionalDerivative, MODE_INIT | MODES_INITIALIZED, FOR_BOTH)                \
    X(fmi3GetAdjointDerivative, MODE_INIT | MODES_INITIALIZED, FOR_BOTH)                    \
    X(fmi3EnterConfigurationMode, MODE_INSTANTIATED | MODE_EVENT | MODE_STEP_COMPLETE,      \
      FOR_BOTH)                                                                             \
    X(fmi3ExitConfigurationMode, MODES_ALL, FOR_BOTH)                                       \
    X(fmi3GetIntervalDecimal, MODES_ALL, FOR_BOTH)                                          \
    X(fmi3GetIntervalFraction, MODES_ALL, FOR_BOTH)                                         \
    X(fmi3GetShiftDecimal, MODES_ALL, FOR_BOTH)                                             \
    X(fmi3GetShiftFraction, MODES_ALL, FOR_BOTH)                                            \
    X(fmi3SetIntervalDecimal, MODES_ALL, FOR_BOTH)                                          \
    X(fmi3SetIntervalFraction, MODES_ALL, FOR_BOTH)                                         \
    X(fmi3SetShiftDecimal, MODES_ALL, FOR_BOTH)                                             \
    X(fmi3SetShiftFraction, MODES_ALL, FOR_BOTH)                                            \
    X(fmi3EvaluateDiscreteStates, MODE_EVENT, FOR_ME)                                       \
    X(fmi3UpdateDiscreteStates, MODE_EVENT, FOR_ME)                                         \
    X(fmi3EnterContinuousTimeMode, MODE_EVENT, FOR_ME)                                      \
    X(fmi3CompletedIntegratorStep, MODE_CONTINUOUS, FOR_ME)                                 \
    X(fmi3SetTime, MODE_EVENT | MODE_CONTINUOUS, FOR_ME)                                    \
    X(fmi3SetContinuousStates, MODE_CONTINUOUS, FOR_ME)                                     \
    X(fmi3GetContinuousStateDerivatives, MODES_ME_GET, FOR_ME)                              \
    X(fmi3GetEventIndicators, MODES_ME_GET, FOR_ME)                                         \
    X(fmi3GetContinuousStates, MODES_ME_GET, FOR_ME)                                        \
    X(fmi3GetNominalsOfContinuousStates, MODE_INSTANTIATED | MODES_ME_GET, FOR_ME)          \
    X(fmi3GetNumberOfEventIndicators, MODES_ALL, FOR_ME)                                    \
    X(fmi3GetNumberOfContinuousStates, MODES_ALL, FOR_ME)                                   \
    X(fmi3EnterStepMode, MODE_EVENT, FOR_CS) /* from event mode, which CS here never has */ \
    X(fmi3GetOutputDerivatives, MODES_STATUS, FOR_CS)                                       \
    X(fmi3DoStep, MODE_STEP_COMPLETE, FOR_CS)                                               \
    X(fmi3ActivateModelPartition, MODES_ALL, FOR_BOTH)                                      \
    X(reacharm_fmi3DoStepsLog, MODE_STEP_COMPLETE, FOR_CS)

#define CALL_RULE_INDEX(function, modes, interfaces) CALL_##function,
typedef enum { FMI3_CALL_RULES(CALL_RULE_INDEX) N_CALL_RULES } CallRuleIndex;
#undef CALL_RULE_INDEX

extern const CallRule fmi3_call_rules[N_CALL_RULES];

/* ALLOWED(c, fmi3DoStep): c is not NULL and the rule of that function lets it be called in c's
 * mode and for c's interface. */
#define ALLOWED(c, function) layer_allowed(c, &fmi3_call_rules[CALL_##function])
#define RULE(function) (&fmi3_call_rules[CALL_##function])

/* An array (or scalar) variable: its count scalars are entries offset, offset + 1, ... of
 * FMU3_SCALARS, positions in the model_interface.h layout in the array's row-major order. */
typedef struct {
    int offset, count;
    const char *name;
} Fmi3Variable;

#define FMI3_TIME 0 /* value reference of the independent variable */

/* Non-standard (layer.h, before STEPS_DONE): n_steps of fmi3DoStep(t0 + i dt, dt, fmi3True)
 * and fmi3GetFloat64(vr, nvr, rows + i nValues, nValues), stopping early at a failure or at the
 * first row whose values at positions checked[] are not finite or have a sum of squares above
 * bound; land != 0: every one of these steps lands on its communication point. */
FMI3_Export fmi3Status reacharm_fmi3DoStepsLog(fmi3Instance instance, fmi3Float64 t0,
                                               fmi3Float64 dt, size_t n_steps,
                                               const fmi3ValueReference vr[], size_t nvr,
                                               fmi3Float64 rows[], size_t nValues,
                                               const size_t checked[], size_t n_checked,
                                               fmi3Float64 bound, int land, size_t *n_rows,
                                               int *stopped);

#if defined(__GNUC__)
#pragma GCC visibility push(hidden)
#endif

/* fmi3_values.c: the variable of value reference vr, NULL for time and unknown references */
const Fmi3Variable *fmi3_variable(fmi3ValueReference vr);
/* The k-th scalar of variable v (in row-major order). */
ScalarRef fmi3_scalar(const Fmi3Variable *v, int k);
/* The number of scalars of the value references (time counts one) into *n; 0 after logging
 * when one is unknown (or time, unless time_allowed). */
int fmi3_count(const Instance *c, const char *function, const fmi3ValueReference vr[],
               size_t nvr, int time_allowed, size_t *n);

#if defined(__GNUC__)
#pragma GCC visibility pop
#endif

#endif
