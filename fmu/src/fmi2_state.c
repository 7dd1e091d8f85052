/* FMI 2.0: FMU state snapshots and their serialisation (layer_state.c). */
#include "fmi2_layer.h"

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2GetFMUstate))
        return fmi2Error;
    return layer_get_state(c, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2SetFMUstate))
        return fmi2Error;
    return layer_set_state(c, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2FreeFMUstate))
        return fmi2Error;
    return layer_free_state(c, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2SerializedFMUstateSize))
        return fmi2Error;
    return layer_serialized_size(c, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2SerializeFMUstate))
        return fmi2Error;
    return layer_serialize(c, "fmi2SerializeFMUstate", FMUstate, serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2DeSerializeFMUstate))
        return fmi2Error;
    return layer_deserialize(c, "fmi2DeSerializeFMUstate", serializedState, size, FMUstate);
}
