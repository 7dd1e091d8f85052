/* FMI 3.0: the call-rule table, logging to the host, instantiation and the modes common to
 * Model Exchange and Co-Simulation. */
#include <stdio.h>
#include <stdlib.h>

#include "fmi3_layer.h"

#define CALL_RULE(function, modes, interfaces) {#function, modes, interfaces},
const CallRule fmi3_call_rules[N_CALL_RULES] = {FMI3_CALL_RULES(CALL_RULE)};
#undef CALL_RULE

/* FMI 3.0 messages are plain text with no instance name: the name goes in front. */
static void emit(const LogTarget *target, Status status, const char *category,
                 const char *message)
{
    char text[1200];
    snprintf(text, sizeof text, "%s: %s", target->name, message);
    ((fmi3LogMessageCallback)target->logger)(target->env, (fmi3Status)status, category, text);
}

/* <Float64 valueReference=k start="a b c"/>: the scalars of variable k; time has no start. */
static int count(unsigned long vr)
{
    const Fmi3Variable *v = vr <= 0xFFFFFFFFul ? fmi3_variable((fmi3ValueReference)vr) : NULL;
    return v ? v->count : 0;
}

static ScalarRef scalar(unsigned long vr, int k)
{
    return fmi3_scalar(fmi3_variable((fmi3ValueReference)vr), k);
}

static const StartFormat start_format = {"Float64", 0, 1, count, scalar};

static fmi3Instance instantiate(fmi3String instanceName, Interface type,
                                fmi3String instantiationToken, fmi3String resourcePath,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                fmi3LogMessageCallback logMessage, const char *function)
{
    LogTarget log;
    Instantiation how;
    log.emit = emit;
    log.logger = (AnyFunction)logMessage;
    log.env = env;
    log.name = instanceName ? instanceName : "?";
    if (!instanceName || instanceName[0] == '\0') {
        layer_log_error(&log, "%s: missing instanceName", function);
        return NULL;
    }
    how.log = &log;
    how.function = function;
    how.type = type;
    how.fmi_version = 3;
    how.token = instantiationToken;
    how.resource_location = resourcePath;
    how.allocate = calloc; /* FMI 3.0 leaves memory to the FMU */
    how.release = free;
    how.format = &start_format;
    how.logging_on = loggingOn;
    return layer_instantiate(&how);
}

const char *fmi3GetVersion(void)
{
    return fmi3Version;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)visible;
    return instantiate(instanceName, INTERFACE_ME, instantiationToken, resourcePath, loggingOn,
                       instanceEnvironment, logMessage, "fmi3InstantiateModelExchange");
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    static const char *const fn = "fmi3InstantiateCoSimulation";
    (void)visible;
    (void)earlyReturnAllowed; /* the FMU never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    if (eventModeUsed || nRequiredIntermediateVariables > 0) {
        LogTarget log;
        log.emit = emit;
        log.logger = (AnyFunction)logMessage;
        log.env = instanceEnvironment;
        log.name = instanceName ? instanceName : "?";
        layer_log_error(&log,
                        "%s: %s is not supported (hasEventMode and providesIntermediateUpdate "
                        "are false in modelDescription.xml)",
                        fn, eventModeUsed ? "eventModeUsed" : "requiredIntermediateVariables");
        return NULL;
    }
    return instantiate(instanceName, INTERFACE_CS, instantiationToken, resourcePath, loggingOn,
                       instanceEnvironment, logMessage, fn);
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    LogTarget log;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    log.emit = emit;
    log.logger = (AnyFunction)logMessage;
    log.env = instanceEnvironment;
    log.name = instanceName ? instanceName : "?";
    layer_log_error(&log, "fmi3InstantiateScheduledExecution: this FMU has no Scheduled "
                          "Execution interface");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c)
{
    layer_free(c);
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3SetDebugLogging))
        return fmi3Error;
    return layer_set_debug_logging(c, "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3EnterInitializationMode))
        return fmi3Error;
    if (layer_setup(c, "fmi3EnterInitializationMode", toleranceDefined, tolerance, startTime,
                    stopTimeDefined, stopTime) != LAYER_OK)
        return fmi3Error;
    c->mode = MODE_INIT;
    c->x0_valid = 0;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3ExitInitializationMode))
        return fmi3Error;
    return layer_exit_initialization(c, "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3EnterEventMode))
        return fmi3Error;
    c->mode = MODE_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3Terminate))
        return fmi3Error;
    c->mode = MODE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3Reset))
        return fmi3Error;
    layer_reset(c);
    return fmi3OK;
}

/* A purely continuous model without structural parameters: nothing to configure, no
 * discrete states. */
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3EnterConfigurationMode))
        return fmi3Error;
    return layer_reject(c, "fmi3EnterConfigurationMode: this FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3ExitConfigurationMode))
        return fmi3Error;
    return layer_reject(c, "fmi3ExitConfigurationMode: illegal call sequence, the FMU is never "
                           "in configuration mode");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    Instance *c = instance;
    return ALLOWED(c, fmi3EvaluateDiscreteStates) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    static const char *const fn = "fmi3UpdateDiscreteStates";
    Instance *c = instance;
    if (!ALLOWED(c, fmi3UpdateDiscreteStates))
        return fmi3Error;
    if (layer_null_arg(c, fn, "discreteStatesNeedUpdate", discreteStatesNeedUpdate)
        || layer_null_arg(c, fn, "terminateSimulation", terminateSimulation)
        || layer_null_arg(c, fn, "nominalsOfContinuousStatesChanged",
                          nominalsOfContinuousStatesChanged)
        || layer_null_arg(c, fn, "valuesOfContinuousStatesChanged",
                          valuesOfContinuousStatesChanged)
        || layer_null_arg(c, fn, "nextEventTimeDefined", nextEventTimeDefined)
        || layer_null_arg(c, fn, "nextEventTime", nextEventTime))
        return fmi3Error;
    *discreteStatesNeedUpdate = fmi3False;
    *terminateSimulation = fmi3False;
    *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = fmi3False;
    *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
    return fmi3OK;
}
