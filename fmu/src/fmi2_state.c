/* FMU state: in-memory snapshots (fmi2Get/SetFMUstate) and their serialisation. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "fmi2_instance.h"

/* In-memory FMU state. */
#define SNAPSHOT_MAGIC 0x534E4150u /* "SNAP" */
typedef struct {
    uint32_t magic;
    Mode mode;
    fmi2Boolean stop_defined;
    double time, tolerance, h, stop_time;
    double values[]; /* Instance.values: x | u | p | udot | u_ref | t_ref | p_set */
} Snapshot;

/* Serialized FMU state: native-endian header of uint32 then doubles. Buffers only travel
 * between instances of the same binary, so native byte order is sufficient. */
#define SERIAL_MAGIC 0x52414653u /* "RAFS" */
/* 2: inputs carry their derivative and its reference point; bound parameters their marks */
#define SERIAL_VERSION 2u
#define SERIAL_HEADER_WORDS 8
#define SERIAL_DOUBLES 4 /* time, tolerance, h, stop_time */

static size_t n_state_values(const Instance *c)
{
    return c->n_values;
}

static size_t serialized_size(const Instance *c)
{
    return SERIAL_HEADER_WORDS * sizeof(uint32_t)
           + (SERIAL_DOUBLES + n_state_values(c)) * sizeof(double);
}

/* FNV-1a of the GUID: a serialized state only fits a binary with the same GUID. */
static uint32_t guid_hash(void)
{
    const unsigned char *s = (const unsigned char *)FMU_GUID;
    uint32_t hash = 2166136261u;
    while (*s)
        hash = (hash ^ *s++) * 16777619u;
    return hash;
}

static int valid_mode(uint32_t mode)
{
    return mode != 0 && (mode & (mode - 1)) == 0 && (mode & MODES_ALL) == mode;
}

static Snapshot *snapshot_or_null(const Instance *c, const char *function, fmi2FMUstate state)
{
    Snapshot *s = state;
    if (!s) {
        layer_reject(c, "%s: FMUstate must not be NULL", function);
        return NULL;
    }
    if (s->magic != SNAPSHOT_MAGIC) {
        layer_reject(c,
                     "%s: FMUstate was not created by fmi2GetFMUstate/fmi2DeSerializeFMUstate "
                     "of this FMU or has been freed",
                     function);
        return NULL;
    }
    return s;
}

