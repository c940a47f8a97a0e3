"""The ``modelgen`` command line.

Each sub-command lives in its own module under :mod:`modelgen.cli` (found automatically)
and exposes ``register(subparsers)``, which adds its parser and sets ``func`` to a callable
taking the parsed arguments and returning an exit code. Exit codes: 0 success, 1 bad data
(one line on stderr), 2 bad usage (argparse's own convention, one line too). Modules whose name
starts with ``_`` are the command line's own machinery (:mod:`~modelgen.cli._parser`: help and
usage errors; :mod:`~modelgen.cli._contract`: what a failing command prints), not commands.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import sys
import traceback

from modelgen.cli._contract import folder_given, in_cli_words, one_line, out_of_bounds
from modelgen.cli._parser import Parser, VersionAction
from modelgen.errors import ModelgenError


def command_modules() -> list[str]:
    """Every command module of :mod:`modelgen.cli`, sorted by name (the order of ``--help``)."""
    import modelgen.cli as package

    return sorted(f"{package.__name__}.{m.name}" for m in pkgutil.iter_modules(package.__path__)
                  if not m.name.startswith("_"))

log = logging.getLogger("modelgen")


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every registered sub-command."""
    parser = Parser(
        prog="modelgen",
        description="Road-profile estimation with sliding-mode observers. SI units throughout.",
    )
    parser.add_argument("--version", action=VersionAction,
                        help="print the version (and the compiled core's identity) and exit")
    verbosity = parser.add_mutually_exclusive_group()
    verbosity.add_argument("-q", "--quiet", action="store_true", help="only errors on stderr")
    verbosity.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in command_modules():
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code.

    A failing command prints one line on stderr, ``modelgen COMMAND: error: ...``, in the words
    the user typed (:mod:`modelgen.cli._contract`), and returns 1; a folder given where a file
    is expected, or a number outside its option's range, is refused before the command runs.
    An unexpected exception (a bug) is one line too, with the traceback only under
    ``--verbose``.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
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
    actions = _command_actions(parser, args)
    where = f"modelgen {args.command}"
    refusal = folder_given(args.command, args, actions, argv) or \
        out_of_bounds(args.command, args, actions, argv)
    if refusal is not None:
        print(f"{where}: error: {refusal}", file=sys.stderr)
        return 1
    try:
        return int(args.func(args) or 0)
    except ModelgenError as exc:
        message = in_cli_words(str(exc), actions, argv)
    except OSError as exc:
        message = str(exc)
    except KeyboardInterrupt:
        print(f"{where}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: still one line, the traceback on request
        if args.verbose:
            traceback.print_exc()
        message = (f"unexpected {type(exc).__name__}: {exc} (a bug: rerun with --verbose for "
                   "the traceback and report it with `modelgen --version`)")
    print(f"{where}: error: {one_line(message)}", file=sys.stderr)
    return 1


def _command_actions(parser: argparse.ArgumentParser, args: argparse.Namespace
                     ) -> list[argparse.Action]:
    """The arguments of the (possibly nested, ``bench SUITE``) sub-command ``args`` ran."""
    actions: list[argparse.Action] = []
    current: argparse.ArgumentParser | None = parser
    while current is not None:
        actions.extend(current._actions)
        chosen = None
        for action in current._actions:
            if isinstance(action, argparse._SubParsersAction):
                chosen = action.choices.get(getattr(args, action.dest, None) or "")
        current = chosen
    return actions
