"""The import graph of a package, read from its source with ``ast``, and the cycles in it (layering tests)."""

from __future__ import annotations

import ast
from pathlib import Path


def module_names(root: Path, package: str) -> dict[str, Path]:
    """Every module under ``root / package`` -> its file (a package is named by its ``__init__.py``)."""
    modules = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = path
    return modules


def _imported(node: ast.AST, module: str, is_package: bool) -> list[str]:
    """The dotted names an import statement asks for, relative imports resolved against ``module``."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    assert isinstance(node, ast.ImportFrom)
    base = node.module or ""
    if node.level:
        anchor = module.split(".")
        anchor = anchor if is_package else anchor[:-1]
        anchor = anchor[: len(anchor) - (node.level - 1)]
        base = ".".join([*anchor, base] if base else anchor)
    # ``from a import b`` names the submodule a.b when there is one, else a name inside module a.
    return [f"{base}.{alias.name}" for alias in node.names] + [base]


def import_graph(root: Path, package: str) -> dict[str, set[str]]:
    """Module -> the modules of any package under ``root`` it imports anywhere in its file (functions
    included). An import resolves to the most specific module it names: ``from core.planning import
    objectives`` is an edge to ``core.planning.objectives``, ``from core.planning import plan`` one to
    ``core.planning``. Modules outside ``root`` (the standard library, torch) are left out."""
    known = {name for child in root.iterdir() if (child / "__init__.py").exists()
             for name in module_names(root, child.name)}
    graph: dict[str, set[str]] = {}
    for module, path in module_names(root, package).items():
        edges = graph.setdefault(module, set())
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if not isinstance(node, ast.Import | ast.ImportFrom):
                continue
            names = _imported(node, module, path.name == "__init__.py")
            if isinstance(node, ast.ImportFrom):
                *members, base = names
                targets = [name for name in members if name in known] or [base]
            else:
                targets = names
            for name in targets:
                # ``import a.b.c`` of a name that is not a module: the longest prefix that is one.
                while name and name not in known:
                    name = name.rpartition(".")[0]
                if name and name != module:
                    edges.add(name)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted; a cycle
    is one such component."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in graph.get(node, ()):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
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

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(found)
