/* FMI 3.0: FMU state snapshots and their serialisation (layer_state.c). */
#include "fmi3_layer.h"

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3GetFMUState))
        return fmi3Error;
    return layer_get_state(c, "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3SetFMUState))
        return fmi3Error;
    return layer_set_state(c, "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3FreeFMUState))
        return fmi3Error;
    return layer_free_state(c, "fmi3FreeFMUState", FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3SerializedFMUStateSize))
        return fmi3Error;
    return layer_serialized_size(c, "fmi3SerializedFMUStateSize", FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3SerializeFMUState))
        return fmi3Error;
    return layer_serialize(c, "fmi3SerializeFMUState", FMUState, (char *)serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3DeserializeFMUState))
        return fmi3Error;
    return layer_deserialize(c, "fmi3DeserializeFMUState", (const char *)serializedState, size,
                             FMUState);
}
