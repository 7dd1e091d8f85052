/* FMU state: in-memory snapshots and their serialisation, the same for both versions (a
 * serialized state holds the instance's data and fits any binary of the same GUID and sizes). */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "layer.h"

/* In-memory FMU state. */
#define SNAPSHOT_MAGIC 0x534E4150u /* "SNAP" */
typedef struct {
    uint32_t magic;
    Mode mode;
    int stop_defined;
    double time, tolerance, h, stop_time;
    double values[]; /* Instance.values: x | u | p | udot | u_ref | t_ref | p_set | run */
} Snapshot;

/* Serialized FMU state: native-endian header of uint32 then doubles. Buffers only travel
 * between instances of the same binary, so native byte order is sufficient. */
#define SERIAL_MAGIC 0x52414653u /* "RAFS" */
/* 2: inputs carry their derivative and its reference point; bound parameters their marks
 * 3: the integrator's own trajectory for dense output (Instance.run) */
#define SERIAL_VERSION 3u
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

/* Value i of a state is a mark, 0 or 1: a bound parameter's, or the run's RUN_CARRY. */
static int is_mark(const Instance *c, size_t i)
{
    size_t marks = (size_t)(c->p_set - c->values), run = (size_t)(c->run - c->values);
    return (i >= marks && i < marks + FMU_N_BOUND) || i == run + RUN_CARRY;
}

static int valid_mode(uint32_t mode)
{
    return mode != 0 && (mode & (mode - 1)) == 0 && (mode & MODES_ALL) == mode;
}

static Snapshot *snapshot_or_null(const Instance *c, const char *function, void *state)
{
    Snapshot *s = state;
    if (!s) {
        layer_reject(c, "%s: the FMU state must not be NULL", function);
        return NULL;
    }
    if (s->magic != SNAPSHOT_MAGIC) {
        layer_reject(c,
                     "%s: FMU state was not created by this FMU (getting or deserializing a state) "
                     "or has been freed",
                     function);
        return NULL;
    }
    return s;
}

/* Reuses *state if the caller passes one back, as the standard allows. */
static Snapshot *obtain_snapshot(Instance *c, const char *function, void **state)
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

Status layer_get_state(Instance *c, const char *function, void **FMUstate)
{
    Snapshot *s;
    if (layer_null_arg(c, function, "FMUstate", FMUstate))
        return LAYER_ERROR;
    s = obtain_snapshot(c, function, FMUstate);
    if (!s)
        return LAYER_ERROR;
    s->mode = c->mode;
    s->time = c->time;
    s->tolerance = c->tolerance;
    s->h = c->h;
    s->stop_defined = c->stop_defined;
    s->stop_time = c->stop_time;
    memcpy(s->values, c->values, n_state_values(c) * sizeof(double));
    return LAYER_OK;
}

Status layer_set_state(Instance *c, const char *function, void *FMUstate)
{
    const Snapshot *s;
    s = snapshot_or_null(c, function, FMUstate);
    if (!s)
        return LAYER_ERROR;
    if ((c->type == INTERFACE_ME && s->mode == MODE_STEP_COMPLETE)
        || (c->type == INTERFACE_CS && (s->mode & (MODE_EVENT | MODE_CONTINUOUS))))
        return layer_reject(c, "%s: state '%s' does not exist for this interface type",
                            function, layer_mode_name(c, s->mode));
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
    return LAYER_OK;
}

Status layer_free_state(Instance *c, const char *function, void **FMUstate)
{
    Snapshot *s;
    if (!FMUstate || !*FMUstate)
        return LAYER_OK;
    s = snapshot_or_null(c, function, *FMUstate);
    if (!s)
        return LAYER_ERROR;
    s->magic = 0; /* so that a dangling use is caught while the memory is still mapped */
    c->free_memory(s);
    *FMUstate = NULL;
    return LAYER_OK;
}

Status layer_serialized_size(Instance *c, const char *function, void *FMUstate, size_t *size)
{
    if (!snapshot_or_null(c, function, FMUstate)
        || layer_null_arg(c, function, "size", size))
        return LAYER_ERROR;
    *size = serialized_size(c);
    return LAYER_OK;
}

Status layer_serialize(Instance *c, const char *function, void *FMUstate, char *serializedState,
                       size_t size)
{
    const Snapshot *s;
    uint32_t header[SERIAL_HEADER_WORDS];
    double scalars[SERIAL_DOUBLES];
    char *out = serializedState;
    s = snapshot_or_null(c, function, FMUstate);
    if (!s || layer_null_arg(c, function, "serializedState", serializedState))
        return LAYER_ERROR;
    if (size < serialized_size(c))
        return layer_reject(c, "%s: buffer of %zu bytes, %zu needed", function, size,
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
    return LAYER_OK;
}

Status layer_deserialize(Instance *c, const char *function, const char *serializedState,
                         size_t size, void **FMUstate)
{
    Snapshot *s;
    uint32_t header[SERIAL_HEADER_WORDS];
    double scalars[SERIAL_DOUBLES];
    const char *in = serializedState;
    size_t i;
    if (layer_null_arg(c, function, "serializedState", serializedState)
        || layer_null_arg(c, function, "FMUstate", FMUstate))
        return LAYER_ERROR;
    /* The header first, so that a buffer of another layer version or FMU says so. */
    if (size >= sizeof header)
        memcpy(header, in, sizeof header);
    if (size < sizeof header || header[0] != SERIAL_MAGIC)
        return layer_reject(c, "%s: not a serialized state of this FMU layer (magic mismatch)",
                            function);
    if (header[1] != SERIAL_VERSION)
        return layer_reject(c,
                            "%s: state of layer version %u, this FMU reads version %u only",
                            function, (unsigned)header[1], (unsigned)SERIAL_VERSION);
    if (header[2] != guid_hash() || header[3] != (uint32_t)c->nx || header[4] != (uint32_t)c->nu
        || header[5] != (uint32_t)c->np)
        return layer_reject(c, "%s: state was serialized by a different FMU", function);
    if (size != serialized_size(c))
        return layer_reject(c,
                            "%s: %zu bytes given, a state of this FMU has %zu", function, size,
                            serialized_size(c));
    if (!valid_mode(header[6]) || header[7] > 1)
        return layer_reject(c, "%s: corrupt state header", function);
    memcpy(scalars, in + sizeof header, sizeof scalars);
    for (i = 0; i < SERIAL_DOUBLES; i++)
        if (!isfinite(scalars[i]))
            return layer_reject(c, "%s: corrupt state (non-finite time data)",
                                function);
    for (i = 0; i < n_state_values(c); i++) {
        double v;
        memcpy(&v, in + sizeof header + sizeof scalars + i * sizeof v, sizeof v);
        if (!isfinite(v) || (is_mark(c, i) && v != 0.0 && v != 1.0)
            || (i == (size_t)(c->run - c->values) + RUN_H_OLD && v < 0.0))
            return layer_reject(c, "%s: corrupt state (value %zu is %g)", function, i,
                                v);
    }
    s = obtain_snapshot(c, function, FMUstate);
    if (!s)
        return LAYER_ERROR;
    s->mode = (Mode)header[6];
    s->stop_defined = (int)header[7];
    s->time = scalars[0];
    s->tolerance = scalars[1];
    s->h = scalars[2];
    s->stop_time = scalars[3];
    memcpy(s->values, in + sizeof header + sizeof scalars, n_state_values(c) * sizeof(double));
    return LAYER_OK;
}

