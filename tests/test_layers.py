"""The package's layers, read from its import graph (AST): imports run one way and never in a loop."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "ompl_gcscert"

#: Layers from the ground up; a module may import its own layer or lower ones only.
LAYERS = {
    "": 0,  # ompl.py, threads.py, progress.py, options.py: shims every layer may use
    "geometry": 1,
    "scene": 2,
    "certify": 3,
    "regions": 4,
    "planners": 5,
    "trajectory": 6,
    "viz": 7,
    "harness": 8,
    "cli": 9,
}


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """Package modules ``name`` imports (at any depth of the file), resolved to module names."""
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if is_pkg else name.split(".")[:-1]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                stem = here[: len(here) - (node.level - 1)]
                base = ".".join(stem + ([base] if base else []))
            # ``from pkg import mod`` imports the module; ``from mod import Name``, the module
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        for t in targets:
            while t and t not in known:  # ``from .x import Name``: the module is ``.x``
                t = t.rpartition(".")[0]
            if t and t != name:
                out.add(t)
    return out


def _layer(module: str) -> int:
    parts = module.split(".")
    sub = parts[1] if len(parts) > 2 or (len(parts) == 2 and (PACKAGE / parts[1]).is_dir()) else ""
    if sub not in LAYERS:
        raise AssertionError(f"{module}: subpackage {sub!r} has no layer in tests/test_layers.py")
    return LAYERS[sub]


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    known = set(mods)
    return {m: _imports(m, p, known) for m, p in mods.items()}


def test_every_module_belongs_to_a_layer():
    for m in _modules():
        if m != "ompl_gcscert":
            _layer(m)


def test_no_module_imports_a_higher_layer():
    bad = []
    for m, deps in _graph().items():
        if m == "ompl_gcscert":  # the package face hands public names on lazily, from every layer
            continue
        for d in deps:
            if d != "ompl_gcscert" and _layer(d) > _layer(m):
                bad.append(f"{m} (layer {_layer(m)}) imports {d} (layer {_layer(d)})")
    assert not bad, "imports that run up the layers:\n" + "\n".join(sorted(bad))


def test_modules_do_not_import_each_other_in_a_loop():
    graph = {m: {d for d in deps if d != "ompl_gcscert"} for m, deps in _graph().items() if m != "ompl_gcscert"}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    loops: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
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
                loops.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not loops, "modules that import each other in a loop: " + "; ".join(", ".join(c) for c in loops)


def test_the_checker_sees_a_violation(tmp_path):
    """The graph reader resolves relative imports, also inside functions (so the checks can fail)."""
    pkg = tmp_path / "ompl_gcscert"
    (pkg / "geometry").mkdir(parents=True)
    (pkg / "cli").mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "geometry" / "__init__.py").write_text("")
    (pkg / "cli" / "__init__.py").write_text("")
    (pkg / "cli" / "app.py").write_text("")
    (pkg / "geometry" / "shape.py").write_text("def f():\n    from ..cli.app import run\n")
    known = {"ompl_gcscert", "ompl_gcscert.geometry", "ompl_gcscert.cli", "ompl_gcscert.cli.app",
             "ompl_gcscert.geometry.shape"}
    got = _imports("ompl_gcscert.geometry.shape", pkg / "geometry" / "shape.py", known)
    assert got == {"ompl_gcscert.cli.app"}
    assert _layer("ompl_gcscert.cli.app") > _layer("ompl_gcscert.geometry.polytope")


@pytest.mark.parametrize("name", ["ompl_gcscert.ompl", "ompl_gcscert.options", "ompl_gcscert.scene.model"])
def test_known_modules_are_read(name):
    assert name in _modules()
