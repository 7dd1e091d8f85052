"""Modelica -> causal ODE -> C: the front half of the FMU build.

pymoca flattens the acausal Modelica model into a residual form
``F(x, der(x), z, u, p) = 0`` (CasADi expressions). It does not produce an ODE, so this
module causalises it:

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

The result is turned into dependency-free C by casadi's ``CodeGenerator`` (right-hand side,
outputs, their dense Jacobian for directional derivatives, and the initial state), plus a
small glue file implementing ``fmu/src/model_interface.h``.

One module of about 730 lines on purpose: the front end's pymoca workarounds and the
causalisation steps below work on the same parsed tree and flattened symbols, in this order;
split, each part would need the others (and the build's fingerprint in pipeline.py, which
hashes this file by name, would have to list the new one).
"""

from __future__ import annotations

import hashlib
import logging
import os
import re
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from .fmu_spec import FmuSpec, FmuVariable


class ModelicaError(Exception):
    """The Modelica source cannot be compiled into an ODE; the message says where and why."""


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


# ---------------------------------------------------------------- pymoca front end


def _parse_tree(model_dir: Path):
    """Parse every .mo file under model_dir into one pymoca tree, naming the file on error."""
    from pymoca import parser  # slow import (antlr), only when compiling

    tree = None
    signals: dict[str, str] = {}
    files = sorted(model_dir.rglob("*.mo"))
    if not files:
        raise ModelicaError(f"{model_dir}: no Modelica (.mo) files found")
    for path in files:
        text = path.read_text(encoding="utf-8")
        signals.update(_signal_connectors(text))
        try:
            parsed = _parse_quietly(parser, text)
        except ModelicaError as exc:
            raise ModelicaError(f"{path}: {exc}") from None
        except Exception as exc:  # pymoca raises bare exceptions of many kinds
            raise ModelicaError(f"{path}: cannot parse: {exc}") from None
        if tree is None:
            tree = parsed
        else:
            tree.extend(parsed)
    _signals_as_reals(tree, signals)
    _alias_modifiers(tree)
    return tree


# pymoca 0.12 drops the prefix of a short class definition (`connector RealInput = input
# Real`) and loses every component of such a connector type when it flattens. Components
# of these Modelica.Blocks-style signal connectors are therefore declared to pymoca as the
# plain `input Real` / `output Real` they stand for; a connect() between them becomes the
# equation it means.
_SIGNAL_CONNECTOR = re.compile(r"\bconnector\s+(\w+)\s*=\s*(input|output)\s+Real\b")
_WITHIN = re.compile(r"^\s*within\s+([\w.]*)\s*;", re.MULTILINE)


def _signal_connectors(text: str) -> dict[str, str]:
    """Qualified name -> 'input' or 'output' for each `connector X = input/output Real` in text."""
    within = _WITHIN.search(text)
    package = within.group(1) + "." if within and within.group(1) else ""
    return {package + m.group(1): m.group(2) for m in _SIGNAL_CONNECTOR.finditer(text)}


def _signals_as_reals(tree, signals: dict[str, str]) -> None:
    from pymoca import ast

    def classes(node):
        for cls in node.classes.values():
            yield cls
            yield from classes(cls)

    for cls in classes(tree):
        for sym in cls.symbols.values():
            name = ".".join(sym.type.to_tuple())
            for qualified, causality in signals.items():
                if qualified == name or qualified.endswith("." + name):
                    sym.type = ast.ComponentRef(name="Real")
                    if causality not in sym.prefixes:
                        sym.prefixes = [*sym.prefixes, causality]
                    break


# pymoca 0.12 flattens two kinds of component modifiers wrongly: a value that names a
# parameter of the enclosing class is looked up in the component's own scope when the
# component has one of that name too (`arm(L = L)` binds arm.L to itself), and a value that
# is an array element loses its index (`muscle1(l0 = l0[1])` binds the whole array). A
# declaration binding in the enclosing class is flattened right, so each such modifier value
# is moved into a protected alias parameter there (`_arm_L = L`, `_muscle1_l0 = 1*l0[1]`:
# `1*` keeps the index) and the modifier names the alias, which exists nowhere else.


