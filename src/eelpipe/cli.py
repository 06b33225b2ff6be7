"""The ``eelpipe`` command line: a thin dispatcher over the subcommand modules in
:mod:`eelpipe.commands` (each exposes ``add_parser(subparsers)`` and a ``run(args) -> int``
set as the parser's ``func`` default). Imports of heavy libraries happen inside the commands.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from . import __version__, commands


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="eelpipe", description=__doc__.split("\n")[0])
    parser.add_argument("--version", action="version", version=f"eelpipe {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{mod.name}")
        if hasattr(module, "add_parser"):
            module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
