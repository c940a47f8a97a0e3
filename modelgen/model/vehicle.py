"""VehicleModel: a vehicle's metadata, its symbolic equations and their numeric evaluation.

``VehicleModel(name_or_path)`` holds the metadata of a vehicle file (coordinates, inputs,
parameter layout, sensor suites) without SymPy; the symbolic definition, the derived equations,
the geometry and the numeric functions are built on first use (SymPy is imported then) and
cached. :class:`LinearModel` holds numeric M, B, K, C, D; :class:`Geometry` where the wheels run
and how the body points above them move. The runtime takes both from the compiled core instead
(:func:`modelgen.runtime.core.compiled_model`); these SymPy-based ones are the independent
check.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError
from modelgen.model.library import VehicleSource, is_vehicle_path, load_vehicle_source
from modelgen.model.parameters import ParameterSet, load_parameter_file

Array = NDArray[np.float64]
TRACKS = ("left", "right")


@dataclass(frozen=True)
class LinearModel:
    """The linearization M q'' + B q' + K q = C u + D u' at numeric parameter values.

    Attributes
    ----------
    M, B, K : ndarray, (n_q, n_q)
        Mass (kg, kg m^2), damping and stiffness matrices in SI units.
    C, D : ndarray, (n_q, n_u)
        Tyre stiffness and damping on the wheel rows (zero elsewhere).
    coordinates, inputs : tuple of str
    wheel_rows : tuple of int, length n_u
        The coordinate index each road input acts on.
    """

    M: Array
    B: Array
    K: Array
    C: Array
    D: Array
    coordinates: tuple[str, ...]
    inputs: tuple[str, ...]
    wheel_rows: tuple[int, ...]

    def tyres(self) -> tuple[Array, Array]:
        """Tyre stiffness k_t (N/m) and damping c_t (N s/m) of each road input, (n_u,) each:
        the entries of C and D on the input's wheel row."""
        rows, cols = list(self.wheel_rows), range(len(self.wheel_rows))
        return self.C[rows, cols].copy(), self.D[rows, cols].copy()

    def state_space(self) -> tuple[Array, Array]:
        """First-order form x' = A x + E [u; u'] with x = [q; q'].

        Returns
        -------
        A : ndarray, (2 n_q, 2 n_q)
        E : ndarray, (2 n_q, 2 n_u)
        """
        n, m = self.C.shape
        Minv = np.linalg.inv(self.M)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ self.K, -Minv @ self.B]])
        E = np.block([[np.zeros((n, 2 * m))], [Minv @ self.C, Minv @ self.D]])
        return A, E

    def frequency_response(self, frequency_hz: NDArray[np.float64]) -> NDArray[np.complex128]:
        """Complex gain from road inputs to coordinates, shape (n_f, n_q, n_u).

        H(w) = (K - w^2 M + i w B)^-1 (C + i w D), w = 2 pi f.
        """
        w = 2 * np.pi * np.asarray(frequency_hz, dtype=float)
        out = np.empty((w.size, *self.C.shape), dtype=complex)
        for k, wk in enumerate(w.ravel()):
            out[k] = np.linalg.solve(self.K - wk**2 * self.M + 1j * wk * self.B,
                                     self.C + 1j * wk * self.D)
        return out

    def natural_frequencies_hz(self) -> Array:
        """Undamped natural frequencies sqrt(eig(K, M)) / (2 pi) in Hz, ascending, (n_q,).

        Rigid-body modes (zero stiffness, e.g. yaw) give 0 Hz.
        """
        from scipy.linalg import eigh

        lam = eigh(self.K, self.M, eigvals_only=True)
        return np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)


@dataclass(frozen=True)
class Geometry:
    """Where each tyre runs and how the body above it moves, at numeric parameter values.

    Attributes
    ----------
    inputs : tuple of str
    tracks : tuple of str
        ``"left"`` or ``"right"``: the road track each tyre runs in.
    offsets : ndarray, (n_u,)
        Distance (m) of each tyre behind the front axle.
    track_width : float
        Lateral distance (m) between the road's two tracks.
    deflection_jacobian : ndarray, (n_u, n_q)
        d(deflection_j)/dq at rest: the suspension deflection above tyre j (extension
        positive, m) to first order in q.
    wheel_rows : tuple of int
        The coordinate each tyre pushes on.
    body_point_jacobians : ndarray (3, n_q) or None
        J0, Jx, Jy: the height of the body point x m ahead and y m left of the body's reference
        point is (J0 + x Jx + y Jy) q to first order; None when the vehicle file declares no
        ``body_point``.
    """

    inputs: tuple[str, ...]
    tracks: tuple[str, ...]
    offsets: Array
    track_width: float
    deflection_jacobian: Array
    wheel_rows: tuple[int, ...]
    body_point_jacobians: Array | None = None

    def body_point_jacobian(self, x: float, y: float, where: str = "") -> Array:
        """d(height of the body point at (x, y))/dq at rest, (n_q,) (SpecError when the vehicle
        declares no body points)."""
        if self.body_point_jacobians is None:
            raise SpecError(f"{where or 'a sensor at a body point'}: the vehicle file declares "
                            "no body_point (VehicleDefinition.body_point); place the sensor "
                            "above a tyre instead (at = \"<input>\")")
        J0, Jx, Jy = self.body_point_jacobians
        return J0 + x * Jx + y * Jy

    @property
    def corner_jacobian(self) -> Array:
        """d(height of the body point above tyre j)/dq at rest, (n_u, n_q): that point sits at
        the wheel's height plus the deflection."""
        J = self.deflection_jacobian.copy()
        for j, row in enumerate(self.wheel_rows):
            J[j, row] += 1.0
        return J


