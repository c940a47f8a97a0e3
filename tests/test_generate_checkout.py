"""`modelgen generate [--check]` reads the tree it is asked about: run by a modelgen installed
elsewhere on a checkout's generated/ folder, it refuses with a clear message instead of
comparing the installed generator's output with the edited checkout; a checkout whose sources
are the running package's (a fresh, non-editable install of it) is checked as usual."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_generate_check_refuses_another_checkout(tmp_path):
    checkout = tmp_path / "checkout"
    (checkout / "modelgen" / "codegen").mkdir(parents=True)
    (checkout / "modelgen" / "codegen" / "render.py").write_text("# an edited generator\n")
    (checkout / "generated").mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    for args in (["--check"], []):
        run = subprocess.run([sys.executable, "-m", "modelgen", "generate", *args, "--out",
                              str(checkout / "generated")], capture_output=True, text=True,
                             env=env, cwd=tmp_path, timeout=300, check=False)
        assert run.returncode == 1, run.stderr
        assert f"belongs to the checkout {checkout}, whose sources differ" in run.stderr
        assert "python -m modelgen generate" in run.stderr
        assert not any((checkout / "generated").iterdir())  # nothing written


def test_generate_check_passes_on_its_own_tree():
    """The checkout's tree is up to date with the installed generator (the staleness test of
    tests/test_codegen.py, here through the command and the checkout guard: the installed
    package is this checkout, editable or a non-editable install of the same sources)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    run = subprocess.run([sys.executable, "-m", "modelgen", "generate", "--check", "--out",
                          str(ROOT / "generated")], capture_output=True, text=True, cwd=ROOT,
                         env=env, timeout=600, check=False)
    assert run.returncode == 0, run.stderr
    assert "files up to date" in run.stderr
