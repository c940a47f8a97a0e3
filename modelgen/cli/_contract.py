"""What every command owes a user whose input is bad: one line, in the words the user typed.

Applied by :func:`modelgen.cli.main` around every command, so that no command module needs an
edit of its own:

* :func:`folder_given` refuses, before the command runs, a folder where a file (or a name) is
  expected, saying so; for a measurement it names ``modelgen batch``, which takes folders;
* :func:`out_of_bounds` refuses, before the command runs, a number outside its option's range
  (``--speed -3``);
* :func:`in_cli_words` rewrites a library's name of a value (``speed_kmh``, ``force=True``) into
  the option the user typed (``--speed``, ``--force``);
* :func:`one_line` folds a message onto one line.
"""

from __future__ import annotations

import argparse
import math
import os
import re
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

MEASUREMENT = "a measurement file (.csv or .mf4)"
#: What a file argument (by its dest) must be: a folder given there is refused, naming this.
FILE_INPUTS = {
    "measurement": MEASUREMENT,
    "measurements": MEASUREMENT,
    "estimate": "an estimate file written by `modelgen estimate`",
    "profile": "a profile file (distance m, elevation m)",
    "road": "a profile file or an OpenCRG surface (.crg)",
    "reference": "a reference profile file",
    "params": "a parameter set name or a parameter file (.toml)",
    "truth_params": "a parameter set name or a parameter file (.toml)",
    "sensors": "a sensor suite name or a sensor file (.toml)",
    "vehicle": "a built-in vehicle or a vehicle file (.py)",
    "name": "a built-in vehicle or a vehicle file (.py)",
}
#: Of these, the ones that take a name as well: a folder there is refused only when the value
#: is written as a path (``sets/``, ``./sets``), so that a folder beside the user that happens
#: to be called ``passenger`` does not shadow the parameter set of that name.
NAME_OR_FILE = {"params", "truth_params", "sensors", "vehicle", "name"}
#: Outputs that are files, by (command, dest): an existing folder there is refused up front
#: (else it is found only when the finished file is moved onto it).
FILE_OUTPUTS = {("simulate", "out"): "a measurement file (.csv or .mf4)",
                ("estimate", "out"): "an estimate file (.csv or .erd)",
                ("identify", "out"): "a parameter file (.toml)",
                ("road", "out"): "a profile file (.csv)",
                ("batch", "geojson"): "a GeoJSON file"}
#: The formats a file output's suffix picks (lower case): another suffix is refused up front
#: (else the writer refuses it after the work).
OUTPUT_SUFFIXES = {("simulate", "out"): (".csv", ".mf4", ".mdf"),
                   ("estimate", "out"): (".csv", ".erd")}
#: What to say about a folder of drives given as a command's positional measurement(s):
#: ``modelgen batch`` takes folders.
BATCH_HINT = {
    ("estimate", "measurement"): "to estimate every drive in it: modelgen batch {0} --out DIR",
    ("identify", "measurements"): "give the drives' files (e.g. {0}/*.csv); to estimate every "
    "drive in it: modelgen batch {0} --out DIR",
}

#: Library names of a value -> the dest of the option that sets it (besides each option's own
#: dest): ``Scenario.speed_kmh`` is ``--speed``.
LIBRARY_NAMES = {
    "speed_kmh": "speed",
    "length_m": "length",
    "rate_hz": "rate",
    "rate": "rate",
    "segment length": "segment",
    "speed range": "speed_range",
    "GPS start": "gps",
}


#: Bounds of numeric options, by dest: (the test, what would be valid). A value the user typed
#: outside them is refused before the command runs (so before any progress line); options a
#: command checks with a message of its own (``iri --segment``, ``road --dx``) are left out.
BOUNDS: dict[str, tuple[Callable[[float], bool], str]] = {
    "speed": (lambda v: v > 0, "> 0 km/h"),
    "length": (lambda v: v > 0, "> 0 m"),
    "rate": (lambda v: v > 0, "> 0 Hz"),
    "noise": (lambda v: v >= 0, "a factor >= 0 (0: noise-free)"),
    "bootstrap": (lambda v: v >= 2, "an integer >= 2 (replicates of the 95 % intervals)"),
    "speed_step": (lambda v: v > 0, "> 0 km/h"),
    "segment_m": (lambda v: v > 0, "> 0 m"),
    "bias": (lambda v: True, "a finite factor"),
    "drift": (lambda v: True, "a finite factor"),
}
#: Word options, by dest: (the valid words, upper case; what would be valid).
WORDS = {"road_class": (frozenset("ABCDEFGH"), "an ISO 8608 class A-H (case-insensitive)")}
#: Options of these names that a command checks itself, with a message of its own.
BOUNDS_EXEMPT = {("iri", "segment"), ("road", "length"), ("road", "road_class")}


