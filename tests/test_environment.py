"""Settings are read from the environment in one place: ``server/settings.py``, plus two documented exceptions."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("core", "server", "storage", "benchmarks")

SETTINGS = "server/settings.py"
EXCEPTIONS = {
    # The torch device and thread count: core's own knobs, honoured by whoever runs core (docs in core/runtime.py).
    "core/runtime.py": {("get", "ALAN_DEVICE"), ("get", "ALAN_TORCH_THREADS")},
    # Offscreen rendering defaults, set by the `alan` entry point before anything imports MuJoCo.
    # and SVT-AV1's log level (errors only), which it reads when the video export opens an encoder.
    "server/cli/__init__.py": {("setdefault", "MUJOCO_GL"), ("setdefault", "PYOPENGL_PLATFORM"), ("setdefault", "SVT_LOG")},
}
READERS = {"environ", "getenv", "getenvb", "putenv", "unsetenv", "environb"}


def environment_uses(tree: ast.AST) -> list[tuple[int, tuple[str, str] | None]]:
    """(line, (method, variable)) for each ``os.environ.<method>("<variable>", ...)`` call, and (line, None)
    for any other touch of the environment (``os.environ[...]``, ``os.getenv``, ``from os import environ``)."""
    uses: list[tuple[int, tuple[str, str] | None]] = []
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module == "os":
            uses.extend((node.lineno, None) for alias in node.names if alias.name in READERS)
        if not (isinstance(node, ast.Attribute) and node.attr in READERS):
            continue
        if not (isinstance(node.value, ast.Name) and node.value.id == "os"):
            continue
        method, call = parents.get(node), None
        if isinstance(method, ast.Attribute):
            call = parents.get(method)
        if (isinstance(call, ast.Call) and call.func is method and call.args
                and isinstance(call.args[0], ast.Constant) and isinstance(call.args[0].value, str)):
            uses.append((node.lineno, (method.attr, call.args[0].value)))
        else:
            uses.append((node.lineno, None))
    return sorted(uses, key=lambda use: use[0])


def test_only_the_settings_read_the_environment():
    offenders = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            name = path.relative_to(ROOT).as_posix()
            if name == SETTINGS:
                continue
            allowed = EXCEPTIONS.get(name, set())
            for line, use in environment_uses(ast.parse(path.read_text(), name)):
                if use not in allowed:
                    offenders.append(f"{name}:{line} {use or 'os.environ'}")
    assert not offenders, "read the environment in server/settings.py and pass the value down:\n" + "\n".join(offenders)


def test_the_check_sees_every_form_of_reading():
    source = "import os\nfrom os import environ\nos.environ['A']\nos.getenv('B')\nos.environ.get('C')\nx = os.environ\n"
    uses = environment_uses(ast.parse(source))
    assert uses == [(2, None), (3, None), (4, None), (5, ("get", "C")), (6, None)]
