"""The command line's contract with a user (issue 30, part 6), through ``modelgen.cli.main``
in-process.

Bad input: exit 1 (2 for a usage error argparse finds), exactly one line on stderr and nothing
before it (no progress line, no traceback), the option named as the user typed it (``--speed``,
not ``speed_kmh``; ``--force``, not ``force=True``), and nothing written: the folder holding
the output is listed before and after, hidden temporary files included. ``--help`` states every
option's default and choices; ``--version`` names the package and the compiled core.
"""

from __future__ import annotations

import argparse
import platform
import re
import shutil
from pathlib import Path

import pytest
from _shared import subcommands

from modelgen import __version__
from modelgen.cli import build_parser, main
from modelgen.cli._contract import in_cli_words


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """A 50 m quarter-car drive (m.csv) and its estimate (e.csv)."""
    d = tmp_path_factory.mktemp("contract")
    assert main(["-q", "simulate", "--scenario", "quarter-car", "--length", "50",
                 "--out", str(d / "m.csv")]) == 0
    assert main(["-q", "estimate", str(d / "m.csv"), "--out", str(d / "e.csv")]) == 0
    return d


@pytest.fixture
def work(drive, tmp_path, monkeypatch):
    """A clean current folder with m.csv, e.csv and an empty folder ``drives``."""
    for name in ("m.csv", "e.csv"):
        shutil.copy(drive / name, tmp_path / name)
    (tmp_path / "drives").mkdir()
    monkeypatch.chdir(tmp_path)
    return tmp_path


def tree(folder: Path) -> list[str]:
    """Every entry under ``folder`` (hidden temporary files included), with sizes."""
    return sorted(f"{p.relative_to(folder)} {p.stat().st_size if p.is_file() else '/'}"
                  for p in folder.rglob("*"))


def run(capsys, caplog, argv):
    """Exit code, stdout, and every line the user sees on stderr (prints and log records)."""
    caplog.clear()
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's usage errors and --help
        code = exc.code
    out, err = capsys.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    return code, out, lines + [r.getMessage() for r in caplog.records]


