"""The vehicle library: built-in vehicle files and a user's own, loaded the same way.

A vehicle file (docs/vehicles.md) defines ``NAME``, ``COORDINATES``, ``COORDINATE_UNITS``,
``INPUTS``, ``PARAMETERS`` (importable without SymPy) and ``define()``, which returns the
:class:`~modelgen.model.mechanics.VehicleDefinition`. It may set ``SENSOR_SUITES`` (channel lists
by suite name, :mod:`modelgen.world.sensors`) and ``PARAMETER_SETS_FROM`` (another built-in
vehicle whose parameter sets it reads).

The built-in files live in :mod:`modelgen.model.vehicles`, their parameter sets in
``modelgen/model/vehicles/params/<vehicle>/*.toml``. A user's vehicle is a path to a ``.py``
file; its default parameter set is the ``.toml`` file of the same stem beside it.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import re
import sys
import traceback
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import ModuleType

from modelgen.errors import SpecError

BUILTIN_DIR = Path(__file__).parent / "vehicles"
PARAMS_DIR = BUILTIN_DIR / "params"
#: Names every vehicle file must define.
REQUIRED = ("NAME", "COORDINATES", "COORDINATE_UNITS", "INPUTS", "PARAMETERS", "define")
COORDINATE_UNIT_VALUES = ("m", "rad")
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def builtin_vehicles() -> tuple[str, ...]:
    """The names of the built-in vehicles (the files of :mod:`modelgen.model.vehicles`), sorted."""
    return tuple(sorted(p.stem for p in BUILTIN_DIR.glob("*.py") if p.stem != "__init__"))


VEHICLES = builtin_vehicles()


@dataclass(frozen=True)
class VehicleSource:
    """A loaded vehicle file.

    Attributes
    ----------
    name : str
        The file's ``NAME``.
    path : Path
        The file.
    module : module
        The executed file.
    builtin : bool
        Whether it ships with modelgen.
    sha256 : str
        Hash of the file's bytes: what a measurement simulated from it records.
    """

    name: str
    path: Path
    module: ModuleType
    builtin: bool
    sha256: str

    def parameter_set_files(self) -> dict[str, Path]:
        """The named parameter sets: name -> TOML file."""
        if self.builtin:
            folder = PARAMS_DIR / getattr(self.module, "PARAMETER_SETS_FROM", self.name)
            return {p.stem: p for p in sorted(folder.glob("*.toml"))}
        beside = self.path.with_suffix(".toml")
        return {beside.stem: beside} if beside.is_file() else {}

    def default_parameter_set(self) -> str | None:
        """The set used when none is named: the first built-in one that is not ``golden``, or a
        user file's ``<stem>.toml``; None when there is none."""
        names = [n for n in self.parameter_set_files() if n != "golden"]
        return names[0] if names else None


def is_vehicle_path(spec: str | Path) -> bool:
    """Whether ``spec`` names a vehicle file rather than a built-in vehicle."""
    return Path(spec).suffix == ".py" or "/" in str(spec) or "\\" in str(spec)


def load_vehicle_source(spec: str | Path) -> VehicleSource:
    """Load a built-in vehicle by name, or a vehicle file by path.

    Raises
    ------
    SpecError
        One line naming the file (and line) at fault: an unknown name, a missing file, a syntax
        error, an exception while executing it, a missing or malformed required name.
    """
    if not is_vehicle_path(spec):
        if str(spec) not in VEHICLES:
            raise SpecError(f"unknown vehicle {str(spec)!r}; valid: {', '.join(VEHICLES)} or a "
                            "path to a vehicle file (.py, docs/vehicles.md)")
        return _builtin(str(spec))
    path = Path(spec).expanduser().resolve()
    if not path.is_file():
        raise SpecError(f"{spec}: no such vehicle file")
    if path.suffix != ".py":
        raise SpecError(f"{spec}: a vehicle file is a Python file ending in .py")
    data = path.read_bytes()
    return _from_file(path, hashlib.sha256(data).hexdigest())


@cache
def _builtin(name: str) -> VehicleSource:
    module = importlib.import_module(f"modelgen.model.vehicles.{name}")
    path = Path(module.__file__ or "")
    source = VehicleSource(getattr(module, "NAME", name), path, module, True,
                           hashlib.sha256(path.read_bytes()).hexdigest())
    check_vehicle_module(source)
    return source


