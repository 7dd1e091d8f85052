"""Causalisation: pymoca's residual model ``F(x, der(x), z, u, p) = 0`` -> an explicit ODE.

pymoca does not produce an ODE, so :func:`causalise` makes one:

1. the Jacobian of the residual with respect to the unknowns ``[der(x); z]`` is permuted to
   block-triangular form (Dulmage-Mendelsohn, casadi ``Sparsity.btf``);
2. each diagonal block is solved for its unknowns, in dependency order. Every block must be
   affine in its own unknowns (true for this arm: the largest block is the 3x3 mass-matrix
   system ``H der(omega) = ...``); a block that is not gets a :class:`ModelicaError` naming
   its equations;
3. dependent parameters (bindings such as ``b = 0.9*l0`` inside components, protected
   aliases, the defaults record ``data``) are substituted until only the model's top-level
   public parameters remain. Those with a literal value, or bound to a constant
   (``L = data.L``), are free; those bound to an expression of other parameters
   (``l0 = f(theta0)``) stay FMU parameters too, "bound": settable, and computed from the
   others while the host has not set them (``bound_defaults`` of ``fmu/src/model_interface.h``).

The result, a :class:`CausalModel` in casadi SX, is what :mod:`.codegen` writes as C.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .frontend import ModelicaError, declaration_descriptions, is_public, top_symbol


@dataclass
class CausalModel:
    """Explicit ODE ``der(x) = f(x, u, p)``, outputs ``y = g(x, u, p)``, ``x0 = h(p)`` in SX.

    ``p[bound]`` are the bound parameters; ``bound_defaults`` (a function of all of p) their
    bindings, and ``computed_from`` names the parameters each binding uses directly.
    """

    x: ca.SX
    u: ca.SX
    p: ca.SX
    xdot: ca.SX
    y: ca.SX
    x0: ca.SX
    state_names: list[str]
    input_names: list[str]
    output_names: list[str]
    parameter_names: list[str]
    parameter_values: list[float]
    input_start: list[float]
    units: dict[str, str | None]
    descriptions: dict[str, str]
    n_blocks: int
    largest_block: int
    bound: list[int] = field(default_factory=list)
    bound_defaults: ca.SX = field(default_factory=ca.SX)
    computed_from: dict[str, tuple[str, ...]] = field(default_factory=dict)
    # declared min/max of inputs and parameters (Modelica attributes), None where unbounded
    bounds: dict[str, tuple[float | None, float | None]] = field(default_factory=dict)


def _limits(value, n: int) -> list[float | None]:
    """A min or max attribute as n numbers, None where it is infinite or not a constant."""
    arr = _numeric(value) if value is not None else None
    if arr is None:
        return [None] * n
    arr = np.broadcast_to(np.asarray(arr, dtype=float).ravel(), (n,)) if np.size(arr) in (1, n) else [np.inf] * n
    return [float(a) if np.isfinite(a) else None for a in arr]


def _scalar_names(name: str, shape: tuple[int, int]) -> list[str]:
    """FMI scalar names in casadi's column-major element order."""
    rows, cols = shape
    if rows * cols == 1:
        return [name]
    if cols == 1:
        return [f"{name}[{i + 1}]" for i in range(rows)]
    return [f"{name}[{i + 1},{j + 1}]" for j in range(cols) for i in range(rows)]


def _numeric(value) -> np.ndarray | None:
    """The value as numbers, or None if it is symbolic (an expression of other variables)."""
    if isinstance(value, ca.MX):
        if value.is_constant():
            return np.array(ca.evalf(value)).ravel(order="F")
        return None
    if isinstance(value, (list, tuple)):  # pymoca: array bindings element by element
        parts = [_numeric(e) for e in value]
        return None if any(p is None for p in parts) else np.concatenate(parts)
    arr = np.atleast_1d(np.asarray(value, dtype=float)).ravel()
    return None if np.any(np.isnan(arr)) else arr


def _as_mx(value, symbol: ca.MX) -> ca.MX | None:
    """A binding as one MX of the symbol's shape (None if it has none)."""
    if isinstance(value, ca.MX):
        return value
    if isinstance(value, (list, tuple)):
        return ca.reshape(ca.vertcat(*[ca.MX(e) for e in value]), *symbol.shape)
    numeric = _numeric(value)
    if numeric is None:
        return None
    return ca.MX(ca.DM(np.broadcast_to(numeric, (symbol.numel(),)).reshape(symbol.shape, order="F")))


