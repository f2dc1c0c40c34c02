"""The layering of the packages, read from their source: no import cycles; core imports neither server nor
storage, storage imports no server, and the server's services import none of their callers."""

from __future__ import annotations

from pathlib import Path

from tests.import_graph import cycles, import_graph

ROOT = Path(__file__).resolve().parents[1]


def test_core_has_no_import_cycles():
    assert cycles(import_graph(ROOT, "core")) == []


def test_core_imports_neither_server_nor_storage():
    graph = import_graph(ROOT, "core")
    outside = sorted((module, target) for module, targets in graph.items() for target in targets
                     if target.partition(".")[0] in ("server", "storage"))
    assert outside == []


def _edges(graph: dict[str, set[str]], sources: str | tuple[str, ...], targets: str | tuple[str, ...]) -> list:
    """(module, imported) for every import from a module named ``sources*`` of one named ``targets*``."""
    return sorted((module, target) for module, imported in graph.items() if module.startswith(sources)
                  for target in imported if target.startswith(targets))


def test_storage_and_server_have_no_import_cycles():
    assert cycles(import_graph(ROOT, "storage")) == []
    assert cycles(import_graph(ROOT, "server")) == []


def test_storage_imports_no_server():
    assert _edges(import_graph(ROOT, "storage"), "storage", "server") == []


def test_the_routes_import_services_and_never_the_reverse():
    """The services are shared by the routes, the CLI, the job kinds and the Viser view: they import none of them."""
    graph = import_graph(ROOT, "server")
    assert _edges(graph, "server.services", ("server.api", "server.cli", "server.job_kinds", "server.viser")) == []
    assert _edges(graph, "server.api.routes.", "server.services."), "the routes call the services"


def test_the_job_kinds_do_not_import_the_cli():
    assert _edges(import_graph(ROOT, "server"), "server.job_kinds", "server.cli") == []


def test_the_graph_sees_every_kind_of_import(tmp_path):
    """Absolute, relative, ``from package import submodule`` and imports inside functions are all edges."""
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("from pkg.a import thing\n")
    (package / "a.py").write_text("import pkg.sub.c\nthing = 1\n")
    (package / "b.py").write_text("def late():\n    from . import a\n    from .sub import c\n")
    (package / "sub" / "__init__.py").write_text("")
    (package / "sub" / "c.py").write_text("import os\nfrom pkg import b\nfrom pkg.a import thing\n")
    graph = import_graph(tmp_path, "pkg")
    assert graph == {"pkg": {"pkg.a"}, "pkg.a": {"pkg.sub.c"}, "pkg.b": {"pkg.a", "pkg.sub.c"}, "pkg.sub": set(),
                     "pkg.sub.c": {"pkg.b", "pkg.a"}}
    assert cycles(graph) == [["pkg.a", "pkg.b", "pkg.sub.c"]]
