/* FMI 2.0: directional derivatives of derivatives, outputs and states with respect to states
 * and inputs, from the model's dense Jacobian (layer_partial). */
#include <math.h>

#include "fmi2_layer.h"

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    static const char *const fn = "fmi2GetDirectionalDerivative";
    Instance *c = comp;
    size_t i, j;
    int index;
    if (!ALLOWED(c, fmi2GetDirectionalDerivative))
        return fmi2Error;
    if (nUnknown == 0)
        return fmi2OK;
    if (layer_null_arg(c, fn, "vUnknown_ref", vUnknown_ref)
        || layer_null_arg(c, fn, "dvUnknown", dvUnknown))
        return fmi2Error;
    if (nKnown > 0
        && (layer_null_arg(c, fn, "vKnown_ref", vKnown_ref)
            || layer_null_arg(c, fn, "dvKnown", dvKnown)))
        return fmi2Error;
    for (j = 0; j < nKnown; j++) {
        VarKind kind = layer_var_kind(c, vKnown_ref[j], &index);
        if (kind != VAR_STATE && kind != VAR_INPUT)
            return layer_reject(c,
                                "%s: known value reference %u ('%s') is neither a state nor an "
                                "input",
                                fn, vKnown_ref[j], layer_var_name(vKnown_ref[j]));
        if (!isfinite(dvKnown[j]))
            return layer_reject(c, "%s: seed %g for '%s' is not finite", fn, dvKnown[j],
                                layer_var_name(vKnown_ref[j]));
    }
    for (i = 0; i < nUnknown; i++) {
        VarKind kind = layer_var_kind(c, vUnknown_ref[i], &index);
        if (kind != VAR_STATE && kind != VAR_DERIVATIVE && kind != VAR_OUTPUT)
            return layer_reject(c,
                                "%s: unknown value reference %u ('%s') is not a derivative, output "
                                "or state",
                                fn, vUnknown_ref[i], layer_var_name(vUnknown_ref[i]));
    }
    if (layer_ensure_jacobian(c) != fmi2OK)
        return fmi2Error;
    for (i = 0; i < nUnknown; i++) {
        VarKind kind = layer_var_kind(c, vUnknown_ref[i], &index);
        double sum = 0.0;
        for (j = 0; j < nKnown; j++) {
            int col;
            VarKind known = layer_var_kind(c, vKnown_ref[j], &col);
            sum += layer_partial(c, kind, index, known, col) * dvKnown[j];
        }
        dvUnknown[i] = sum;
    }
    return fmi2OK;
}