def causalise(model, tree, model_name: str, state_rename: dict[str, str] | None = None) -> CausalModel:
    """Turn pymoca's residual model into an explicit ODE with outputs (see module docstring)."""
    state_rename = state_rename or {}
    states = list(model.states)
    ders = list(model.der_states)
    algs = list(model.alg_states)
    inputs = list(model.inputs)
    params = list(model.parameters)

    # FMU parameters: public top-level declarations, free (a literal value) or bound (an
    # expression). Everything else (component parameters, protected aliases) is substituted.
    descriptions = declaration_descriptions(tree, model_name)
    fmu_params, dependent = [], []  # (variable, its literal value or None when bound)
    for v in params:
        name = v.symbol.name()
        top = top_symbol(tree, model_name, name)
        if "." not in name and top is not None and is_public(top):
            if _as_mx(v.value, v.symbol) is None:
                raise ModelicaError(f"{model_name}: parameter {name} has no value")
            fmu_params.append((v, _numeric(v.value)))
        else:
            dependent.append(v)

    mx_in = [v.symbol for v in states + ders + algs + inputs]
    mx_p = [v.symbol for v, _ in fmu_params]
    mx_p_dep = [v.symbol for v in dependent]
    dep_values = []
    for v in dependent:
        value = _as_mx(v.value, v.symbol)
        if value is None:
            raise ModelicaError(f"parameter {v.symbol.name()} has no value")
        dep_values.append(value)
    # resolve chains of dependent parameters (alias of alias of ...) by repeated substitution
    dep_all = ca.veccat(*mx_p_dep) if mx_p_dep else ca.MX()
    for _ in range(len(dependent) + 1):
        if not mx_p_dep or not ca.depends_on(ca.veccat(*dep_values), dep_all):
            break
        dep_values = ca.substitute(dep_values, mx_p_dep, dep_values)
    else:
        raise ModelicaError(f"{model_name}: cyclic parameter bindings")
    residual = ca.veccat(*model.equations)
    residual = ca.substitute([residual], mx_p_dep, dep_values)[0]

    # to SX, scalar by scalar
    f_mx = ca.Function("F", [ca.veccat(*mx_in), ca.veccat(*mx_p)], [residual])
    f_sx = f_mx.expand()
    nx = sum(v.symbol.numel() for v in states)
    nz = sum(v.symbol.numel() for v in algs)
    nu = sum(v.symbol.numel() for v in inputs)
    n_p = sum(v.symbol.numel() for v, _ in fmu_params)
    x = ca.SX.sym("x", nx)
    dx = ca.SX.sym("dx", nx)
    z = ca.SX.sym("z", nz)
    u = ca.SX.sym("u", nu)
    p = ca.SX.sym("p", n_p)
    r = f_sx(ca.vertcat(x, dx, z, u), p)
    unknowns = ca.vertcat(dx, z)
    n = unknowns.numel()
    if r.numel() != n:
        raise ModelicaError(f"{model_name}: {r.numel()} scalar equations for {n} unknowns")

    z_names = [s for v in algs for s in _scalar_names(v.symbol.name(), v.symbol.shape)]
    unknown_names = [f"der({s})" for v in states for s in _scalar_names(v.symbol.name(), v.symbol.shape)] + z_names
    eq_text = [str(e) for eq in model.equations for e in _scalar_exprs(eq)]

    try:
        solved, n_blocks, largest_block = _solve_blocks(r, unknowns, unknown_names, eq_text)
    except ModelicaError as exc:
        raise ModelicaError(f"{model_name}: {exc}") from None
    xdot = solved[:nx]
    zsol = solved[nx:]

    # outputs: top-level output declarations, element by element
    output_names, y_elems = [], []
    z_index = {name: i for i, name in enumerate(z_names)}
    for out in model.outputs:
        var = next(v for v in algs + states if v.symbol.name() == out)
        rows, cols = var.symbol.shape
        elems = _scalar_names(out, var.symbol.shape)
        # matrices are listed row by row (J[1,1], J[1,2], ...), as a reader expects
        for s in [elems[j * rows + i] for i in range(rows) for j in range(cols)]:
            output_names.append(s)
            y_elems.append(zsol[z_index[s]])
    y = ca.vertcat(*y_elems)

    # initial state from start attributes (may reference parameters)
    x0_parts = []
    for v in states:
        start = v.start
        if isinstance(start, ca.MX):
            start = ca.substitute([start], mx_p_dep, dep_values)[0]
            f0 = ca.Function("x0", [ca.veccat(*mx_p)], [ca.vec(start)]).expand()
            x0_parts.append(f0(p))
        else:
            arr = _numeric(start if np.size(start) > 1 else [start] * v.symbol.numel())
            x0_parts.append(ca.SX(ca.DM(arr)))
    x0 = ca.vertcat(*x0_parts)

    state_names = []
    for v in states:
        base = state_rename.get(v.symbol.name(), v.symbol.name())
        state_names += _scalar_names(base, v.symbol.shape)
    input_names = [s for v in inputs for s in _scalar_names(v.symbol.name(), v.symbol.shape)]
    input_start = []
    for v in inputs:
        arr = _numeric(v.start)
        arr = np.zeros(v.symbol.numel()) if arr is None else np.broadcast_to(arr, (v.symbol.numel(),))
        input_start += [float(a) for a in arr]
    parameter_names = [s for v, _ in fmu_params for s in _scalar_names(v.symbol.name(), v.symbol.shape)]
    bound, bound_defaults, parameter_values = _bound_parameters(
        fmu_params, mx_p, mx_p_dep, dep_values, p, parameter_names, model_name)
    deps = ca.jacobian(bound_defaults, p).sparsity() if bound else None
    computed_from = {
        parameter_names[j]: tuple(parameter_names[c] for c in range(n_p) if deps.has_nz(k, c))
        for k, j in enumerate(bound)
    }

    units: dict[str, str | None] = {}
    for v in states + algs + inputs + [fv for fv, _ in fmu_params]:
        base = state_rename.get(v.symbol.name(), v.symbol.name())
        for s in _scalar_names(base, v.symbol.shape):
            units[s] = getattr(v, "unit", None) or None
    bounds: dict[str, tuple[float | None, float | None]] = {}
    for v in inputs + [fv for fv, _ in fmu_params]:
        names = _scalar_names(v.symbol.name(), v.symbol.shape)
        for s, lo, hi in zip(names, _limits(v.min, len(names)), _limits(v.max, len(names))):
            if lo is not None or hi is not None:
                bounds[s] = (lo, hi)
    descr: dict[str, str] = {}
    for v in states + algs + inputs + [fv for fv, _ in fmu_params]:
        base = state_rename.get(v.symbol.name(), v.symbol.name())
        text = descriptions.get(v.symbol.name(), "")
        for s in _scalar_names(base, v.symbol.shape):
            descr[s] = text

    return CausalModel(
        x=x, u=u, p=p, xdot=xdot, y=y, x0=x0,
        state_names=state_names, input_names=input_names, output_names=output_names,
        parameter_names=parameter_names, parameter_values=parameter_values,
        input_start=input_start, units=units, descriptions=descr,
        n_blocks=n_blocks, largest_block=largest_block,
        bound=bound, bound_defaults=bound_defaults, computed_from=computed_from, bounds=bounds,
    )


