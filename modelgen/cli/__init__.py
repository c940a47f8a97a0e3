"""The ``modelgen`` command line.

Each sub-command lives in its own module under :mod:`modelgen.cli` (found automatically)
and exposes ``register(subparsers)``, which adds its parser and sets ``func`` to a callable
taking the parsed arguments and returning an exit code. Exit codes: 0 success, 1 bad data
(one line on stderr), 2 bad usage (argparse's own convention).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import sys

from modelgen.errors import ModelgenError


def command_modules() -> list[str]:
    """Every module of :mod:`modelgen.cli`, sorted by name (the order of ``--help``)."""
    import modelgen.cli as package

    return sorted(f"{package.__name__}.{m.name}" for m in pkgutil.iter_modules(package.__path__))

log = logging.getLogger("modelgen")


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every registered sub-command."""
    parser = argparse.ArgumentParser(
        prog="modelgen",
        description="Road-profile estimation with sliding-mode observers. SI units throughout.",
    )
    verbosity = parser.add_mutually_exclusive_group()
    verbosity.add_argument("-q", "--quiet", action="store_true", help="only errors on stderr")
    verbosity.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in command_modules():
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.ERROR if args.quiet else logging.DEBUG if args.verbose else logging.INFO
    # modelgen's own messages at `level`; other libraries' (e.g. numexpr's "NumExpr defaulting
    # to N threads", imported with asammdf) only from WARNING up, unless --verbose
    root = level if args.verbose else max(level, logging.WARNING)
    logging.basicConfig(level=root, format="%(message)s", stream=sys.stderr)
    log.setLevel(level)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except ModelgenError as exc:
        print(f"modelgen {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"modelgen {args.command}: error: {exc}", file=sys.stderr)
        return 1

