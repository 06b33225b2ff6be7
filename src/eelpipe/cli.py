"""The ``eelpipe`` command line.

A thin dispatcher over the subcommand modules in :mod:`eelpipe.commands` (each exposes
``add_parser(subparsers)`` and a ``run(args) -> int`` set as the parser's ``func`` default).
Imports of heavy libraries happen inside the commands. The help text is plain text: every
command's description goes through :func:`eelpipe.commands.plain_text` (command modules may use
their reStructuredText docstring as the description).

Start-up is part of every sweep job, so it is kept small: ``eelpipe COMMAND ...`` imports only
that command's module (``eelpipe``, ``eelpipe --help`` and unknown commands import them all),
and a command whose parser sets ``fast_exit=True`` (``simulate``) ends the process with
``os._exit`` once its outputs are closed and stdout/stderr are flushed, skipping the
interpreter's teardown (modules, arrays, HDF5 shutdown: ~0.05-0.15 s measured per job,
benchmarks/bench_overhead.py). That happens only when ``main`` reads
``sys.argv`` itself (the console script, ``python -m eelpipe.cli``), not under a tracer or
profiler (coverage, cProfile), and not with ``EELPIPE_NO_FAST_EXIT=1``; ``main(argv)`` called
from Python always returns.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

from . import __version__, commands

DESCRIPTION = ("Simulate musculo-skeletal anguilliform (eel) swimming cases, collect their "
               "metrics into tables, draw the figures of the study and check results against "
               "golden tables.")
EPILOG = "Run 'eelpipe COMMAND --help' for the options of one command."


def _command_names() -> list[str]:
    """Command names: the modules of eelpipe.commands, '_' spelt '-' (simulate-cases)."""
    return sorted(m.name.replace("_", "-") for m in pkgutil.iter_modules(commands.__path__))


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The full parser, or (``only`` = a command name) one with just that subcommand."""
    parser = argparse.ArgumentParser(prog="eelpipe", description=DESCRIPTION, epilog=EPILOG,
                                     formatter_class=commands.HelpFormatter)
    parser.add_argument("--version", action="version", version=f"eelpipe {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _command_names():
        if only is not None and name != only:
            continue
        module = importlib.import_module(f"{commands.__name__}.{name.replace('-', '_')}")
        if hasattr(module, "add_parser"):
            module.add_parser(sub)
    for subparser in sub.choices.values():   # plain-text descriptions, paragraphs kept
        subparser.description = commands.plain_text(subparser.description)
        subparser.formatter_class = commands.HelpFormatter
    return parser


def main(argv: list[str] | None = None) -> int:
    from_sys_argv = argv is None
    argv = sys.argv[1:] if argv is None else list(argv)
    only = argv[0] if argv and argv[0] in _command_names() else None
    parser = build_parser(only)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    rc = int(args.func(args) or 0)
    if from_sys_argv and getattr(args, "fast_exit", False):
        _fast_exit(rc)
    return rc


def _fast_exit(rc: int) -> None:
    """``os._exit(rc)`` after flushing stdout/stderr, unless traced, profiled or disabled."""
    if os.environ.get("EELPIPE_NO_FAST_EXIT") or sys.gettrace() or sys.getprofile():
        return
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # a closed/broken stream: let the normal exit report it
        return
    os._exit(rc)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