def _bound_parameters(fmu_params, mx_p, mx_p_dep, dep_values, p: ca.SX, names: list[str],
                      model_name: str) -> tuple[list[int], ca.SX, list[float]]:
    """Indices into p of the bound parameters, their bindings as SX of p, and the start values
    of all parameters (bound ones computed from the others' literal values)."""
    bound, bindings, literal = [], [], []
    offset = 0
    for v, value in fmu_params:
        n = v.symbol.numel()
        if value is None:
            expr = ca.substitute([_as_mx(v.value, v.symbol)], mx_p_dep, dep_values)[0]
            f = ca.Function("bind", [ca.veccat(*mx_p)], [ca.vec(expr)]).expand()
            binding = f(p)
            if not ca.depends_on(binding, p):
                # bound to a constant (L = data.L, the defaults record): a free parameter
                literal += [float(a) for a in np.array(ca.evalf(binding)).ravel()]
                offset += n
                continue
            bound += range(offset, offset + n)
            bindings.append(binding)
            literal += [np.nan] * n
        else:
            literal += [float(a) for a in np.broadcast_to(value, (n,))]
        offset += n
    if not bound:
        return [], ca.SX(), literal
    defaults = ca.vertcat(*bindings)
    # A binding may use another bound parameter; Modelica forbids cycles, so check for them.
    uses = np.array(ca.DM(ca.jacobian(defaults, p[bound]).sparsity(), 1)) != 0
    placed: set[int] = set()
    while len(placed) < len(bound):
        ready = {k for k in range(len(bound)) if k not in placed
                 and all(j in placed for j in np.flatnonzero(uses[k]))}
        if not ready:
            cycle = [names[bound[k]] for k in range(len(bound)) if k not in placed]
            raise ModelicaError(f"{model_name}: cyclic parameter bindings among {', '.join(cycle)}")
        placed |= ready
    # Start values: evaluate until every chain has settled, as the FMI layer does.
    evaluate = ca.Function("bound_defaults", [p], [defaults])
    values = np.array(literal)
    for _ in range(len(bound) + 1):
        values[bound] = np.array(evaluate(values)).ravel()
    if not np.all(np.isfinite(values)):
        bad = [names[j] for j in bound if not np.isfinite(values[j])]
        raise ModelicaError(f"{model_name}: the bindings of {', '.join(bad)} give no finite default")
    return bound, defaults, [float(a) for a in values]


