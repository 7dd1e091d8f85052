"""The Modelica front end: pymoca parses and flattens the package into a residual model.

:func:`flatten` returns pymoca's CasADi model ``F(x, der(x), z, u, p) = 0`` and the parsed
tree, which :mod:`.causal` queries for declarations (:func:`top_symbol`, :func:`is_public`,
:func:`declaration_descriptions`). pymoca 0.12 is not used as it comes: this module holds
every workaround for it, each documented where it is applied (modelica/README.md lists them):

- antlr only prints syntax errors; :func:`_parse_quietly` turns them into a
  :class:`ModelicaError` that names the file and line;
- components of a short-class signal connector (``connector RealInput = input Real``) are
  lost in flattening; :func:`_signals_as_reals` declares them as the ``input``/``output Real``
  they stand for;
- two kinds of component modifiers flatten wrongly; :func:`_alias_modifiers` moves their
  values into protected alias parameters of the enclosing class;
- a Modelica function inside a package gets a casadi name casadi refuses;
  :func:`_generate_model` renames it.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path


class ModelicaError(Exception):
    """The Modelica source cannot be compiled into an ODE; the message says where and why."""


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


def declaration_descriptions(tree, model_name: str) -> dict[str, str]:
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
    """The parts of a dotted pymoca ComponentRef, outermost first."""
    while cref is not None and getattr(cref, "name", None):
        yield cref
        cref = cref.child[0] if getattr(cref, "child", None) else None


def top_symbol(tree, model_name: str, name: str):
    """The declaration of ``name`` in the model class itself, or None."""
    try:
        return _find_class(tree, model_name).symbols.get(name)
    except KeyError:
        return None


def is_public(sym) -> bool:
    """Whether a declaration is in a public section."""
    return str(getattr(sym, "visibility", "")).lower().endswith("public")

