/* Internal header of the FMI 2.0 front end (fmi2_*.c) of the generic layer (layer.h): its
 * call-rule table and the helpers its files share. */
#ifndef REACHARM_FMI2_LAYER_H
#define REACHARM_FMI2_LAYER_H

#include "fmi2Functions.h"
#include "layer.h"

/* The call-sequence rules of every function that takes an instance, in one table: the modes it
 * may be called in and the interfaces it belongs to (FMI 2.0, sections 3.2.3 and 4.2.4; the
 * table itself is in fmi2_api.c).
 * fmi2SetReal's further rule, parameters only before fmi2ExitInitializationMode, is a rule
 * about variables and lives with them (layer_refuse_value). */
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
    X(fmi2GetStringStatus, MODES_STATUS, FOR_CS)                                          \
    X(reacharm_fmi2DoStepsLog, MODE_STEP_COMPLETE, FOR_CS)

#define CALL_RULE_INDEX(function, modes, types) CALL_##function,
typedef enum { FMI2_CALL_RULES(CALL_RULE_INDEX) N_CALL_RULES } CallRuleIndex;
#undef CALL_RULE_INDEX

extern const CallRule fmi2_call_rules[N_CALL_RULES];

/* ALLOWED(c, fmi2DoStep): c is not NULL and the rule of that function lets it be called in c's
 * mode and for c's interface. */
#define ALLOWED(c, function) layer_allowed(c, &fmi2_call_rules[CALL_##function])

/* Non-standard (layer.h, before STEPS_DONE): n_steps of fmi2DoStep(t0 + i dt, dt, fmi2True)
 * and fmi2GetReal(vr, nvr, rows + i nvr), stopping early at a failure or at the first row
 * whose values at positions checked[] are not finite or have a sum of squares above bound;
 * land != 0: every one of these steps lands on its communication point. */
FMI2_Export fmi2Status reacharm_fmi2DoStepsLog(fmi2Component c, fmi2Real t0, fmi2Real dt,
                                               size_t n_steps, const fmi2ValueReference vr[],
                                               size_t nvr, fmi2Real rows[],
                                               const size_t checked[], size_t n_checked,
                                               fmi2Real bound, int land, size_t *n_rows,
                                               int *stopped);

#endif
