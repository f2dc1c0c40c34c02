"""The ``alan`` command line: one entry point, one module per command group in this package.

Each module ``server/cli/<name>.py`` defines ``register(subparsers)`` which adds its subcommand and
sets ``handler`` on it. Heavy imports (torch, mujoco) happen inside handlers so ``alan --help`` is fast.
Commands with ``--json`` print exactly one JSON object on stdout; progress goes to stderr.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="alan", description="ALAN Lab: autonomous exploration in play kitchens")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for module_info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if module_info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{module_info.name}")
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    # SVT-AV1 (the video export's encoder) prints its configuration to stderr unless told: errors only.
    os.environ.setdefault("SVT_LOG", "1")
    args = build_parser().parse_args(argv)
    try:
        result = args.handler(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return int(result or 0)