def _alias_modifiers(tree) -> None:
    from pymoca import ast, parser

    def classes(node):
        for cls in node.classes.values():
            yield cls
            yield from classes(cls)

    def names_in(cls) -> set[str]:
        """Element names of cls, inherited ones included."""
        out = set(cls.symbols)
        for ext in getattr(cls, "extends", []):
            try:
                out |= names_in(_find_class(tree, ".".join(p.name for p in _cref_parts(ext.component))))
            except (KeyError, AttributeError):
                pass
        return out

    for cls in list(classes(tree)):
        for sym in list(cls.symbols.values()):
            try:
                component_class = _find_class(tree, ".".join(p.name for p in _cref_parts(sym.type)))
            except (KeyError, AttributeError):
                continue  # a built-in type
            inside = names_in(component_class)
            for arg in sym.class_modification.arguments if sym.class_modification else []:
                mod = arg.value
                if not isinstance(mod, ast.ElementModification) or not mod.modifications:
                    continue
                value = mod.modifications[0]
                if not isinstance(value, ast.ComponentRef) or value.child or value.name not in cls.symbols:
                    continue
                index = [i for group in value.indices for i in group if i is not None]
                if not index and value.name not in inside:
                    continue
                source = cls.symbols[value.name]
                alias = f"_{sym.name}_{mod.component.name}"
                if index:
                    dims, expr = "", f"1*{value.name}[{', '.join(str(i.value) for i in index)}]"
                else:
                    shape = [d.value for group in source.dimensions for d in group if d.value is not None]
                    dims, expr = (f"[{', '.join(map(str, shape))}]" if shape else ""), value.name
                declared = parser.parse(f"model A\nprotected\n  parameter Real {alias}{dims} = {expr};\nend A;\n")
                new = declared.classes["A"].symbols[alias]
                for binding in new.class_modification.arguments:
                    binding.scope = cls
                new.order = max(s.order for s in cls.symbols.values()) + 1
                cls.symbols[alias] = new
                mod.modifications[0] = ast.ComponentRef(name=alias)


def _parse_quietly(parser, text: str):
    """Parse with antlr; turn syntax errors (which antlr only prints) into ModelicaError."""
    import antlr4
    from antlr4.error.ErrorListener import ErrorListener

    from pymoca.generated.ModelicaLexer import ModelicaLexer
    from pymoca.generated.ModelicaParser import ModelicaParser

    errors: list[str] = []

    class Collect(ErrorListener):
        def syntaxError(self, recognizer, offending, line, column, msg, e):  # noqa: N802
            errors.append(f"line {line}:{column}: {msg}")

    lexer = ModelicaLexer(antlr4.InputStream(text))
    lexer.removeErrorListeners()
    lexer.addErrorListener(Collect())
    stream = antlr4.CommonTokenStream(lexer)
    modelica = ModelicaParser(stream)
    modelica.removeErrorListeners()
    modelica.addErrorListener(Collect())
    modelica.stored_definition()
    if errors:
        raise ModelicaError("syntax error: " + "; ".join(errors[:5]))
    return parser.parse(text)


def flatten(model_dir: Path, model_name: str):
    """Flatten ``model_name`` with pymoca; returns its CasADi model and the parsed tree."""
    tree = _parse_tree(model_dir)
    logging.getLogger("pymoca").setLevel(logging.WARNING)
    try:
        model = _generate_model(tree, model_name, {"library_folders": [], "check_balanced": True})
    except Exception as exc:
        raise ModelicaError(f"{model_dir}: pymoca cannot flatten {model_name}: {exc}") from None
    return model, tree


def _generate_model(tree, model_name: str, options: dict):
    """pymoca's ``generate_model``, except that flat functions get names casadi accepts.

    pymoca 0.12 names the casadi Function of a Modelica function after its qualified name
    (``ReachingArm.Muscles.Functions.f``), which casadi 3.7 refuses ("Function name is not
    valid"): every function inside a package fails. The flat class keeps its key, by which
    calls find it; only the name given to casadi changes.
    """
    from pymoca import ast
    from pymoca.backends.casadi import generator
    from pymoca.backends.casadi._options import _merge_default_options
    from pymoca.tree import flatten as flatten_tree

    options = _merge_default_options(options)
    flat_tree = flatten_tree(tree, ast.ComponentRef.from_string(model_name))
    for cls in flat_tree.classes.values():
        if cls.type == "function":
            cls.name = cls.name.replace(".", "_")
    gen = generator.Generator(flat_tree, model_name, options)
    generator.GeneratorWalker().walk(gen, flat_tree)
    model = gen.model
    if options["check_balanced"]:
        model.check_balanced()
    model.simplify(options)
    model._post_checks()
    return model