# (argv, exit code, fragments the one line must hold)
BAD = [
    # simulate: every one of these used to print "simulating ..." before the error
    (["simulate", "--scenario", "quarter-car", "--length", "50", "--speed", "-5", "--out",
      "s.csv"], 1, ["modelgen simulate: error: ", "--speed must be > 0 km/h", "-5"]),
    (["simulate", "--scenario", "quarter-car", "--rate", "0", "--out", "s.csv"], 1,
     ["--rate must be > 0 Hz"]),
    (["simulate", "--scenario", "quarter-car", "--noise", "-1", "--out", "s.csv"], 1,
     ["--noise must be"]),
    (["simulate", "--scenario", "quarter-car", "--length", "50", "--sensors", "nosuch", "--out",
      "s.csv"], 1, ["unknown sensor suite 'nosuch'"]),
    (["simulate", "--scenario", "quarter-car", "--length", "0.001", "--out", "s.csv"], 1,
     ["--length 0.001 m gives one sample", "more than 0.01 m"]),
    (["simulate", "--scenario", "quarter-car", "--truth-params", "nosuch", "--out", "s.csv"],
     1, ["unknown parameter set 'nosuch'"]),
    (["simulate", "--scenario", "quarter-car", "--perturb", "nosuch=1.2", "--out", "s.csv"],
     1, ["perturbation 'nosuch' selects no parameter"]),
    (["simulate", "--scenario", "quarter-car", "--dropouts", "5/1", "--out", "s.csv"], 1,
     ["--dropouts", "0 < SECONDS < EVERY"]),
    (["simulate", "--scenario", "quarter-car", "--bias", "nan", "--out", "s.csv"], 1,
     ["--bias must be a finite factor"]),
    (["simulate", "--vehicle", "quarter_car", "--class", "Z", "--out", "s.csv"], 1,
     ["--class must be an ISO 8608 class A-H"]),
    (["simulate", "--scenario", "quarter-car", "--gps", "99,0", "--out", "s.csv"], 1,
     ["--gps needs"]),
    (["simulate", "--scenario", "quarter-car", "--out", "s.txt"], 1,
     ["--out s.txt", "'.txt'", ".csv", ".mf4"]),
    (["simulate", "--scenario", "quarter-car", "--out", "drives", "--force"], 1,
     ["--out drives is a folder"]),
    (["simulate", "--scenario", "quarter-car", "--speed", "fast", "--out", "s.csv"], 2,
     ["modelgen simulate: error: ", "--speed", "'fast'", "modelgen simulate --help"]),
    # estimate
    (["estimate", "m.csv", "--out", "e.csv"], 1, ["e.csv already exists", "--force"]),
    (["estimate", "m.csv", "--speed", "0", "--out", "x.csv"], 1, ["--speed must be > 0 km/h"]),
    (["estimate", "m.csv", "--road-class", "Q", "--out", "x.csv"], 1,
     ["--road-class must be an ISO 8608 class"]),
    (["estimate", "drives", "--out", "x.csv"], 1,
     ["drives is a folder", "measurement file", "modelgen batch drives"]),
    (["estimate", "m.csv", "--params", "drives/", "--out", "x.csv"], 1,
     ["--params drives/ is a folder", "parameter"]),
    (["estimate", "m.csv", "--sensors", "./drives", "--out", "x.csv"], 1,
     ["--sensors ./drives is a folder", "sensor"]),
    # a folder that happens to bear a name is not taken for the path: the name is looked up
    (["estimate", "m.csv", "--params", "drives", "--out", "x.csv"], 1,
     ["unknown parameter set 'drives'"]),
    (["estimate", "m.csv", "--out", "x.out"], 1, ["--out x.out", ".csv", ".erd"]),
    (["estimate", "m.csv", "--baked", "--params", "golden", "--out", "x.csv"], 1,
     ["--baked runs the variant", "drop --baked for 'golden'"]),
    (["estimate", "m.csv", "--out", "x.csv", "--bogus"], 2,
     ["modelgen estimate: error: ", "--bogus"]),
    (["estimate", "m.csv"], 2, ["--out"]),
    # batch: refused before any drive runs, nothing written at --out
    (["batch", "m.csv", "--speed", "-3", "--out", "b"], 1, ["--speed must be > 0 km/h"]),
    (["batch", "m.csv", "--vehicle", "nosuch", "--out", "b"], 1, ["unknown vehicle 'nosuch'"]),
    (["batch", "m.csv", "--vehicle", "quarter_car", "--params", "nosuch", "--out", "b"], 1,
     ["unknown parameter set 'nosuch'"]),
    (["batch", "m.csv", "--road-class", "Q", "--out", "b"], 1, ["--road-class must be"]),
    (["batch", "m.csv", "--geojson", "drives", "--out", "b"], 1,
     ["--geojson drives is a folder"]),
    # report
    (["report", "e.csv", "--segment", "-5", "--out", "r"], 1, ["--segment must be"]),
    (["report", "drives", "--out", "r"], 1, ["drives is a folder", "estimate"]),
    (["report", "e.csv", "--measurement", "drives", "--out", "r"], 1,
     ["--measurement drives is a folder"]),
    # identify
    (["identify", "m.csv", "--params", "passenger", "--bootstrap", "1", "--out", "i.toml"], 1,
     ["--bootstrap must be an integer >= 2"]),
    (["identify", "drives", "--params", "passenger", "--out", "i.toml"], 1,
     ["drives is a folder", "modelgen batch drives"]),
    (["identify", "m.csv", "--params", "passenger", "--road", "drives", "--out", "i.toml"], 1,
     ["--road drives is a folder", "profile"]),
    # export
    (["export", "quarter_car", "--rate", "-1", "--out", "x"], 1, ["--rate must be > 0 Hz"]),
    (["export", "quarter_car", "--speed-step", "0", "--out", "x"], 1, ["--speed-step must be"]),
    # iri, psd
    (["iri", "drives"], 1, ["drives is a folder", "profile file"]),
    (["iri", "e.csv", "--units", "km"], 2, ["--units", "'km'"]),
    (["psd", "drives"], 1, ["drives is a folder"]),
    (["psd", "e.csv", "--column", "road_wheel_m", "--segment-m", "-4"], 1,
     ["--segment-m must be > 0 m"]),
    # road, check, model
    (["road", "--class", "C", "--length", "-1", "--out", "r.csv"], 1, ["--length must be"]),
    (["road", "--class", "C", "--length", "100", "--track-width", "-1", "--out", "r.csv"], 1,
     ["--track-width must be"]),
    (["road", "--class", "C", "--length", "100", "--out", "drives", "--force"], 1,
     ["--out drives is a folder"]),
    (["check", "drives/"], 1, ["drives/ is a folder", "vehicle"]),
    (["model", "quarter_car", "--params", "drives/"], 1, ["--params drives/ is a folder"]),
    (["no-such-command"], 2, ["modelgen: error: ", "no-such-command"]),
]
#: Library names of values that must never reach a user of the command line.
LEAKS = ("force=True", "baked=", "speed_kmh", "length_m", "rate_hz", "road_class",
         "track_width", "faults.", "Traceback")


