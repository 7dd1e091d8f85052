"""The package's imports run one way down the layers, with no cycles (DESIGN.md, "Layers").

Every ``import`` statement of every module is read with ``ast``: those at the top, inside
functions and under ``if TYPE_CHECKING:`` alike, since a cycle hidden in a function is still
a cycle. Allowed: cli -> api -> outputs -> experiments -> analysis -> engines -> controllers,
each layer to itself and to any below it, and every layer to the leaves (``compiler/``,
``resources.py``, ``_version.py``, ``arm.py``, ``layout.py``), which import only leaves. The
package's ``__init__`` is the public face: it may import any layer, and no module imports it;
``__main__`` (``python -m reacharm``) belongs to the cli layer.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "python" / "reacharm"
LAYERS = ("cli", "api", "outputs", "experiments", "analysis", "engines", "controllers")  # top first
LEAVES = ("compiler", "resources", "_version", "arm", "layout")


def module_name(path: Path) -> str:
    parts = ("reacharm",) + path.relative_to(PACKAGE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports(name: str) -> set[str]:
    """The package's modules that ``name`` imports anywhere in its text."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")
            if node.level:
                base = base[: len(base) - node.level + 1]
            stem = ".".join(base + ([node.module] if node.module else [])) if node.level else node.module
            # `from pkg import mod` imports the module pkg.mod, `from pkg import name` only pkg
            targets = [f"{stem}.{a.name}" if f"{stem}.{a.name}" in MODULES else stem for a in node.names]
        else:
            continue
        out.update(t for t in targets if t in MODULES and t != name)
    return out


GRAPH = {name: imports(name) for name in MODULES}


def layer(name: str) -> str:
    parts = name.split(".")
    if len(parts) == 1:
        return "__init__"
    return "cli" if parts[1] == "__main__" else parts[1]


def allowed(src: str, dst: str) -> bool:
    a, b = layer(src), layer(dst)
    if b == "__init__":
        return False
    if b in LEAVES:
        return True
    if a == "__init__":
        return True
    if a in LEAVES:
        return False
    return LAYERS.index(a) <= LAYERS.index(b)


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_walk_sees_every_kind_of_import():
    """The walk itself: relative and absolute, module and name, top level and inside a function."""
    assert len(MODULES) > 40 and layer("reacharm.experiments.sweep") == "experiments"
    assert "reacharm.experiments.scenario" in GRAPH["reacharm.api"]
    assert "reacharm.engines.cosim" in GRAPH["reacharm.engines"]  # imported inside EngineSpec.open
    assert all(layer(m) in LAYERS + LEAVES + ("__init__",) for m in MODULES)


def test_the_checks_catch_an_upward_arrow_and_a_cycle():
    assert not allowed("reacharm.engines.cosim", "reacharm.analysis.linear")
    assert not allowed("reacharm.compiler.pipeline", "reacharm.engines")
    assert not allowed("reacharm.outputs.results", "reacharm")
    assert allowed("reacharm.cli", "reacharm.engines") and allowed("reacharm.engines.model", "reacharm.compiler")
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_point_down(name):
    up = sorted(dst for dst in GRAPH[name] if not allowed(name, dst))
    assert not up, f"{MODULES[name].relative_to(PACKAGE.parent)} imports {up}: against the layer order"


def test_no_import_cycles():
    assert cycles(GRAPH) == []