def _find_class(tree, qualified: str):
    node = tree
    for part in qualified.split("."):
        node = node.classes[part]
    return node


def _descriptions(tree, model_name: str) -> dict[str, str]:
    """Description strings of the top-level declarations and of their components' declarations."""
    out: dict[str, str] = {}
    top = _find_class(tree, model_name)
    for name, sym in top.symbols.items():
        out[name] = sym.comment or ""
        typename = ".".join(getattr(p, "name", "") for p in _cref_parts(sym.type))
        try:
            cls = _find_class(tree, typename)
        except (KeyError, AttributeError):
            continue
        for sub, subsym in cls.symbols.items():
            out[f"{name}.{sub}"] = subsym.comment or ""
    return out


def _cref_parts(cref):
    while cref is not None and getattr(cref, "name", None):
        yield cref
        cref = cref.child[0] if getattr(cref, "child", None) else None


# ---------------------------------------------------------------- causalisation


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
    descriptions = _descriptions(tree, model_name)
    fmu_params, dependent = [], []  # (variable, its literal value or None when bound)
    for v in params:
        name = v.symbol.name()
        top = _top_symbol(tree, model_name, name)
        if "." not in name and top is not None and _is_public(top):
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


def _top_symbol(tree, model_name: str, name: str):
    """The declaration of ``name`` in the model class itself, or None."""
    try:
        return _find_class(tree, model_name).symbols.get(name)
    except KeyError:
        return None


def _is_public(sym) -> bool:
    return str(getattr(sym, "visibility", "")).lower().endswith("public")


def _scalar_exprs(eq: ca.MX):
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


# ---------------------------------------------------------------- C code


def _guid(*parts: str) -> str:
    h = hashlib.sha256("\0".join(parts).encode()).hexdigest()
    return "{" + str(uuid.UUID(h[:32])) + "}"


