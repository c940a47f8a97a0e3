"""The argument parser every ``modelgen`` command is built with.

One class for the whole tree (argparse gives each sub-parser its parent's class), so that every
sub-command, nested ones included, gets the same two habits without an edit in its module:

* ``--help`` states each option's default and choices (:func:`completed_help`), unless its own
  text already does;
* a usage error is one line on stderr, ``modelgen COMMAND: error: ...``, exit 2.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path
from typing import Any, NoReturn


def _default_spellings(default: object) -> list[str]:
    """How a help text may write ``default`` (``100`` for 100.0, ``./x`` for Path("x"))."""
    out = [str(default)]
    if isinstance(default, int | float):
        out.append(f"{default:g}")
        out.append(f"{default:.0e}".replace("e+0", "e").replace("e+", "e"))  # 1e6
    if isinstance(default, Path):
        out.append(default.name)
    return out


def _states_default(action: argparse.Action) -> bool:
    """Whether ``action`` has a default worth stating: a value, not a flag's False."""
    default = action.default
    return (default is not None and default is not argparse.SUPPRESS and action.nargs != 0
            and not isinstance(default, bool))


def _choice_list(action: argparse.Action) -> list[str] | None:
    # a sub-parsers action's choices are its parsers: listed by argparse itself
    if action.choices is None or isinstance(action, argparse._SubParsersAction):
        return None
    return [str(c) for c in action.choices]


def completed_help(action: argparse.Action) -> str | None:
    """``action``'s help text with its default and choices appended where it does not say them.

    Parameters
    ----------
    action : argparse.Action

    Returns
    -------
    str or None
        The help as argparse formats it (``%(default)s`` placeholders, ``%%`` escapes); None or
        ``argparse.SUPPRESS`` unchanged for options without help to complete.
    """
    text = action.help
    if text is argparse.SUPPRESS:
        return text
    try:  # the text as printed: %(default)s filled in, %% unescaped
        written = (text or "") % {**vars(action), "prog": ""}
    except (KeyError, TypeError, ValueError):
        written = text or ""
    extra = []
    choices = _choice_list(action)
    if choices is not None and not all(c in written for c in choices):
        extra.append("choices: %(choices)s")
    # "double (default) or float": the default named in words beside its choice
    if _states_default(action) and "(default)" not in written and not (
            "default" in written.lower()
            and any(s in written for s in _default_spellings(action.default))):
        extra.append("default: %(default)s")
    if not extra:
        return text
    text = (text or "").rstrip()
    if text.endswith(")") and "default" in text[text.rfind("("):]:  # one parenthesis
        return f"{text[:-1]}; {'; '.join(extra)})"
    return f"{text} ({'; '.join(extra)})".lstrip()


class HelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, each option's help completed by :func:`completed_help`, lines
    broken at blanks only (never inside ``--speed-range`` or ``semitrailer-roll``)."""

    def _split_lines(self, text: str, width: int) -> list[str]:
        import textwrap

        return textwrap.wrap(" ".join(text.split()), width, break_on_hyphens=False)

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        import textwrap

        return textwrap.fill(" ".join(text.split()), width, initial_indent=indent,
                             subsequent_indent=indent, break_on_hyphens=False)

    def _format_action(self, action: argparse.Action) -> str:
        text = completed_help(action)
        if text != action.help:
            action = _with_help(action, text)
        return super()._format_action(action)


def _with_help(action: argparse.Action, text: str | None) -> argparse.Action:
    import copy

    shown = copy.copy(action)
    shown.help = text
    return shown


class Parser(argparse.ArgumentParser):
    """An ArgumentParser with :class:`HelpFormatter` and one-line usage errors (exit 2)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def parse_args(self, args: Any = None, namespace: Any = None) -> argparse.Namespace:
        """As argparse's, an unknown option refused by the sub-command it was given to."""
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            chosen: argparse.ArgumentParser = self
            while True:
                sub = next((a for a in chosen._actions
                            if isinstance(a, argparse._SubParsersAction)), None)
                name = getattr(parsed, sub.dest, None) if sub is not None else None
                if sub is None or name not in sub.choices:
                    break
                chosen = sub.choices[name]
            chosen.error(f"unrecognized arguments: {' '.join(extras)}")
        return parsed

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE (usage: PROG --help)`` on one line; exit 2."""
        message = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {message} (usage: {self.prog} --help)\n")


def version_text() -> str:
    """The package version, the Python, and the compiled core's identity (for bug reports).

    The core is named by the number of observers it holds and a digest (sha256, 12 hex digits)
    over each one's name and layout hash, the layout the Python side checks when it loads one;
    in a source checkout also the inputs hash in the banner of ``generated/registry.c``.
    """
    from modelgen import __version__

    parts = [f"Python {sys.version.split()[0]}"]
    try:
        from modelgen import _core
    except ImportError:
        parts.append("compiled core not built")
    else:
        names = sorted(_core.names())
        digest = hashlib.sha256("\n".join(
            f"{n} {_core.info(n)['layout_hash']}" for n in names).encode()).hexdigest()
        parts.append(f"core {len(names)} observers, layouts sha256 {digest[:12]}")
    registry = Path(__file__).resolve().parents[2] / "generated" / "registry.c"
    if registry.is_file():
        for line in registry.read_text(encoding="utf-8").splitlines()[:6]:
            if "inputs sha256 " in line:
                digest = line.split("inputs sha256 ", 1)[1].split()[0].rstrip(";,.()")
                parts.append(f"generated/ inputs sha256 {digest[:12]}")
    return f"modelgen {__version__} ({'; '.join(parts)})"


class VersionAction(argparse.Action):
    """``--version``: print :func:`version_text` and exit 0 (computed only when asked)."""

    def __init__(self, option_strings: list[str], dest: str = argparse.SUPPRESS,
                 default: str = argparse.SUPPRESS, help: str | None = None) -> None:
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:
        print(version_text())
        parser.exit(0)
