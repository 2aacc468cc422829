"""The package's import graph, read from the source with `ast`: no module of archwalk imports
itself back through others (counting imports inside functions), and the collision and walking
code never reaches GL or the window."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "archwalk"


def module_files(root: Path = PACKAGE) -> dict[str, Path]:
    """Dotted module name -> file, for every .py under ``root`` (packages by their __init__)."""
    out = {}
    for path in root.rglob("*.py"):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _owner(name: str, modules) -> str | None:
    """The archwalk module that ``name`` (a module or a name inside one) belongs to."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def imported_names(path: Path, module: str) -> set[str]:
    """Every dotted name ``path`` imports, anywhere in the file; relative imports resolved."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package
                for _ in range(node.level - 1):
                    anchor = anchor.rpartition(".")[0]
                base = f"{anchor}.{base}" if base else anchor
            names.add(base)
            names.update(f"{base}.{alias.name}" for alias in node.names)
    return names


def import_graph(root: Path = PACKAGE) -> dict[str, set[str]]:
    """archwalk module -> the archwalk modules it imports (itself excluded)."""
    modules = module_files(root)
    graph = {}
    for module, path in modules.items():
        owners = {_owner(n, modules) for n in imported_names(path, module)}
        graph[module] = {o for o in owners if o is not None and o != module}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, on_stack, stack, found = {}, {}, set(), [], []
    counter = 0
    for start in graph:
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def test_the_cycle_finder_finds_a_planted_cycle_and_nothing_else(tmp_path):
    pkg = tmp_path / "archwalk"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from archwalk.sub import b\n")
    (pkg / "sub" / "b.py").write_text("def f():\n    from .c import g\n")   # function level
    (pkg / "sub" / "c.py").write_text("from archwalk.a import x\nimport numpy\n")
    (pkg / "d.py").write_text("import archwalk.a\n")                      # points in, no cycle
    graph = import_graph(pkg)
    assert graph["archwalk.sub.b"] == {"archwalk.sub.c"}
    assert cycles(graph) == [["archwalk.a", "archwalk.sub.b", "archwalk.sub.c"]]


def test_no_import_cycles_between_archwalk_modules():
    found = cycles(import_graph())
    assert not found, "import cycles (counting function-level imports): " + "; ".join(
        " <-> ".join(c) for c in found)


@pytest.mark.parametrize("layer", ["archwalk.walk"])
def test_walking_never_imports_gl_the_renderer_or_the_window(layer):
    modules = module_files()
    offending = []
    for module, path in modules.items():
        if module != layer and not module.startswith(layer + "."):
            continue
        for name in imported_names(path, module):
            if name.split(".")[0] in ("moderngl", "glfw", "imgui_bundle") or \
                    name.startswith(("archwalk.render", "archwalk.app", "archwalk.probe")):
                offending.append(f"{module} imports {name}")
    assert not offending, offending


def test_the_renderer_never_imports_walking_or_the_gpu_colliders():
    # GPU collision lives in archwalk.probe, which imports both render and walk, not the reverse.
    modules = module_files()
    offending = [f"{module} imports {name}" for module, path in modules.items()
                 if module == "archwalk.render" or module.startswith("archwalk.render.")
                 for name in imported_names(path, module)
                 if name.startswith(("archwalk.walk", "archwalk.probe", "archwalk.app"))]
    assert not offending, offending
