/* FMI 3.0: directional and adjoint derivatives of derivatives, outputs and states with respect
 * to states and inputs, from the model's dense Jacobian (layer_partial), and the variable
 * dependencies (declared per variable in modelDescription.xml, not per element). */
#include <math.h>

#include "fmi3_layer.h"

/* Checks the references and seed; on success *n_unknown and *n_known are their scalar counts. */
static int partials_refused(Instance *c, const char *function, const fmi3ValueReference unknowns[],
                            size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                            const fmi3Float64 seed[], size_t nSeed, int adjoint,
                            fmi3Float64 sensitivity[], size_t *n_unknown, size_t *n_known)
{
    size_t i, k;
    int index;
    if ((nUnknowns > 0 && layer_null_arg(c, function, "unknowns", unknowns))
        || (nKnowns > 0 && layer_null_arg(c, function, "knowns", knowns))
        || !fmi3_count(c, function, unknowns, nUnknowns, 0, n_unknown)
        || !fmi3_count(c, function, knowns, nKnowns, 0, n_known)
        || layer_wrong_size(c, function, "nSeed", nSeed,
                            (int)(adjoint ? *n_unknown : *n_known)))
        return 1;
    if ((nSeed > 0 && layer_null_arg(c, function, "seed", seed))
        || ((adjoint ? *n_known : *n_unknown) > 0
            && layer_null_arg(c, function, "sensitivity", sensitivity)))
        return 1;
    for (i = 0; i < nKnowns; i++) {
        const Fmi3Variable *v = fmi3_variable(knowns[i]);
        VarKind kind = layer_var_kind(c, fmi3_scalar(v, 0), &index);
        if (kind != VAR_STATE && kind != VAR_INPUT) {
            layer_reject(c, "%s: known value reference %u ('%s') is neither a state nor an input",
                         function, knowns[i], v->name);
            return 1;
        }
    }
    for (i = 0; i < nUnknowns; i++) {
        const Fmi3Variable *v = fmi3_variable(unknowns[i]);
        VarKind kind = layer_var_kind(c, fmi3_scalar(v, 0), &index);
        if (kind != VAR_STATE && kind != VAR_DERIVATIVE && kind != VAR_OUTPUT) {
            layer_reject(c,
                         "%s: unknown value reference %u ('%s') is not a derivative, output or "
                         "state",
                         function, unknowns[i], v->name);
            return 1;
        }
    }
    for (k = 0; k < nSeed; k++)
        if (!isfinite(seed[k])) {
            layer_reject(c, "%s: seed %g (element %zu) is not finite", function, seed[k], k);
            return 1;
        }
    return 0;
}

/* The partial derivative of the i-th scalar of the unknowns by the j-th of the knowns. */
static double partial(const Instance *c, const fmi3ValueReference unknowns[], size_t i,
                      const fmi3ValueReference knowns[], size_t j)
{
    const Fmi3Variable *u = fmi3_variable(unknowns[0]), *k = fmi3_variable(knowns[0]);
    int ui, ki;
    VarKind unknown, known;
    while (i >= (size_t)u->count) {
        i -= (size_t)u->count;
        u = fmi3_variable(*++unknowns);
    }
    while (j >= (size_t)k->count) {
        j -= (size_t)k->count;
        k = fmi3_variable(*++knowns);
    }
    unknown = layer_var_kind(c, fmi3_scalar(u, (int)i), &ui);
    known = layer_var_kind(c, fmi3_scalar(k, (int)j), &ki);
    return layer_partial(c, unknown, ui, known, ki);
}

static fmi3Status partials(Instance *c, const char *function, const fmi3ValueReference unknowns[],
                           size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                           const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                           size_t nSensitivity, int adjoint)
{
    size_t i, j, n_unknown, n_known;
    if (partials_refused(c, function, unknowns, nUnknowns, knowns, nKnowns, seed, nSeed, adjoint,
                         sensitivity, &n_unknown, &n_known)
        || layer_wrong_size(c, function, "nSensitivity", nSensitivity,
                            (int)(adjoint ? n_known : n_unknown)))
        return fmi3Error;
    if (n_unknown == 0 && n_known == 0)
        return fmi3OK;
    if (layer_ensure_jacobian(c) != LAYER_OK)
        return fmi3Error;
    /* directional: sensitivity = J seed; adjoint: sensitivity = seed^T J */
    for (i = 0; i < nSensitivity; i++)
        sensitivity[i] = 0.0;
    for (i = 0; i < n_unknown; i++)
        for (j = 0; j < n_known; j++) {
            double d = partial(c, unknowns, i, knowns, j);
            if (adjoint)
                sensitivity[j] += seed[i] * d;
            else
                sensitivity[i] += d * seed[j];
        }
    return fmi3OK;
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3GetDirectionalDerivative))
        return fmi3Error;
    return partials(c, "fmi3GetDirectionalDerivative", unknowns, nUnknowns, knowns, nKnowns, seed,
                    nSeed, sensitivity, nSensitivity, 0);
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    Instance *c = instance;
    if (!ALLOWED(c, fmi3GetAdjointDerivative))
        return fmi3Error;
    return partials(c, "fmi3GetAdjointDerivative", unknowns, nUnknowns, knowns, nKnowns, seed,
                    nSeed, sensitivity, nSensitivity, 1);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    Instance *c = instance;
    (void)valueReference;
    (void)nDependencies;
    if (!ALLOWED(c, fmi3GetNumberOfVariableDependencies))
        return fmi3Error;
    return layer_reject(c, "fmi3GetNumberOfVariableDependencies: not provided "
                           "(providesPerElementDependencies is false; see <ModelStructure>)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    Instance *c = instance;
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    if (!ALLOWED(c, fmi3GetVariableDependencies))
        return fmi3Error;
    return layer_reject(c, "fmi3GetVariableDependencies: not provided "
                           "(providesPerElementDependencies is false; see <ModelStructure>)");
}