/* Reuses *state if the caller passes one back, as the standard allows. */
static Snapshot *obtain_snapshot(Instance *c, const char *function, fmi2FMUstate *state)
{
    Snapshot *s;
    if (*state)
        return snapshot_or_null(c, function, *state);
    s = c->allocate_memory(1, sizeof(Snapshot) + n_state_values(c) * sizeof(double));
    if (!s) {
        layer_reject(c, "%s: out of memory", function);
        return NULL;
    }
    s->magic = SNAPSHOT_MAGIC;
    *state = s;
    return s;
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    Instance *c = comp;
    Snapshot *s;
    if (!ALLOWED(c, fmi2GetFMUstate))
        return fmi2Error;
    if (layer_null_arg(c, "fmi2GetFMUstate", "FMUstate", FMUstate))
        return fmi2Error;
    s = obtain_snapshot(c, "fmi2GetFMUstate", FMUstate);
    if (!s)
        return fmi2Error;
    s->mode = c->mode;
    s->time = c->time;
    s->tolerance = c->tolerance;
    s->h = c->h;
    s->stop_defined = c->stop_defined;
    s->stop_time = c->stop_time;
    memcpy(s->values, c->values, n_state_values(c) * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate)
{
    Instance *c = comp;
    const Snapshot *s;
    if (!ALLOWED(c, fmi2SetFMUstate))
        return fmi2Error;
    s = snapshot_or_null(c, "fmi2SetFMUstate", FMUstate);
    if (!s)
        return fmi2Error;
    if ((c->type == fmi2ModelExchange && s->mode == MODE_STEP_COMPLETE)
        || (c->type == fmi2CoSimulation && (s->mode & (MODE_EVENT | MODE_CONTINUOUS))))
        return layer_reject(c, "fmi2SetFMUstate: state '%s' does not exist for this interface type",
                            layer_mode_name(s->mode));
    c->mode = s->mode;
    c->time = s->time;
    c->tolerance = s->tolerance;
    c->h = s->h;
    c->stop_defined = s->stop_defined;
    c->stop_time = s->stop_time;
    memcpy(c->values, s->values, n_state_values(c) * sizeof(double));
    c->x0_valid = 0;
    c->bound_valid = 0; /* the snapshot may predate the last recomputation */
    layer_invalidate(c);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    Instance *c = comp;
    Snapshot *s;
    if (!ALLOWED(c, fmi2FreeFMUstate))
        return fmi2Error;
    if (!FMUstate || !*FMUstate)
        return fmi2OK;
    s = snapshot_or_null(c, "fmi2FreeFMUstate", *FMUstate);
    if (!s)
        return fmi2Error;
    s->magic = 0; /* so that a dangling use is caught while the memory is still mapped */
    c->free_memory(s);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size)
{
    Instance *c = comp;
    if (!ALLOWED(c, fmi2SerializedFMUstateSize))
        return fmi2Error;
    if (!snapshot_or_null(c, "fmi2SerializedFMUstateSize", FMUstate)
        || layer_null_arg(c, "fmi2SerializedFMUstateSize", "size", size))
        return fmi2Error;
    *size = serialized_size(c);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    Instance *c = comp;
    const Snapshot *s;
    uint32_t header[SERIAL_HEADER_WORDS];
    double scalars[SERIAL_DOUBLES];
    char *out = serializedState;
    if (!ALLOWED(c, fmi2SerializeFMUstate))
        return fmi2Error;
    s = snapshot_or_null(c, "fmi2SerializeFMUstate", FMUstate);
    if (!s || layer_null_arg(c, "fmi2SerializeFMUstate", "serializedState", serializedState))
        return fmi2Error;
    if (size < serialized_size(c))
        return layer_reject(c, "fmi2SerializeFMUstate: buffer of %zu bytes, %zu needed", size,
                            serialized_size(c));
    header[0] = SERIAL_MAGIC;
    header[1] = SERIAL_VERSION;
    header[2] = guid_hash();
    header[3] = (uint32_t)c->nx;
    header[4] = (uint32_t)c->nu;
    header[5] = (uint32_t)c->np;
    header[6] = (uint32_t)s->mode;
    header[7] = (uint32_t)s->stop_defined;
    scalars[0] = s->time;
    scalars[1] = s->tolerance;
    scalars[2] = s->h;
    scalars[3] = s->stop_time;
    memcpy(out, header, sizeof header);
    memcpy(out + sizeof header, scalars, sizeof scalars);
    memcpy(out + sizeof header + sizeof scalars, s->values, n_state_values(c) * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    Instance *c = comp;
    Snapshot *s;
    uint32_t header[SERIAL_HEADER_WORDS];
    double scalars[SERIAL_DOUBLES];
    const char *in = serializedState;
    size_t i;
    if (!ALLOWED(c, fmi2DeSerializeFMUstate))
        return fmi2Error;
    if (layer_null_arg(c, "fmi2DeSerializeFMUstate", "serializedState", serializedState)
        || layer_null_arg(c, "fmi2DeSerializeFMUstate", "FMUstate", FMUstate))
        return fmi2Error;
    /* The header first, so that a buffer of another layer version or FMU says so. */
    if (size >= sizeof header)
        memcpy(header, in, sizeof header);
    if (size < sizeof header || header[0] != SERIAL_MAGIC)
        return layer_reject(c, "fmi2DeSerializeFMUstate: not a serialized state of this FMU layer "
                               "(magic mismatch)");
    if (header[1] != SERIAL_VERSION)
        return layer_reject(c,
                            "fmi2DeSerializeFMUstate: state of layer version %u, this FMU reads "
                            "version %u only",
                            (unsigned)header[1], (unsigned)SERIAL_VERSION);
    if (header[2] != guid_hash() || header[3] != (uint32_t)c->nx || header[4] != (uint32_t)c->nu
        || header[5] != (uint32_t)c->np)
        return layer_reject(c, "fmi2DeSerializeFMUstate: state was serialized by a different FMU");
    if (size != serialized_size(c))
        return layer_reject(c,
                            "fmi2DeSerializeFMUstate: %zu bytes given, a state of this FMU has "
                            "%zu",
                            size, serialized_size(c));
    if (!valid_mode(header[6]) || header[7] > 1)
        return layer_reject(c, "fmi2DeSerializeFMUstate: corrupt state header");
    memcpy(scalars, in + sizeof header, sizeof scalars);
    for (i = 0; i < SERIAL_DOUBLES; i++)
        if (!isfinite(scalars[i]))
            return layer_reject(c, "fmi2DeSerializeFMUstate: corrupt state (non-finite time data)");
    for (i = 0; i < n_state_values(c); i++) {
        double v;
        memcpy(&v, in + sizeof header + sizeof scalars + i * sizeof v, sizeof v);
        /* the marks of bound parameters (last) are 0 or 1 */
        if (!isfinite(v) || (i + FMU_N_BOUND >= n_state_values(c) && v != 0.0 && v != 1.0))
            return layer_reject(c, "fmi2DeSerializeFMUstate: corrupt state (value %zu is %g)", i,
                                v);
    }
    s = obtain_snapshot(c, "fmi2DeSerializeFMUstate", FMUstate);
    if (!s)
        return fmi2Error;
    s->mode = (Mode)header[6];
    s->stop_defined = (fmi2Boolean)header[7];
    s->time = scalars[0];
    s->tolerance = scalars[1];
    s->h = scalars[2];
    s->stop_time = scalars[3];
    memcpy(s->values, in + sizeof header + sizeof scalars, n_state_values(c) * sizeof(double));
    return fmi2OK;
}