def generate_c(cm: CausalModel, model_identifier: str, out_dir: Path, fingerprint: str) -> tuple[list[Path], str]:
    """Write ``<id>_casadi.c`` (casadi functions) and ``<id>_model.c`` (glue); return paths, guid."""
    out_dir.mkdir(parents=True, exist_ok=True)
    prefix = f"{model_identifier}_"
    rhs = ca.Function(prefix + "rhs", [cm.x, cm.u, cm.p], [cm.xdot])
    outs = ca.Function(prefix + "outputs", [cm.x, cm.u, cm.p], [cm.y])
    xu = ca.vertcat(cm.x, cm.u)
    jac = ca.Function(prefix + "jacobian", [cm.x, cm.u, cm.p], [ca.densify(ca.jacobian(ca.vertcat(cm.xdot, cm.y), xu))])
    init = ca.Function(prefix + "init", [cm.p], [cm.x0])
    funcs = [rhs, outs, jac, init]
    if cm.bound:
        funcs.append(ca.Function(prefix + "bound_defaults", [cm.p], [cm.bound_defaults]))

    cfile = f"{model_identifier}_casadi.c"
    gen = ca.CodeGenerator(cfile, {"with_header": True, "casadi_real": "double", "casadi_int": "long long int", "verbose": False})
    for f in funcs:
        gen.add(f)
    cwd = os.getcwd()
    try:
        os.chdir(out_dir)
        gen.generate()
    finally:
        os.chdir(cwd)

    names = cm.state_names + [f"der({s})" for s in cm.state_names] + cm.input_names + cm.output_names + cm.parameter_names
    guid = _guid(fingerprint, *names)

    def arr(values):
        return "{" + ", ".join(repr(float(v)) for v in values) + "}" if values else "{0.0}"

    def cstr(s):
        return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'

    def wrapper(f: ca.Function, signature: str, inputs: list[str], output: str) -> str:
        """C function of model_interface.h calling casadi function f with stack work arrays."""
        lines = [
            f"int {signature} {{",
            f"    const double *arg[{max(f.sz_arg(), 1)}];",
            f"    double *res[{max(f.sz_res(), 1)}];",
            f"    long long int iw[{max(f.sz_iw(), 1)}];",
            f"    double w[{max(f.sz_w(), 1)}];",
        ]
        lines += [f"    arg[{i}] = {a};" for i, a in enumerate(inputs)]
        lines += [f"    res[0] = {output};", f"    return {f.name()}(arg, res, iw, w, 0);", "}", ""]
        return "\n".join(lines)

    glue = [
        f"/* Generated by reacharm from Modelica; implements fmu/src/model_interface.h. */",
        '#include "model_interface.h"',
        f'#include "{model_identifier}_casadi.h"',
        "",
        f"static const double u_start[] = {arr(cm.input_start)};",
        f"static const double p_start[] = {arr(cm.parameter_values)};",
        "static const char *const names[] = {" + ", ".join(cstr(s) for s in names) + "};",
        "",
    ]
    if cm.bound:
        glue += [
            "static const int bound[] = {" + ", ".join(map(str, cm.bound)) + "};",
            "",
            wrapper(funcs[-1], "bound_defaults(const double *p, double *values)", ["p"], "values")
            .replace("int bound_defaults", "static int bound_defaults", 1),
        ]
    glue += [
        "const ModelInfo model_info = {",
        f"    {cstr(model_identifier)}, {cstr(guid)},",
        f"    {len(cm.state_names)}, {len(cm.input_names)}, {len(cm.output_names)}, {len(cm.parameter_names)},",
        "    u_start, p_start, names,",
        f"    {len(cm.bound)}, bound, bound_defaults" if cm.bound else "    0, NULL, NULL",
        "};",
        "",
    ]
    txup = "double t, const double *x, const double *u, const double *p"
    glue.append(wrapper(init, "model_init(const double *p, double *x0)", ["p"], "x0"))
    # the arm is autonomous: t is part of the contract but unused
    for f, cname, out in [(rhs, "model_rhs", "xdot"), (outs, "model_outputs", "y"), (jac, "model_jacobian", "jac")]:
        glue.append(wrapper(f, f"{cname}({txup}, double *{out})", ["x", "u", "p"], out).replace("{\n", "{\n    (void)t;\n", 1))
    model_c = out_dir / f"{model_identifier}_model.c"
    model_c.write_text("\n".join(glue))
    return [out_dir / cfile, out_dir / f"{model_identifier}_casadi.h", model_c], guid


def to_spec(cm: CausalModel, model_identifier: str, description: str, sources: list[Path], guid: str) -> FmuSpec:
    """Package-independent description of the generated model (value-reference layout)."""
    variables: list[FmuVariable] = []
    for i, s in enumerate(cm.state_names):
        variables.append(FmuVariable(s, "state", i, cm.descriptions.get(s, ""), cm.units.get(s)))
    for i, s in enumerate(cm.state_names):
        unit = cm.units.get(s)
        dunit = f"{unit}/s" if unit and unit != "1" else ("1/s" if unit else None)
        variables.append(FmuVariable(f"der({s})", "derivative", i, f"Time derivative of {s}", dunit))
    for i, s in enumerate(cm.input_names):
        variables.append(FmuVariable(s, "input", i, cm.descriptions.get(s, ""), cm.units.get(s), cm.input_start[i],
                                     bounds=cm.bounds.get(s, (None, None))))
    for i, s in enumerate(cm.output_names):
        variables.append(FmuVariable(s, "output", i, cm.descriptions.get(s, ""), cm.units.get(s)))
    for i, s in enumerate(cm.parameter_names):
        variables.append(FmuVariable(s, "parameter", i, cm.descriptions.get(s, ""), cm.units.get(s), cm.parameter_values[i],
                                     computed_from=cm.computed_from.get(s, ()), bounds=cm.bounds.get(s, (None, None))))
    out = ca.vertcat(cm.xdot, cm.y)
    jsp = np.array(ca.DM(ca.jacobian(out, ca.vertcat(cm.x, cm.u)).sparsity(), 1)) != 0
    psp = np.array(ca.DM(ca.jacobian(out, cm.p).sparsity(), 1)) != 0
    spec = FmuSpec(
        model_identifier=model_identifier,
        description=description,
        variables=variables,
        jacobian_sparsity=jsp,
        parameter_sparsity=psp,
        model_sources=[s for s in sources if s.suffix in (".c", ".h")],
        guid=guid,
    )
    spec.check()
    return spec
