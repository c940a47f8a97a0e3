"""Build a vehicle into a compiled core: derive, generate, compile, verify, cache.

``build(vehicle)`` turns a vehicle file into an extension module of its own, through the same
generator as the committed ``generated/`` tree of the built-in vehicles:

1. derive: the SymPy Lagrangian and its checks (:mod:`modelgen.model.validation`);
2. generate: every observer (all methods x schemes, double and float) and the model and truth
   functions as C (:func:`~modelgen.codegen.render.render_vehicle`), with their registry;
3. compile: with the system C compiler, as the built-in core is (:mod:`modelgen.codegen.compile`);
4. verify: the compiled core against the NumPy oracle on a short drive
   (:mod:`modelgen.codegen.verify`), every deviation printed.

Each stage logs one line with its time. The result is cached per user (``MODELGEN_CACHE``,
else the platform's user cache folder, ``~/.cache/modelgen`` on Linux) under a key over the
vehicle file's content, the generator's sources, the pinned CasADi and SymPy versions, the
extension's C sources and flags, modelgen's version and the Python ABI: a second call with
an unchanged file loads the cached module without SymPy or CasADi. A build is made in a
temporary folder and renamed into place only once it has passed verification, so a failed
build leaves nothing behind. The cores of user builds take their parameters at run time (one
build serves every parameter file); the variants with parameters baked in are the committed
tree's and the ECU export's.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import logging
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

from modelgen.codegen.compile import cext_dir, compile_extension, extension_suffix
from modelgen.codegen.sources import generator_digest, modelgen_version
from modelgen.errors import SpecError
from modelgen.model.parameters import ParameterSet
from modelgen.model.vehicle import VehicleModel

log = logging.getLogger("modelgen")
CACHE_ENV = "MODELGEN_CACHE"
MANIFEST = "build.json"
_LOADED: dict[str, ModuleType] = {}


def cache_root() -> Path:
    """Where builds are cached: ``$MODELGEN_CACHE``, else the user cache folder."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV]).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_dir("modelgen")) / "vehicles"


def build_key(model: VehicleModel) -> str:
    """The cache key of a vehicle's build (module doc): hex sha256."""
    h = hashlib.sha256()
    generator_digest(h)
    h.update(model.source.path.read_bytes())
    cext = cext_dir()
    for path in sorted(cext.iterdir()):
        if path.suffix in (".c", ".h", ".txt"):
            h.update(path.name.encode())
            h.update(path.read_bytes())
    h.update(f"{modelgen_version()} {extension_suffix()} {sys.version}".encode())
    return h.hexdigest()


def module_name(model: VehicleModel, key: str) -> str:
    """The extension module's name (unique per vehicle and key)."""
    return f"mg_core_{model.name}_{key[:16]}"


def build_dir(model: VehicleModel, key: str) -> Path:
    """The cache folder of one build."""
    return cache_root() / f"{model.name}-{key[:16]}"


def load_module(path: Path, name: str) -> ModuleType:
    """Import a compiled core from its file (once per process)."""
    if name in _LOADED:
        return _LOADED[name]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise SpecError(f"{path}: not a loadable extension module")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    _LOADED[name] = module
    return module


def cached(model: VehicleModel) -> ModuleType | None:
    """The cached core of a vehicle, or None when it is not built."""
    key = build_key(model)
    folder = build_dir(model, key)
    name = module_name(model, key)
    path = folder / f"{name}{extension_suffix()}"
    if not (folder / MANIFEST).is_file() or not path.is_file():
        return None
    return load_module(path, name)


def ensure_built(model: VehicleModel, params: ParameterSet | None = None) -> ModuleType:
    """The vehicle's core: from the cache, else built now (module doc)."""
    module = cached(model)
    if module is not None:
        return module
    return build(model, params)[0]


def _stage(name: str, report: Callable[[str], None]) -> Callable[[str], None]:
    start = time.perf_counter()

    def done(detail: str) -> None:
        report(f"{name:<9} {time.perf_counter() - start:6.1f} s  {detail}")

    return done