@pytest.mark.parametrize(("argv", "code", "fragments"), BAD,
                         ids=[" ".join(a) for a, _, _ in BAD])
def test_bad_input_is_one_line_and_writes_nothing(work, capsys, caplog, argv, code, fragments):
    before = tree(work)
    got, out, lines = run(capsys, caplog, argv)
    assert got == code, lines
    assert len(lines) == 1, lines
    assert out == ""
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    for leak in LEAKS:
        assert leak not in lines[0], (leak, lines[0])
    assert tree(work) == before


def test_names_from_a_file_are_not_taken_for_options():
    """Only a value the user typed is renamed after its option."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    actions = sub.choices["estimate"]._actions
    message = "m.csv: speed_kmh must be > 0, got 0.0"
    assert in_cli_words(message, actions, ["m.csv", "--out", "e.csv"]) == message
    assert in_cli_words(message, actions, ["m.csv", "--speed=0", "--out", "e.csv"]) == \
        "m.csv: --speed must be > 0, got 0.0"
    assert in_cli_words("x already exists; use --force (force=True) to overwrite it", actions,
                        []) == "x already exists; use --force to overwrite it"


def test_an_unexpected_exception_is_one_line(work, capsys, caplog, monkeypatch):
    """A bug still gives one line (exit 1), no traceback unless --verbose."""
    import modelgen.cli.models as models

    def broken(args):
        raise TypeError("unsupported operand\ntype(s)")

    monkeypatch.setattr(models, "run", broken)
    code, out, lines = run(capsys, caplog, ["models"])
    assert code == 1 and out == ""
    assert lines == ["modelgen models: error: unexpected TypeError: unsupported operand type(s) "
                     "(a bug: rerun with --verbose for the traceback and report it with "
                     "`modelgen --version`)"]
    code, _, lines = run(capsys, caplog, ["-v", "models"])
    assert code == 1 and any("Traceback" in line for line in lines)


def test_version(capsys):
    from modelgen import _core

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"modelgen {__version__} (Python {platform.python_version()}; ")
    assert f"core {len(_core.names())} observers, layouts sha256 " in out
    assert len(out.splitlines()) == 1


# ---------------------------------------------------------------- --help

def spellings(value):
    """How a help text may write a default: 100 for 100.0, 1e6 for 1000000, x for Path('x')."""
    out = {str(value)}
    if isinstance(value, int | float):
        out |= {f"{value:g}", re.sub(r"e\+0*", "e", f"{value:.0e}")}
    if isinstance(value, Path):
        out.add(value.name)
    return out


def shown_help(parser, action):
    """The help text ``--help`` prints for ``action``, on one line, without the option's name
    and metavar (whose ``{a,b}`` would list the choices anyway)."""
    formatter = parser._get_formatter()
    block = formatter._format_action(action)
    head = formatter._format_action_invocation(action)
    return " ".join(block.replace(head, "", 1).split())


def test_every_option_states_its_default_and_choices(monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    checked = 0
    for path, sub in subcommands(build_parser()):
        for action in sub._actions:
            if action.help == argparse.SUPPRESS or action.nargs == 0 or \
                    isinstance(action, argparse._SubParsersAction):
                continue  # --help, flags (False by default) and the sub-command lists
            text = shown_help(sub, action)
            where = (path, action.option_strings or action.dest, text)
            default = action.default
            if default is not None and not isinstance(default, bool):
                assert "default" in text, where
                assert "(default)" in text or any(s in text for s in spellings(default)), where
                checked += 1
            if action.choices is not None:
                for choice in action.choices:
                    assert str(choice) in text, (*where, choice)
                checked += 1
            assert text.count("(default") <= 1 and text.count("default:") <= 1, where
    assert checked > 50  # every command's options, not a parser that lost its arguments


def test_usage_errors_of_nested_commands_are_one_line(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bench", "speed", "--no-such-option"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err == ("modelgen bench speed: error: unrecognized arguments: --no-such-option "
                   "(usage: modelgen bench speed --help)\n")


def test_help_prints_what_argparse_alone_would_not(capsys):
    """An option without help text gets its choices and default; one whose text names its
    default gets only the choices, in the same parenthesis."""
    with pytest.raises(SystemExit) as exc:
        main(["estimate", "--help"])
    assert exc.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "--scheme {explicit,implicit} (choices: explicit, implicit; default: implicit)" in out
    assert "or a baseline (default: sta; choices: smo1, sta, hosm," in out