def _scalar_exprs(eq: ca.MX):
    """The scalar elements of an equation, in casadi's column-major order."""
    for i in range(eq.numel()):
        yield ca.vec(eq)[i]


def _solve_blocks(r: ca.SX, v: ca.SX, names: list[str], eq_text: list[str]) -> tuple[ca.SX, int, int]:
    """Solve r(v) = 0 block by block; every block must be affine in its own unknowns.

    Returns the solution, the number of blocks and the size of the largest one.
    """
    jac_sp = ca.jacobian(r, v).sparsity()  # entry (i, j): equation i contains unknown j
    nb, rowperm, colperm, rowblock, colblock, _, _ = jac_sp.btf()
    blocks = [(rowperm[rowblock[b]:rowblock[b + 1]], colperm[colblock[b]:colblock[b + 1]]) for b in range(nb)]
    n = v.numel()
    block_of_col = {c: b for b, (_, cols) in enumerate(blocks) for c in cols}
    colind, row = jac_sp.get_ccs()
    cols_of_row: dict[int, set[int]] = {i: set() for i in range(r.numel())}
    for c in range(n):
        for k in range(colind[c], colind[c + 1]):
            cols_of_row[row[k]].add(c)
    # order the blocks so that each depends only on blocks solved before it
    needs, uses = [], []
    for b, (rows, cols) in enumerate(blocks):
        used = set().union(*(cols_of_row[i] for i in rows)) - set(cols)
        uses.append(sorted(used))
        needs.append({block_of_col[c] for c in used})
    order, done = [], set()
    while len(order) < nb:
        ready = [b for b in range(nb) if b not in done and needs[b] <= done]
        if not ready:
            raise ModelicaError("equations cannot be ordered (algebraic loop across blocks)")
        for b in ready:
            order.append(b)
            done.add(b)

    solution: list[ca.SX | None] = [None] * n
    largest = 0
    for b in order:
        rows, cols = blocks[b]
        largest = max(largest, len(cols))
        rb = ca.vertcat(*[r[i] for i in rows])
        vb = ca.vertcat(*[v[c] for c in cols])
        if uses[b]:  # only the unknowns the block contains: substituting all is quadratic
            rb = ca.substitute([rb], [ca.vertcat(*[v[c] for c in uses[b]])],
                               [ca.vertcat(*[solution[c] for c in uses[b]])])[0]
        a = ca.jacobian(rb, vb)
        if ca.depends_on(a, vb):
            eqs = "\n  ".join(eq_text[i] + " = 0" for i in rows)
            unk = ", ".join(names[c] for c in cols)
            raise ModelicaError(
                f"equation block for {unk} is not affine in its unknowns; cannot solve it:\n  {eqs}"
            )
        r0 = ca.substitute([rb], [vb], [ca.SX.zeros(vb.shape)])[0]
        sol = -r0 / a if len(cols) == 1 else ca.solve(a, -r0)
        for k, c in enumerate(cols):
            solution[c] = sol[k]
    return ca.vertcat(*solution), nb, largest
