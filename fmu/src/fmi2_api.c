/* FMI 2.0: the call-rule table, logging to the host, instantiation and the modes common to
 * Model Exchange and Co-Simulation. */
#include <stdlib.h>

#include "fmi2_layer.h"

#define CALL_RULE(function, modes, interfaces) {#function, modes, interfaces},
const CallRule fmi2_call_rules[N_CALL_RULES] = {FMI2_CALL_RULES(CALL_RULE)};
#undef CALL_RULE

/* The FMI 2.0 logger treats the message as a printf format: '%' from names and values is
 * escaped. */
static void emit(const LogTarget *target, Status status, const char *category,
                 const char *message)
{
    char escaped[2048];
    size_t i, j = 0;
    for (i = 0; message[i] != '\0' && j + 2 < sizeof escaped; i++) {
        if (message[i] == '%')
            escaped[j++] = '%';
        escaped[j++] = message[i];
    }
    escaped[j] = '\0';
    ((fmi2CallbackLogger)target->logger)(target->env, target->name, (fmi2Status)status,
                                         category, escaped);
}

/* The standard's start values: <ScalarVariable valueReference=k><Real start=.../>, one
 * scalar per value reference. */
static int count(unsigned long vr)
{
    return vr < (unsigned long)N_VARIABLES;
}

static ScalarRef scalar(unsigned long vr, int k)
{
    (void)k;
    return (ScalarRef)vr;
}

static const StartFormat start_format = {"ScalarVariable", 1, 0, count, scalar};

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    LogTarget log;
    Instantiation how;
    (void)visible;
    if (!functions)
        return NULL;
    log.emit = emit;
    log.logger = (AnyFunction)functions->logger;
    log.env = functions->componentEnvironment;
    log.name = instanceName ? instanceName : "?";
    how.log = &log;
    how.function = "fmi2Instantiate";
    if (!instanceName || instanceName[0] == '\0') {
        layer_log_error(&log, "fmi2Instantiate: missing instanceName");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        layer_log_error(&log, "fmi2Instantiate: unknown fmuType %d", (int)fmuType);
        return NULL;
    }
    how.type = fmuType == fmi2ModelExchange ? INTERFACE_ME : INTERFACE_CS;
    how.fmi_version = 2;
    how.token = fmuGUID;
    how.resource_location = fmuResourceLocation;
    how.format = &start_format;
    how.logging_on = loggingOn;
    /* The standard asks for the environment's memory functions; fall back to the C library
     * only if it provides neither. */
    if (functions->allocateMemory && functions->freeMemory) {
        how.allocate = functions->allocateMemory;
        how.release = functions->freeMemory;
    } else if (!functions->allocateMemory && !functions->freeMemory) {
        how.allocate = calloc;
        how.release = free;
    } else {
        layer_log_error(&log, "fmi2Instantiate: allocateMemory and freeMemory must be given "
                               "together");
        return NULL;
    }
    return layer_instantiate(&how);
}

void fmi2FreeInstance(fmi2Component c)
{
    layer_free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2SetDebugLogging))
        return fmi2Error;
    return layer_set_debug_logging(c, "fmi2SetDebugLogging", loggingOn, nCategories, categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2SetupExperiment))
        return fmi2Error;
    return layer_setup(c, "fmi2SetupExperiment", toleranceDefined, tolerance, startTime,
                       stopTimeDefined, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2EnterInitializationMode))
        return fmi2Error;
    c->mode = MODE_INIT;
    c->x0_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2ExitInitializationMode))
        return fmi2Error;
    return layer_exit_initialization(c, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component comp)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2Terminate))
        return fmi2Error;
    c->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2Reset))
        return fmi2Error;
    layer_reset(c);
    return fmi2OK;
}
