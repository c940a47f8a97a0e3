"""The committed ``generated/`` tree: every built-in vehicle's C and one registry over them.

``generated/<vehicle>/*.c,h,inc`` are :func:`~modelgen.codegen.render.render_vehicle`'s files of
each built-in vehicle, ``generated/registry.c`` the registry over all of them; ``pip install .``
compiles them with ``cext/`` into ``modelgen._core``. :func:`check` regenerates in memory and
lists the differences with a tree; :func:`write` rewrites it.
"""

from __future__ import annotations

import difflib
import os
from pathlib import Path

from modelgen.codegen.render import VehicleFiles, registry, render_vehicle
from modelgen.codegen.sources import PACKAGE_DIR
from modelgen.errors import SpecError
from modelgen.model.library import VEHICLES
from modelgen.model.vehicle import load_model


def render_tree(vehicles: tuple[str, ...] = VEHICLES) -> dict[str, str]:
    """Every file of the generated tree, keyed by its path relative to ``generated/``."""
    parts: list[VehicleFiles] = [render_vehicle(load_model(v)) for v in vehicles]
    files = {f"{p.vehicle}/{name}": text for p in parts for name, text in p.files.items()}
    files["registry.c"] = registry(parts)
    return files


def checkout_of(out_dir: Path) -> Path | None:
    """The source checkout a ``generated/`` folder belongs to (its parent, when that holds the
    package's sources), or None."""
    root = out_dir.resolve().parent
    return root if (root / "modelgen" / "codegen" / "render.py").is_file() else None


def check_generator_is(out_dir: Path) -> None:
    """Refuse to compare or write ``out_dir`` with a generator that is not its checkout's.

    A non-editable install imports the installed package; its generator says nothing about an
    edited checkout beside it. The running generator is accepted when it is the checkout's, or
    when every source file of the checkout's package (Python files, parameter sets) is
    byte-identical to the running one's.

    Raises
    ------
    SpecError
        Naming both places, the first file that differs and how to run the checkout's
        generator.
    """
    root = checkout_of(out_dir)
    if root is None or os.path.realpath(root / "modelgen") == os.path.realpath(PACKAGE_DIR):
        return
    theirs, ours = _package_files(root / "modelgen"), _package_files(PACKAGE_DIR)
    differ = sorted(rel for rel in set(theirs) | set(ours) if theirs.get(rel) != ours.get(rel))
    if differ:
        raise SpecError(
            f"{out_dir} belongs to the checkout {root}, whose sources differ from the modelgen "
            f"running from {PACKAGE_DIR} (first: {differ[0]}); run the checkout's generator: "
            f"`cd {root} && python -m modelgen generate` (or install the checkout editable: "
            "pip install -e .)")


def _package_files(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*")
            if p.is_file() and p.suffix in (".py", ".toml") and "__pycache__" not in p.parts}


def write(out_dir: Path, files: dict[str, str]) -> list[str]:
    """Write the generated tree to ``out_dir`` (stale extra files removed); returns paths.

    Each file is written to a temporary name and renamed, so a file is never half-written.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    for stale in _existing(out_dir) - set(files):
        (out_dir / stale).unlink()
    for rel, text in files.items():
        path = out_dir / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            tmp = path.with_suffix(path.suffix + ".tmp")
            tmp.write_text(text, encoding="utf-8")
            tmp.replace(path)
    for folder in sorted((p for p in out_dir.iterdir() if p.is_dir()), reverse=True):
        if not any(folder.iterdir()):
            folder.rmdir()
    return sorted(files)


def _existing(out_dir: Path) -> set[str]:
    return {p.relative_to(out_dir).as_posix() for p in out_dir.rglob("*")
            if p.is_file() and p.suffix in (".c", ".h", ".inc")}


def check(out_dir: Path, files: dict[str, str]) -> list[str]:
    """Differences between ``out_dir`` and ``files`` (empty when up to date).

    Each entry is one line: ``missing: PATH``, ``extra: PATH`` or ``stale: PATH`` followed
    by the first lines of a unified diff.
    """
    present = _existing(out_dir) if out_dir.is_dir() else set()
    problems = [f"missing: {p}" for p in sorted(set(files) - present)]
    problems += [f"extra: {p}" for p in sorted(present - set(files))]
    for rel in sorted(set(files) & present):
        old = (out_dir / rel).read_text(encoding="utf-8")
        if old != files[rel]:
            diff = difflib.unified_diff(old.splitlines(), files[rel].splitlines(),
                                        f"committed/{rel}", f"generated/{rel}", lineterm="", n=1)
            problems.append(f"stale: {rel}\n" + "\n".join(list(diff)[:12]))
    return problems
