"""Reading a scenario document safely: bounded, typed, and every error names the file and the field.

:func:`parse_yaml` turns the bytes of a file into a document with bounds checked before
anything is built: file size, nesting depth and the size of the document with every YAML
alias expanded (an "alias bomb" is refused, not expanded), duplicate keys refused.
:class:`Reader` reads fields of the document; its errors (:class:`ScenarioError`) name the
file, the field path and what was expected, and show the offending value shortened, never
in full.
"""

from __future__ import annotations

import math
import re
import reprlib
from collections.abc import Callable, Sequence

import yaml

from ..arm import N_MUSCLES

__all__ = ["ScenarioError", "Reader", "YamlLoader", "NAME", "join", "target_ref", "read_ke", "parse_yaml",
           "show", "LIMITS"]

NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$")
"""Scenario and target names (they name files): a letter or digit, then letters, digits, '_', '.'
or '-'; at most 100 characters."""

LIMITS = {
    "file_bytes": 1_000_000,     # a scenario file is a few kB
    "nodes": 100_000,            # YAML nodes with every alias expanded
    "depth": 40,                 # nesting of mappings and lists
    "string": 10_000,            # characters of one string (a description)
    "runs": 100_000,             # runs of one scenario
    "targets": 10_000,           # targets of one scenario (ring n, grid points)
    "grid_lines": 1_000,         # grid lines per axis
    "samples": 1_000_000,        # samples of one run (t_end / dt): about 0.6 GB logged
    "study_runs": 100_000,       # runs of one parameter study: its samples x the scenario's runs
}
"""What a scenario may ask for; anything larger is refused before it is expanded."""

_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxtuple = 3, 6, 6, 6
_REPR.maxstring, _REPR.maxother, _REPR.maxlong = 60, 60, 40


def show(value) -> str:
    """``repr(value)`` shortened: bounded whatever the value (nested, shared or huge)."""
    text = _REPR.repr(value)
    return text if len(text) <= 120 else text[:117] + "..."


class ScenarioError(ValueError):
    """A scenario file that does not follow the schema: file, field path, expectation."""

    def __init__(self, file, path: str, expected: str, got=None, *, message: str | None = None):
        self.file = str(file)
        self.path = path
        self.expected = expected
        self.got = got
        text = message if message is not None else f"expected {expected}, got {_show(got)}"
        super().__init__(f"{self.file}: {path or '(document)'}: {text}")


def _show(value) -> str:
    if isinstance(value, str) and value.startswith("unknown key "):
        return value
    return show(value)