def build(model: VehicleModel, params: ParameterSet | None = None, *,
          force: bool = False, report: Callable[[str], None] | None = None
          ) -> tuple[ModuleType, dict[str, Any]]:
    """Build (or, unless ``force``, load from the cache) a vehicle's compiled core.

    Parameters
    ----------
    model : VehicleModel
    params : ParameterSet, optional
        The parameters of the verification drive (default: the vehicle's default set).
    force : bool
        Rebuild even when the cache holds the build.
    report : callable, optional
        Receives one line per stage (default: the ``modelgen`` logger at INFO).

    Returns
    -------
    module, manifest
        The loaded core and its build record (stages, times, verification deviations).

    Raises
    ------
    SpecError
        One line naming what failed: the vehicle file, the generator, the compiler (its first
        error) or the verification (every deviation beyond its tolerance).
    """
    report = report or log.info
    key = build_key(model)
    folder = build_dir(model, key)
    name = module_name(model, key)
    if not force:
        module = cached(model)
        if module is not None:
            manifest = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
            report(f"cached    {folder}")
            return module, manifest
    params = model.load_parameters() if params is None else params
    root = cache_root()
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{model.name}-", dir=root))
    try:
        module, manifest = _build_into(model, params, key, name, tmp, report)
        if build_key(model) != key:
            # the generator's sources (or the vehicle file) changed on disk while this build
            # ran: what it generated may come from either version, so it must not be cached
            # under either key
            raise SpecError(f"{model.source.path}: modelgen's generator sources or the vehicle "
                            "file changed while the build ran; nothing was cached: restart "
                            "Python and build again")
        if folder.exists():
            shutil.rmtree(folder)
        os.replace(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    report(f"built     {folder}")
    return module, manifest


def _build_into(model: VehicleModel, params: ParameterSet, key: str, name: str, out: Path,
                report: Callable[[str], None]) -> tuple[ModuleType, dict[str, Any]]:
    from modelgen.codegen.render import registry, render_vehicle
    from modelgen.codegen.verify import require, verify_core

    done = _stage("derive", report)
    equations = model.equations
    done(f"{model.name}: {len(model.coordinates)} coordinates, {len(model.inputs)} inputs, "
         f"M {equations.M.shape[0]}x{equations.M.shape[1]}")
    done = _stage("generate", report)
    try:
        part = render_vehicle(model, baked=False)
    except SpecError as exc:  # e.g. an expression CasADi has no counterpart for
        raise SpecError(f"{model.source.path}: {exc}") from None
    src = out / "src"
    src.mkdir()
    for rel, text in {**part.files, "registry.c": registry([part])}.items():
        (src / rel).write_text(text, encoding="utf-8")
    sources = sorted(src.glob("*.c"))
    done(f"{len(part.files) + 1} files in {src.name}/")
    done = _stage("compile", report)
    try:
        path = compile_extension(name, sources, src, out)
    except SpecError as exc:
        raise SpecError(f"{model.source.path}: {exc}") from None
    for obj in out.glob("*.o"):
        obj.unlink()
    done(f"{len(sources) + 1} files -> {path.name}")
    done = _stage("verify", report)
    module = load_module(path, name)
    checks = verify_core(module, model, params)
    worst = max(checks, key=lambda c: c.deviation / c.tolerance)
    for c in checks:
        log.debug("verify %-40s %.3g (tolerance %g)", c.name, c.deviation, c.tolerance)
    require(checks, str(model.source.path))
    done(f"{len(checks)} comparisons with the oracle, all within tolerance (closest: "
         f"{worst.name} {worst.deviation:.2g} of {worst.tolerance:g})")
    manifest = {"vehicle": model.name, "vehicle_file": str(model.source.path),
                "vehicle_sha256": model.source.sha256, "key": key, "module": path.name,
                "verification_parameters": params.path,
                "verification": [{"name": c.name, "deviation": c.deviation,
                                  "tolerance": c.tolerance} for c in checks]}
    (out / MANIFEST).write_text(json.dumps(manifest, indent=2), encoding="utf-8")
    # The module was loaded from the temporary folder; the file is renamed with its folder, and
    # the loaded module stays valid (the mapping follows the inode).
    return module, manifest