def out_of_bounds(command: str, args: argparse.Namespace,
                  actions: Iterable[argparse.Action], argv: Sequence[str]) -> str | None:
    """The one-line refusal of the first typed option outside :data:`BOUNDS` (numbers) or
    :data:`WORDS`, or None.

    Not-a-number and infinite values are refused too (argparse's ``float`` takes ``nan``).
    """
    actions = [a for a in actions if a.option_strings and a.dest in {*BOUNDS, *WORDS}]
    typed = typed_flags(actions, argv)
    for action in actions:
        value = getattr(args, action.dest, None)
        if action.dest not in typed or (command, action.dest) in BOUNDS_EXEMPT:
            continue
        if action.dest in WORDS:
            words, valid = WORDS[action.dest]
            if isinstance(value, str) and value.upper() not in words:
                return f"{typed[action.dest]} must be {valid}, got {value!r}"
            continue
        if not isinstance(value, int | float) or isinstance(value, bool):
            continue
        test, valid = BOUNDS[action.dest]
        if not (math.isfinite(value) and test(value)):
            return f"{typed[action.dest]} must be {valid}, got {value!r}"
    return None


def typed_flags(actions: Iterable[argparse.Action], argv: Sequence[str]) -> dict[str, str]:
    """``{dest: the option string the user typed}`` for every option given in ``argv``."""
    given = {a.split("=", 1)[0] for a in argv if a.startswith("-")}
    out: dict[str, str] = {}
    for action in actions:
        for flag in action.option_strings:
            if flag in given:
                out.setdefault(action.dest, flag)
    return out


def flag_of(action: argparse.Action, typed: dict[str, str]) -> str:
    """The option string to name ``action`` by: the one typed, else its longest."""
    return typed.get(action.dest) or max(action.option_strings, key=len)


def folder_given(command: str, args: argparse.Namespace, actions: Iterable[argparse.Action],
                 argv: Sequence[str]) -> str | None:
    """The one-line refusal of the first folder given where :data:`FILE_INPUTS` or
    :data:`FILE_OUTPUTS` expect a file (or a name), else of an output whose suffix
    :data:`OUTPUT_SUFFIXES` does not know; None when there is neither.

    Parameters
    ----------
    command : str
        The sub-command's name (``estimate``).
    args : argparse.Namespace
        The parsed arguments.
    actions : iterable of argparse.Action
        The sub-command's arguments.
    argv : sequence of str
        The command line as typed (to name the flag the user typed).
    """
    actions = list(actions)
    typed = typed_flags(actions, argv)
    for action in actions:
        what = FILE_OUTPUTS.get((command, action.dest)) or FILE_INPUTS.get(action.dest)
        value = getattr(args, action.dest, None)
        if what is None or value is None:
            continue
        for item in value if isinstance(value, list | tuple) else [value]:
            if not isinstance(item, str | Path) or not Path(item).is_dir():
                continue
            if action.dest in NAME_OR_FILE and not _written_as_path(str(item)):
                continue  # a name; the command says whether it knows it
            named = f"{flag_of(action, typed)} {item}" if action.option_strings else f"{item}"
            message = f"{named} is a folder, not {what}"
            hint = BATCH_HINT.get((command, action.dest))
            if hint is not None:
                message += "; " + hint.format(item)
            return message
    for action in actions:
        suffixes = OUTPUT_SUFFIXES.get((command, action.dest))
        value = getattr(args, action.dest, None)
        if suffixes and value is not None and Path(value).suffix.lower() not in suffixes:
            return (f"{flag_of(action, typed)} {value}: unknown format "
                    f"{Path(value).suffix!r}; valid: {', '.join(suffixes)}")
    return None


def _written_as_path(text: str) -> bool:
    return text in (".", "..") or "/" in text or os.sep in text


def in_cli_words(message: str, actions: Iterable[argparse.Action], argv: Sequence[str]) -> str:
    """``message`` with the library's names of the values the user typed replaced by the
    options that set them.

    ``--force (force=True)`` becomes ``--force``; a typed flag's ``baked=True`` becomes
    ``--baked`` and ``use baked=False`` ``drop --baked``. ``NAME [unit] must ...`` (or
    ``needs``) at the start of the message or of a clause (after ``": "``) becomes ``--flag
    must ...``, for NAME an option's dest (``track_width``) or one of :data:`LIBRARY_NAMES`
    (``speed_kmh``), and only when the user typed that option: a name that came from a file's
    header is left alone.
    """
    message = message.replace("--force (force=True)", "--force")
    actions = [a for a in actions if a.option_strings]
    typed = typed_flags(actions, argv)
    for action in actions:  # a flag's keyword: "baked=True ...; use baked=False"
        if action.nargs == 0 and action.dest in typed:
            flag = typed[action.dest]
            message = re.sub(rf"\buse {action.dest}=False\b", f"drop {flag}", message)
            message = re.sub(rf"\b{action.dest}=True\b", flag, message)
    names = {a.dest: a.dest for a in actions}
    names.update(LIBRARY_NAMES)
    for name in sorted(names, key=len, reverse=True):  # "segment length" before "length"
        dest = names[name]
        if dest not in typed:
            continue
        pattern = rf"(^|: ){re.escape(name)}(?: \[[^\]]*\])? (must|needs)\b"
        message = re.sub(pattern, rf"\g<1>{typed[dest]} \g<2>", message)
    return message


def one_line(message: str) -> str:
    """``message`` on one line: line breaks and runs of blanks become single blanks."""
    return " ".join(str(message).split())
