"""What decides the generated code, hashed: the banners' input hash and a build's cache key.

Reads files and package metadata only: importable without SymPy or CasADi, so a cached build
is found without them.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
from pathlib import Path

from modelgen import __version__
from modelgen.model.vehicle import VehicleModel

PACKAGE_DIR = Path(__file__).resolve().parents[1]
#: The generator's sources: their content decides the generated code.
GENERATOR_SOURCES = ("model/mechanics.py", "model/vehicle.py", "observers/methods.py",
                     "observers/layout.py", "codegen/sympy_casadi.py",
                     "codegen/casadi_model.py", "codegen/truth.py", "codegen/render.py",
                     "codegen/reciprocals.py", "codegen/emit_lanes.py",
                     "codegen/observers/__init__.py", "codegen/observers/common.py",
                     "codegen/observers/step.py", "codegen/observers/smo1.py",
                     "codegen/observers/sta.py", "codegen/observers/hosm.py",
                     "codegen/observers/hosm_model.py")
PINNED = {"casadi": "3.8.2", "sympy": "1.14.0"}


def installed_versions(names: tuple[str, ...] = tuple(PINNED)) -> dict[str, str]:
    """The installed versions of packages (default the pinned CasADi and SymPy), from their
    metadata, without importing them ("not installed" for a missing one)."""
    out = {}
    for name in names:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def generator_digest(h: hashlib._Hash) -> None:
    """Feed the generator's sources and the pinned versions into ``h``."""
    for rel in GENERATOR_SOURCES:
        h.update(rel.encode())
        h.update((PACKAGE_DIR / rel).read_bytes())
    h.update(repr(sorted(installed_versions().items())).encode())


def inputs_hash(model: VehicleModel, with_parameter_sets: bool = True) -> str:
    """SHA-256 over the generator's sources, the vehicle file and (for the variants that bake
    them in) its parameter sets: the hash in every generated file's banner."""
    h = hashlib.sha256()
    generator_digest(h)
    h.update(model.source.path.name.encode())
    h.update(model.source.path.read_bytes())
    if with_parameter_sets:
        for name, path in model.source.parameter_set_files().items():
            h.update(name.encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def modelgen_version() -> str:
    """modelgen's version, as the banners state it."""
    return __version__