@cache
def _from_file(path: Path, sha256: str) -> VehicleSource:
    # One module per file content: an edited file is a new vehicle, never a stale one.
    module_name = f"modelgen_vehicle_{sha256[:16]}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise SpecError(f"{path}: cannot be loaded as a Python file")
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except SyntaxError as exc:
        raise SpecError(f"{path}:{exc.lineno}: syntax error: {exc.msg}") from None
    except Exception as exc:  # noqa: BLE001 - any failure of a user's file is reported as such
        raise SpecError(f"{path}:{_line_in(exc, path)}: {type(exc).__name__} while loading the "
                        f"vehicle file: {exc}") from None
    sys.modules[module_name] = module
    source = VehicleSource(str(getattr(module, "NAME", "")), path, module, False, sha256)
    check_vehicle_module(source)
    return source


def _line_in(exc: BaseException, path: Path) -> str:
    """The line of ``path`` where ``exc`` was raised ('?' if it is not in the file)."""
    for frame in reversed(traceback.extract_tb(exc.__traceback__)):
        if Path(frame.filename) == path:
            return str(frame.lineno)
    return "?"


def check_vehicle_module(source: VehicleSource) -> None:
    """The metadata a vehicle file must define, without running ``define()`` (SpecError)."""
    from modelgen.model.mechanics import Parameter

    m, where = source.module, str(source.path)
    missing = [n for n in REQUIRED if not hasattr(m, n)]
    if missing:
        raise SpecError(f"{where}: the vehicle file does not define {', '.join(missing)} "
                        f"(a vehicle file defines {', '.join(REQUIRED)}; docs/vehicles.md)")
    if not (isinstance(m.NAME, str) and _IDENTIFIER.match(m.NAME)):
        raise SpecError(f"{where}: NAME must be an identifier (letters, digits, _), got "
                        f"{m.NAME!r}")
    for key in ("COORDINATES", "COORDINATE_UNITS", "INPUTS"):
        value = getattr(m, key)
        if not (isinstance(value, tuple | list) and value and
                all(isinstance(v, str) and _IDENTIFIER.match(v) for v in value)):
            raise SpecError(f"{where}: {key} must be a non-empty tuple of identifiers, got "
                            f"{value!r}")
    if len(m.COORDINATE_UNITS) != len(m.COORDINATES):
        raise SpecError(f"{where}: COORDINATE_UNITS has {len(m.COORDINATE_UNITS)} entries for "
                        f"{len(m.COORDINATES)} COORDINATES")
    bad_units = [u for u in m.COORDINATE_UNITS if u not in COORDINATE_UNIT_VALUES]
    if bad_units:
        raise SpecError(f"{where}: COORDINATE_UNITS {bad_units} unknown; valid: "
                        f"{', '.join(COORDINATE_UNIT_VALUES)}")
    for key in ("COORDINATES", "INPUTS"):
        names = list(getattr(m, key))
        if len(set(names)) != len(names):
            raise SpecError(f"{where}: {key} repeats a name: {names}")
    params = m.PARAMETERS
    if not isinstance(params, tuple | list) or not all(isinstance(p, Parameter)
                                                       for p in params):
        raise SpecError(f"{where}: PARAMETERS must be a tuple of modelgen.mechanics.Parameter")
    for p in params:
        if not (isinstance(p.name, str) and _IDENTIFIER.match(p.name)):
            raise SpecError(f"{where}: parameter name {p.name!r} is not an identifier")
        if not (isinstance(p.unit, str) and p.unit.strip()):
            raise SpecError(f"{where}: parameter {p.name!r} has no unit; give its SI unit "
                            "(e.g. Parameter('m', 'kg', 'body mass'))")
    names = [p.name for p in params]
    if len(set(names)) != len(names):
        raise SpecError(f"{where}: PARAMETERS repeats a name: {names}")
    clash = sorted(set(names) & set(m.COORDINATES))
    if clash:
        raise SpecError(f"{where}: parameter name(s) {clash} are also coordinates")
    if not callable(m.define):
        raise SpecError(f"{where}: define must be a function returning a VehicleDefinition")