class VehicleModel:
    """A vehicle: metadata now, symbolic and numeric equations on demand.

    Parameters
    ----------
    vehicle : str or Path
        A built-in vehicle's name (:data:`modelgen.model.library.VEHICLES`) or a vehicle file.
    """

    def __init__(self, vehicle: str | Path | VehicleSource) -> None:
        self.source = vehicle if isinstance(vehicle, VehicleSource) else \
            load_vehicle_source(vehicle)
        self.module = self.source.module
        self.name: str = self.source.name
        self.coordinates: tuple[str, ...] = tuple(self.module.COORDINATES)
        self.coordinate_units: tuple[str, ...] = tuple(self.module.COORDINATE_UNITS)
        self.inputs: tuple[str, ...] = tuple(self.module.INPUTS)
        self.parameters = tuple(self.module.PARAMETERS)
        self.parameter_names: tuple[str, ...] = tuple(p.name for p in self.parameters)
        speed = [p.name for p in self.parameters if p.role == "speed"]
        if len(speed) > 1:
            raise SpecError(f"{self.source.path}: parameters {speed} all have role='speed'; "
                            "at most one may")
        #: The parameter a drive sets to its own speed (m/s), if any.
        self.speed_parameter: str | None = speed[0] if speed else None
        #: Sensor suites the file declares (name -> channel descriptions), plain data.
        self.sensor_suites: dict[str, tuple[dict[str, Any], ...]] = {
            str(k): tuple(v) for k, v in dict(getattr(self.module, "SENSOR_SUITES", {})).items()}

    def __repr__(self) -> str:
        return f"VehicleModel({self.name!r})"

    @property
    def builtin(self) -> bool:
        """Whether the vehicle ships with modelgen."""
        return self.source.builtin

    def identity(self) -> dict[str, str]:
        """What a measurement or an estimate records of the vehicle: its file and the file's
        sha256 (``vehicle_file`` is ``builtin`` for a vehicle that ships with modelgen)."""
        where = "builtin" if self.builtin else str(self.source.path)
        return {"vehicle_file": where, "vehicle_sha256": self.source.sha256}

    # ----------------------------------------------------------------- parameter sets
    def parameter_sets(self) -> list[str]:
        """Names of the parameter sets that ship with the vehicle."""
        return list(self.source.parameter_set_files())

    def default_parameter_set(self) -> str:
        """The set used when none is named (SpecError if the vehicle has none)."""
        name = self.source.default_parameter_set()
        if name is None:
            raise SpecError(f"{self.source.path}: the vehicle has no default parameter set; "
                            f"pass a parameter file (--params FILE.toml) or put "
                            f"{self.source.path.with_suffix('.toml').name} beside it")
        return name

    def load_parameters(self, which: str | Path | None = None) -> ParameterSet:
        """Load a set by name, or a TOML file by path; validated (SpecError)."""
        which = self.default_parameter_set() if which is None else which
        path = Path(which)
        if path.suffix != ".toml":
            files = self.source.parameter_set_files()
            if str(which) not in files:
                raise SpecError(
                    f"unknown parameter set {str(which)!r} for {self.name}; valid: "
                    f"{', '.join(files) or '(none)'} or a path to a .toml file")
            path = files[str(which)]
        borrowed = getattr(self.module, "PARAMETER_SETS_FROM", None)
        ignore: tuple[str, ...] = ()
        if borrowed:
            ignore = tuple(p.name for p in load_vehicle_source(borrowed).module.PARAMETERS)
        return load_parameter_file(path, self.name, self.parameters, ignore=ignore,
                                   accept_vehicles=(borrowed,) if borrowed else ())

    def parameter_vector(self, params: ParameterSet | None = None) -> Array:
        """The flat parameter vector in layout order, shape (n_p,)."""
        params = self.load_parameters() if params is None else params
        if params.vehicle != self.name or tuple(params.values) != self.parameter_names:
            raise SpecError(f"parameter set {params.name!r} is not laid out for {self.name}")
        return params.vector()

    # ----------------------------------------------------------------- symbolic
    @cached_property
    def definition(self) -> Any:
        """The :class:`~modelgen.model.mechanics.VehicleDefinition` (imports SymPy), checked
        against the file's metadata."""
        from modelgen.model.mechanics import VehicleDefinition
        from modelgen.model.validation import check_definition

        where = str(self.source.path)
        try:
            d = self.module.define()
        except SpecError:
            raise
        except Exception as exc:  # noqa: BLE001 - a user's define() failing is reported
            raise SpecError(f"{where}: define() raised {type(exc).__name__}: {exc}") from None
        if not isinstance(d, VehicleDefinition):
            raise SpecError(f"{where}: define() must return a modelgen.mechanics."
                            f"VehicleDefinition, got {type(d).__name__}")
        check_definition(d, self, where)
        return d

    @cached_property
    def equations(self) -> Any:
        """The derived :class:`~modelgen.model.mechanics.Equations` (imports SymPy; cached)."""
        from modelgen.model.mechanics import derive
        from modelgen.model.validation import check_equations

        e = derive(self.definition)
        check_equations(e, self, str(self.source.path))
        return e

    @cached_property
    def wheel_rows(self) -> tuple[int, ...]:
        """The coordinate index each road input acts on (from the tyre declarations)."""
        tyres = {t.input: t for t in self.definition.tyres}
        return tuple(self.coordinates.index(tyres[name].coordinate) for name in self.inputs)

    @cached_property
    def symbolic_geometry(self) -> dict[str, Any]:
        """The geometry as SymPy objects: ``offsets``, ``track_width`` (expressions of the
        parameters), ``tracks`` (strings), ``deflection_jacobian`` (n_u x n_q Matrix),
        ``body_point`` (the heights h0, hx, hy of q: the point at (x, y) is at h0 + x hx + y hy,
        or None) and ``body_point_jacobians`` (3 x n_q Matrix at rest, zeros without)."""
        import sympy as sp

        d = self.definition
        s = d.symbols
        tyres = {t.input: t for t in d.tyres}
        rest = {sym: 0 for sym in [*s.q, *s.qd, *s.u, *s.ud]}
        q = sp.Matrix(s.q)
        jac = sp.Matrix(list(d.deflections)).jacobian(q).subs(rest)
        body = body_point_components(d, str(self.source.path))
        body_jac = sp.zeros(3, len(s.q)) if body is None else \
            sp.Matrix(list(body)).jacobian(q).subs(rest).applyfunc(sp.simplify)
        return {
            "offsets": [sp.sympify(tyres[n].offset) for n in self.inputs],
            "tracks": tuple(tyres[n].track for n in self.inputs),
            "track_width": sp.sympify(d.track_width),
            "deflection_jacobian": jac.applyfunc(sp.simplify),
            "body_point": body,
            "body_point_jacobians": body_jac,
        }

    @cached_property
    def _numeric(self) -> dict[str, Any]:
        import sympy as sp

        d, e, g = self.definition, self.equations, self.symbolic_geometry
        s = d.symbols
        p = [s.p[n] for n in self.parameter_names]
        args = (s.q, s.qd, s.u, s.ud, p)
        tyres = {t.input: t for t in d.tyres}
        static = sp.Matrix([tyres[n].static_load for n in self.inputs])
        geometry = [sp.Matrix(g["offsets"]), g["track_width"], g["deflection_jacobian"],
                    g["body_point_jacobians"]]
        return {
            "linear": sp.lambdify([p], [e.M, e.B, e.K, e.C, e.D], "numpy", cse=True),
            "mass_matrix": sp.lambdify([s.q, p], e.mass_matrix, "numpy", cse=True),
            "forcing": sp.lambdify(args, e.forcing, "numpy", cse=True),
            "static_loads": sp.lambdify([p], static, "numpy"),
            "geometry": sp.lambdify([p], geometry, "numpy"),
        }

    # ----------------------------------------------------------------- numeric
    def linear(self, params: ParameterSet | None = None) -> LinearModel:
        """Numeric M, B, K, C, D at the given (default: the default set's) parameters."""
        vec = self.parameter_vector(params)
        mats = [np.array(m, dtype=np.float64) for m in self._numeric["linear"](vec)]
        return LinearModel(*mats, self.coordinates, self.inputs, self.wheel_rows)

    def accelerations(
        self, q: Array, qd: Array, u: Array, ud: Array, params: ParameterSet | None = None
    ) -> Array:
        """Nonlinear q'' = M(q)^-1 f(q, q', u, u') at one instant, shape (n_q,)."""
        vec = self.parameter_vector(params)
        M = np.array(self._numeric["mass_matrix"](q, vec), dtype=np.float64)
        f = np.array(self._numeric["forcing"](q, qd, u, ud, vec), dtype=np.float64).ravel()
        return np.linalg.solve(M, f)

    def static_loads(self, params: ParameterSet | None = None) -> Array:
        """Static vertical load on each tyre (N), in input order, shape (n_u,)."""
        vec = self.parameter_vector(params)
        return np.array(self._numeric["static_loads"](vec), dtype=np.float64).ravel()

    def geometry(self, params: ParameterSet | None = None) -> Geometry:
        """The numeric :class:`Geometry` at the given parameters."""
        vec = self.parameter_vector(params)
        offsets, width, jac, body = self._numeric["geometry"](vec)
        has_body = self.symbolic_geometry["body_point"] is not None
        return make_geometry(self, np.asarray(offsets, float).ravel(), float(width),
                             np.asarray(jac, float).reshape(len(self.inputs), -1),
                             self.symbolic_geometry["tracks"], self.wheel_rows,
                             np.asarray(body, float).reshape(3, -1) if has_body else None)