class YamlLoader(yaml.SafeLoader):
    """YAML 1.1 loader that also reads ``1e-6`` (no dot) as a float, as YAML 1.2 does, and
    refuses a key given twice in one mapping (instead of keeping the last)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True) if isinstance(key_node, yaml.ScalarNode) else None
                if key is not None:
                    if key in seen:
                        raise yaml.constructor.ConstructorError(
                            None, None, f"duplicate key {show(key)} (first on line {seen[key] + 1})",
                            key_node.start_mark)
                    seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep)


YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                 |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                 |\.[0-9_]+(?:[eE][-+][0-9]+)?
                 |[-+]?\.(?:inf|Inf|INF)
                 |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)



class Reader:
    """Typed access to the parsed YAML with the file name and field path in every error."""

    def __init__(self, file):
        self.file = file

    def fail(self, path, expected, got=None, message=None):
        raise ScenarioError(self.file, path, expected, got, message=message)

    def mapping(self, value, path, allowed: Sequence[str], required: Sequence[str] = ()) -> dict:
        if not isinstance(value, dict):
            self.fail(path, "a mapping", value)
        for key in value:
            if key not in allowed:
                self.fail(join(path, str(key)), f"one of the keys {', '.join(allowed)}",
                          f"unknown key {key!r}")
        for key in required:
            if key not in value:
                self.fail(join(path, key), "a value (required field)", message="missing required field")
        return value

    def number(self, value, path, *, minimum=None, positive=False) -> float:
        expected = "a number"
        if positive:
            expected = "a number > 0"
        elif minimum is not None:
            expected = f"a number >= {minimum:g}"
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.fail(path, expected, value)
        if positive and not value > 0:
            self.fail(path, expected, value)
        if minimum is not None and value < minimum:
            self.fail(path, expected, value)
        return float(value)

    def string(self, value, path, pattern=None) -> str:
        if not isinstance(value, str) or (pattern is not None and not pattern.match(value)):
            self.fail(path, "a name of up to 100 letters, digits, '_', '.' or '-', starting with a letter or "
                            "digit" if pattern else "a string", value)
        if len(value) > LIMITS["string"]:
            self.fail(path, f"a string of at most {LIMITS['string']} characters", value)
        return value

    def integer(self, value, path, minimum=1, maximum=None) -> int:
        expected = f"an integer >= {minimum}" + (f" and <= {maximum:,}" if maximum is not None else "")
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            self.fail(path, expected, value)
        if maximum is not None and value > maximum:
            self.fail(path, expected, value)
        return value

    def point(self, value, path) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            self.fail(path, "a point [x, y] in metres", value)
        return (self.number(value[0], f"{path}[0]"), self.number(value[1], f"{path}[1]"))

    def values(self, value, path, item: Callable) -> list:
        """A scalar or a list of scalars (a sweep), each read by ``item(v, path)``."""
        if isinstance(value, list):
            if not value:
                self.fail(path, "a value or a non-empty list of values", value)
            return [item(v, f"{path}[{i}]") for i, v in enumerate(value)]
        return [item(value, path)]


def join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def target_ref(r: Reader, value, path, targets):
    if not isinstance(value, str) or value not in targets:
        r.fail(path, f"a target name (one of {', '.join(targets)})", value)
    return value


def read_ke(r: Reader, value, path):
    """``ke``: a number >= 0 (the paper's ke * (1, ..., 1)) or a list of 9 numbers >= 0."""
    if isinstance(value, list):
        if len(value) != N_MUSCLES:
            r.fail(path, f"a number >= 0 or a list of {N_MUSCLES} numbers >= 0", value)
        return tuple(r.number(v, f"{path}[{i}]", minimum=0) for i, v in enumerate(value))
    return r.number(value, path, minimum=0)


def _expanded_size(node, limit: int, depth_limit: int) -> None:
    """Count the nodes of the document as if every alias were expanded; stop past the limits.

    Aliases make the node graph a DAG; sizes are memoised per node, so a bomb of nested
    aliases costs one visit per distinct node. Raises ValueError naming the first limit hit.
    """
    sizes: dict[int, int] = {}
    depths: dict[int, int] = {}
    stack = [(node, False)]
    while stack:
        n, done = stack.pop()
        if id(n) in sizes:
            continue
        children = []
        if isinstance(n, yaml.SequenceNode):
            children = n.value
        elif isinstance(n, yaml.MappingNode):
            children = [c for pair in n.value for c in pair]
        if not done:
            stack.append((n, True))
            stack.extend((c, False) for c in children if id(c) not in sizes)
            continue
        size = 1 + sum(sizes[id(c)] for c in children)
        depth = 1 + max((depths[id(c)] for c in children), default=0)
        if depth > depth_limit:
            raise ValueError(f"a document nested at most {depth_limit} levels deep")
        if size > limit:
            raise ValueError(f"a document of at most {limit:,} values with every YAML alias expanded")
        sizes[id(n)], depths[id(n)] = size, depth


def parse_yaml(data: bytes, file) -> object:
    """The document of a scenario file's bytes, bounded (:data:`LIMITS`); ScenarioError otherwise."""
    if len(data) > LIMITS["file_bytes"]:
        raise ScenarioError(file, "(file)", "", message=f"expected a scenario file of at most "
                            f"{LIMITS['file_bytes']:,} bytes, got {len(data):,}")
    if b"\0" in data:
        raise ScenarioError(file, "(file)", "", message="expected a YAML text file, got binary data")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError(file, "(file)", "", message=f"expected UTF-8 text, byte {e.start} is not") from None
    loader = None
    try:
        loader = YamlLoader(text)  # reads the first characters already
        node = loader.get_single_node()
        if node is None:
            return None
        try:
            _expanded_size(node, LIMITS["nodes"], LIMITS["depth"])
        except ValueError as e:
            raise ScenarioError(file, "(yaml)", "", message=f"expected {e}") from None
        return loader.construct_document(node)
    except yaml.reader.ReaderError as e:  # a character YAML does not allow
        raise ScenarioError(file, "(file)", "", message=f"expected YAML text, got character #x{e.character:04x} "
                                                        f"at position {e.position}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else "(yaml)"
        raise ScenarioError(file, where, "valid YAML", message=f"invalid YAML: {getattr(e, 'problem', e)}") from None
    except RecursionError:
        raise ScenarioError(file, "(yaml)", "", message=f"expected a document nested at most "
                            f"{LIMITS['depth']} levels deep") from None
    finally:
        if loader is not None:
            loader.dispose()
