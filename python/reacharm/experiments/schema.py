"""Typed reading of a parsed scenario document: every error names the file, the field and what was expected."""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence

import yaml

from ..controllers import N_MUSCLES

__all__ = ["ScenarioError", "Reader", "YamlLoader", "NAME", "join", "target_ref", "read_ke"]

NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
"""Scenario, target and run names: letters, digits, '_', '.' and '-'."""


class ScenarioError(ValueError):
    """A scenario file that does not follow the schema: file, field path, expectation."""

    def __init__(self, file, path: str, expected: str, got=None, *, message: str | None = None):
        self.file = str(file)
        self.path = path
        self.expected = expected
        self.got = got
        text = message if message is not None else f"expected {expected}, got {_show(got)}"
        super().__init__(f"{self.file}: {path}: {text}")


def _show(value) -> str:
    if isinstance(value, str) and value.startswith("unknown key "):
        return value
    return repr(value)


class YamlLoader(yaml.SafeLoader):
    """YAML 1.1 loader that also reads ``1e-6`` (no dot) as a float, as YAML 1.2 does."""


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
            self.fail(path, "a name of letters, digits, '_', '.' or '-'" if pattern else "a string", value)
        return value

    def integer(self, value, path, minimum=1) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            self.fail(path, f"an integer >= {minimum}", value)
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