def body_point_components(d: Any, where: str) -> tuple[Any, Any, Any] | None:
    """(h0, hx, hy) of a definition's ``body_point`` (None without one): the point at (x, y) is
    at h0 + x hx + y hy. SpecError when it is not affine in x and y or uses other symbols."""
    import sympy as sp

    if d.body_point is None:
        return None
    x, y = sp.Symbol("x_point", real=True), sp.Symbol("y_point", real=True)
    try:
        h = sp.sympify(d.body_point(x, y))
    except Exception as exc:  # noqa: BLE001 - a user's function failing is reported
        raise SpecError(f"{where}: body_point(x, y) raised {type(exc).__name__}: {exc}") from None
    if any(sp.simplify(sp.diff(h, a, b)) != 0 for a, b in ((x, x), (y, y), (x, y))):
        raise SpecError(f"{where}: body_point(x, y) must be affine in x and y (a rigid body's "
                        f"point heights are), got {h}")
    allowed = {*d.symbols.q, *d.symbols.p.values(), x, y}
    unknown = sorted(str(v) for v in h.free_symbols - allowed)
    if unknown:
        raise SpecError(f"{where}: body_point uses undeclared symbol(s) {unknown}")
    rest = {x: 0, y: 0}
    return h.subs(rest), sp.diff(h, x).subs(rest), sp.diff(h, y).subs(rest)


def make_geometry(model: VehicleModel, offsets: Array, track_width: float, jacobian: Array,
                  tracks: tuple[str, ...], rows: tuple[int, ...],
                  body_point_jacobians: Array | None = None) -> Geometry:
    """A checked :class:`Geometry` (SpecError for a tyre ahead of the front axle or a track
    width that is not positive)."""
    bad = [n for n, o in zip(model.inputs, offsets, strict=True) if not (o >= 0.0)]
    if bad:
        raise SpecError(f"{model.name}: tyre offset(s) of {bad} are {offsets.tolist()} m; an "
                        "offset is the distance behind the front axle, >= 0")
    if not (track_width > 0 and np.isfinite(track_width)):
        raise SpecError(f"{model.name}: track_width is {track_width!r} m; it must be > 0")
    for a in (offsets, jacobian, body_point_jacobians):
        if a is not None:
            a.setflags(write=False)
    return Geometry(model.inputs, tuple(tracks), offsets, float(track_width), jacobian,
                    tuple(rows), body_point_jacobians)


@cache
def load_model(vehicle: str | Path) -> VehicleModel:
    """The (cached) :class:`VehicleModel` of a built-in name or a vehicle file.

    A vehicle file is cached by path and content: editing the file gives a new model.
    """
    if is_vehicle_path(vehicle):
        source = load_vehicle_source(vehicle)
        return _model_of(source.path, source.sha256)
    return VehicleModel(vehicle)


@cache
def _model_of(path: Path, sha256: str) -> VehicleModel:
    return VehicleModel(load_vehicle_source(path))


def as_vehicle(vehicle: str | Path | VehicleModel) -> VehicleModel:
    """A VehicleModel from a model, a built-in name or a vehicle file's path."""
    if isinstance(vehicle, VehicleModel):
        return vehicle
    if not isinstance(vehicle, str | Path):
        raise SpecError(f"vehicle must be a name, a path to a vehicle file or a VehicleModel, "
                        f"got {vehicle!r}")
    return load_model(vehicle)


def load_vehicle(vehicle: str | Path) -> VehicleModel:
    """A vehicle by built-in name or vehicle-file path (docs/vehicles.md): its metadata now,
    its equations (SymPy) on first use.

    Raises
    ------
    SpecError
        One line naming the file (and line) at fault.
    """
    return as_vehicle(vehicle)
