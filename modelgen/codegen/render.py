"""C rendering: one vehicle's CasADi functions as C sources, and the registry that lists them.

For every method x scheme three variants are written, each a ``.c`` and a ``.h``:

``<vehicle>_<method>_<scheme>.c``        double, runtime parameters p
``<vehicle>_<method>_<scheme>_f32.c``    float (embedded targets)
``<vehicle>_<method>_<scheme>_baked.c``  double, the vehicle's default parameter set baked in
                                          (p holds only the observer's parameters)

Each ``.c`` holds the step function ``step(x, y, p, dt) -> (x_next, out)`` and its split for
runs at fixed p and dt: ``<step>_setup(p, dt) -> c``, every subexpression that depends on p and
dt only (model matrices, M^-1, filter and tyre poles, gain powers) and the reciprocal of each
such value the rest divides by, and ``<step>_fast(x, y, c) -> (x_next, out)``, the rest, which
multiplies by those reciprocals (:mod:`modelgen.codegen.reciprocals`). ``step`` calls the two,
so it equals ``fast(x, y, setup(p, dt))`` bit for bit. The extension calls ``setup`` once per
run and ``fast`` per sample.

Plus ``<vehicle>_model.c`` (the linear model's M, B, K, C, D, the static tyre loads and the
geometry as functions of p, so the runtime needs no SymPy) and
``<vehicle>_truth_{nonlinear,linear}.c`` (the truth simulator's RK4 step and outputs), and a
``registry.c`` over a set of vehicles: the tables the extension (``cext/``) looks them up in.
Every file starts with a banner (generator, sources, CasADi and SymPy versions, a hash of the
inputs, "do not edit"); every header documents the state, measurement, parameter and output
layouts as index macros. Rendering is deterministic.

Imports CasADi and SymPy: generation only, never the runtime path.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

from modelgen import __version__
from modelgen.codegen.casadi_model import casadi_model
from modelgen.codegen.emit_lanes import (
    LaneSupportError,
    emit_lanes_body,
    lanes_wide_wrapper,
    lanes_wrapper,
)
from modelgen.codegen.observers.step import function_name, step_function
from modelgen.codegen.reciprocals import hoist_reciprocals
from modelgen.codegen.sources import PACKAGE_DIR, PINNED, inputs_hash
from modelgen.codegen.truth import COMPILED_SUBSTEPS, truth_functions
from modelgen.errors import SpecError
from modelgen.model.vehicle import VehicleModel
from modelgen.observers.layout import ObserverLayout, observer_layout
from modelgen.observers.methods import METHODS, SCHEMES

#: (precision, baked) of every generated variant.
VARIANTS = (("f64", False), ("f32", False), ("f64", True))
FLOAT_FUNCTIONS = ("sqrt", "fabs", "exp", "log", "sin", "cos", "tan", "asin", "acos", "atan",
                   "atan2", "sinh", "cosh", "tanh", "pow", "fmin", "fmax", "floor", "ceil",
                   "fmod", "cbrt", "erf")


@dataclass(frozen=True)
class Target:
    """One generated step function."""

    vehicle: str
    method: str
    scheme: str
    precision: str  # "f64" or "f32"
    baked: bool = False

    @property
    def suffix(self) -> str:
        """The file and symbol suffix: ``""``, ``"f32"`` or ``"baked"``."""
        return "baked" if self.baked else ("f32" if self.precision == "f32" else "")

    @property
    def symbol(self) -> str:
        """C symbol of the step function."""
        return function_name(self.vehicle, self.method, self.scheme, self.suffix)

    @property
    def stem(self) -> str:
        """File stem (unique across a tree: CasADi prefixes its internal symbols with it)."""
        return self.symbol.removeprefix("mg_")

    @property
    def registry_name(self) -> str:
        """The name the extension knows it by: ``vehicle/method/scheme/variant``."""
        variant = f"{self.precision}-baked" if self.baked else self.precision
        return f"{self.vehicle}/{self.method}/{self.scheme}/{variant}"


def targets(vehicle: str, baked: bool = True) -> Iterator[Target]:
    """Every step function of one vehicle, in a fixed order (without the baked variants when
    ``baked`` is False)."""
    for method in METHODS:
        for scheme in SCHEMES:
            for precision, bake in VARIANTS:
                if baked or not bake:
                    yield Target(vehicle, method, scheme, precision, bake)


def versions() -> dict[str, str]:
    """The CasADi and SymPy versions (SpecError unless they are the pinned ones)."""
    import casadi
    import sympy

    found = {"casadi": casadi.__version__, "sympy": sympy.__version__}
    wrong = {k: v for k, v in found.items() if v != PINNED[k]}
    if wrong:
        raise SpecError(f"code generation is pinned to {PINNED}; found {found}. Install the "
                        "pinned versions (pip install casadi==3.8.2 sympy==1.14.0)")
    return found


def vehicle_file_label(model: VehicleModel) -> str:
    """How banners name the vehicle file: its path in the package, or a user file's name."""
    if model.builtin:
        return model.source.path.relative_to(PACKAGE_DIR.parent).as_posix()
    return model.source.path.name


def _banner(target: Target, kind: str, digest: str, model: VehicleModel,
            found: dict[str, str]) -> str:
    method_file = f"modelgen/codegen/observers/{target.method.replace('-', '_')}.py"
    precision = "float" if target.precision == "f32" else "double"
    baked = ", vehicle parameters baked in" if target.baked else ""
    return (
        f"/* {target.stem}.{kind}: {target.method} observer, {target.scheme} scheme, "
        f"{precision}{baked}.\n"
        f" * generated by modelgen {__version__} from {method_file} and "
        f"{vehicle_file_label(model)}\n"
        f" * with CasADi {found['casadi']} and SymPy {found['sympy']}; "
        f"inputs sha256 {digest}.\n"
        " * DO NOT EDIT: regenerate with `modelgen generate`.\n */\n"
    )


def floatize(source: str) -> str:
    """Single-precision C: float math functions and float literals (no double promotion)."""
    pattern = r"\b(" + "|".join(FLOAT_FUNCTIONS) + r")\("
    source = re.sub(pattern, r"\1f(", source)
    number = r"(?<![\w.])(\d+\.\d*(?:e[+-]?\d+)?|\.\d+(?:e[+-]?\d+)?)(?![\w.])"
    return re.sub(number, r"\1f", source)


#: CasADi's scalar helpers as written (file-scope functions: with -fPIC and semantic interposition
#: every call stays a call) and what replaces them: static inline, min/max as selects.
_HELPER = re.compile(r"\ncasadi_real (casadi_\w+)\(casadi_real x(?:, casadi_real y)?\) \{"
                     r"(?: return [^\n]*\}|\n(?:[^\n]*\n)*?\})\n")
_INLINE_HELPERS = {
    "casadi_sq": "x*x;",
    # C99 fmax/fmin: a NaN argument loses to a number; equal to glibc's on every special case
    # (+-0 ties give y, infinities, NaN in either or both places; tests/test_codegen_inline.py)
    "casadi_fmax": "(x > y || y != y) ? x : y;",
    "casadi_fmin": "(x < y || y != y) ? x : y;",
    "casadi_fabs": "fabs(x);",
    "casadi_sign": "x<0 ? -1 : x>0 ? 1 : x;",
}


def inline_helpers(source: str) -> str:
    """CasADi's scalar helpers (sq, fmax, fmin, fabs, sign) as ``static inline`` functions, fmax
    and fmin as NaN-correct selects instead of libm calls: the compiler inlines them (about 40
    calls per full-car sample otherwise) and can vectorize a loop over them. Same values, bit
    for bit. Other helpers are left as CasADi wrote them."""
    def replace(match: re.Match[str]) -> str:
        name = match.group(1)
        body = _INLINE_HELPERS.get(name)
        if body is None:
            return match.group(0)
        args = "casadi_real x, casadi_real y" if "fm" in name else "casadi_real x"
        return f"\nstatic inline casadi_real {name}({args}) {{ return {body} }}\n"
    return _HELPER.sub(replace, source)


def quiet_unused(source: str) -> str:
    """Mark CasADi's always-present but sometimes unused arguments as used.

    CasADi writes every function with the full (arg, res, iw, w, mem) signature; the observers
    use no work vectors, which -Wextra -Werror rejects as unused parameters.
    """
    pattern = (r"(\n(?:static |CASADI_SYMBOL_EXPORT )int \w+\(const casadi_real\*\* arg, "
               r"casadi_real\*\* res, casadi_int\* iw, casadi_real\* w, int mem\) ?\{\n)")
    source = re.sub(pattern, r"\1  (void)arg; (void)res; (void)iw; (void)w; (void)mem;\n",
                    source)
    return re.sub(r"(void \w+_release\(int mem\) \{\n)", r"\1  (void)mem;\n", source)


def split_parametric(f: object) -> tuple[object, object]:
    """Split a step function into ``setup(p, dt) -> c`` and ``fast(x, y, c) -> (x_next, out)``.

    ``c`` collects every subexpression of ``f`` that depends on p and dt only (CasADi's
    ``extract_parametric``, trivial ones included so that ``fast`` reads no p or dt at all),
    then the reciprocal of each divisor of ``fast`` that is such a value: ``fast`` multiplies
    where ``f`` divides by a run-time constant (:func:`~modelgen.codegen.reciprocals.
    hoist_reciprocals`), and is otherwise ``f``'s operations in ``f``'s order. The pair is
    what every compiled core runs; :func:`composed_step` is its single-function form.

    Parameters
    ----------
    f : casadi.Function
        An SX step function ``(x, y, p, dt) -> (x_next, out)`` named ``<symbol>``.

    Returns
    -------
    setup, fast : casadi.Function
        Named ``<symbol>_setup`` and ``<symbol>_fast``.
    """
    import casadi as ca

    x, y, p, dt = f.sx_in()
    outputs = f.call([x, y, p, dt])
    rest, symbols, parametric = ca.extract_parametric(outputs, ca.vertcat(p, dt),
                                                      {"extract_trivial": True})
    c = ca.vertcat(*symbols) if symbols else ca.SX(0, 1)
    values = ca.vertcat(*parametric) if parametric else ca.SX(0, 1)
    name = f.name()
    plain = ca.Function(f"{name}_fast", [x, y, c], rest, {"cse": True})
    inputs, rest, values = hoist_reciprocals(plain, values, 2)
    setup = ca.Function(f"{name}_setup", [p, dt], [values], ["p", "dt"], ["c"], {"cse": True})
    fast = ca.Function(f"{name}_fast", inputs, rest, ["x", "y", "c"], ["x_next", "out"],
                       {"cse": True})
    return setup, fast


def composed_step(f: object) -> object:
    """``step(x, y, p, dt) = fast(x, y, setup(p, dt))`` of :func:`split_parametric` as one
    CasADi (MX) function named as ``f``: the generated ``<symbol>`` C function, and CasADi's
    own evaluation of exactly what the compiled cores compute."""
    return _composition(f, *split_parametric(f))


def _composition(f: object, setup: object, fast: object) -> object:
    import casadi as ca

    x, y, p, dt = (ca.MX.sym(n, f.sparsity_in(k)) for k, n in enumerate(("x", "y", "p", "dt")))
    x_next, out = fast(x, y, setup(p, dt))
    return ca.Function(f.name(), [x, y, p, dt], [x_next, out], ["x", "y", "p", "dt"],
                       ["x_next", "out"])


def _macro(name: str) -> str:
    return re.sub(r"[^0-9A-Za-z]", "_", name).upper()


def _header(target: Target, layout: ObserverLayout, n_p: int, out_names: list[str],
            banner: str, ops: int, n_c: int, fast_ops: int) -> str:
    real = "float" if target.precision == "f32" else "double"
    P = target.symbol.upper()
    lines = [banner, f"#ifndef {P}_H", f"#define {P}_H", ""]
    lines += [f"/* step(x, y, p, dt) -> (x_next, out); {ops} CasADi instructions per step.",
              " * y is the measurement at sample k; every output belongs to sample k.",
              f" * At fixed p and dt: c = {target.symbol}_setup(p, dt) once ({P}_NC values), then",
              f" * {target.symbol}_fast(x, y, c) -> (x_next, out) per sample ({fast_ops} "
              "instructions);",
              " * step calls the two, bit-identical. */"]
    lines += [f"#define {P}_NX {layout.nx}", f"#define {P}_NY {layout.ny}",
              f"#define {P}_NP {n_p}", f"#define {P}_NOUT {len(out_names)}",
              f"#define {P}_NC {n_c}", f"#define {P}_NQ {len(layout.coordinates)}",
              f"#define {P}_NU {len(layout.inputs)}",
              f'#define {P}_LAYOUT_HASH "{layout.layout_hash()}"', ""]
    params = layout.parameters[layout.n_vehicle_parameters:] if target.baked \
        else layout.parameters
    for tag, names in (("X", layout.state), ("Y", layout.measurement), ("P", params),
                       ("OUT", out_names)):
        lines += [f"#define {P}_{tag}_{_macro(n)} {i}" for i, n in enumerate(names)]
        lines.append("")
    lines += ["#ifdef __cplusplus", 'extern "C" {', "#endif"]
    for part in ("", "_setup", "_fast"):
        lines += [
            f"int {target.symbol}{part}(const {real} **arg, {real} **res, long long *iw, "
            f"{real} *w, int mem);",
            f"int {target.symbol}{part}_work(long long *sz_arg, long long *sz_res, "
            "long long *sz_iw, long long *sz_w);"]
    lines += ["#ifdef __cplusplus", "}", "#endif", "", f"#endif /* {P}_H */", ""]
    return "\n".join(lines)


def _codegen(stem: str, real: str = "double") -> object:
    import casadi as ca

    return ca.CodeGenerator(f"{stem}.c", {"casadi_real": real, "casadi_int": "long long int"})


def _prototypes(symbol: str, real: str = "double") -> list[str]:
    return [f"int {symbol}(const {real} **, {real} **, long long *, {real} *, int);",
            f"int {symbol}_work(long long *, long long *, long long *, long long *);"]


@dataclass
class VehicleFiles:
    """One vehicle's generated sources and its rows of the registry."""

    vehicle: str
    digest: str
    files: dict[str, str] = field(default_factory=dict)  # path inside the vehicle's folder
    prototypes: list[str] = field(default_factory=list)
    entries: list[str] = field(default_factory=list)
    models: list[str] = field(default_factory=list)
    truths: list[str] = field(default_factory=list)


def render_vehicle(model: VehicleModel, baked: bool = True) -> VehicleFiles:
    """Every generated file of one vehicle (observers, model, truth) and its registry rows.

    ``baked``: also the variants with the vehicle's default parameter set baked in (the
    committed tree has them; a user's build takes its parameters at run time).
    """
    found = versions()
    out = VehicleFiles(model.name, inputs_hash(model, with_parameter_sets=baked))
    for t in targets(model.name, baked):
        _render_observer(model, t, out, found)
    _render_model(model, out, found)
    for nonlinear in (True, False):
        _render_truth(model, nonlinear, out, found)
    return out


def _render_observer(model: VehicleModel, t: Target, out: VehicleFiles,
                     found: dict[str, str]) -> None:
    layout = observer_layout(model, t.method)
    baked = model.parameter_vector() if t.baked else None
    f = step_function(model, t.method, t.scheme, baked, name=t.symbol)
    setup, fast = split_parametric(f)
    step = _composition(f, setup, fast)
    real = "float" if t.precision == "f32" else "double"
    cg = _codegen(t.stem, real)
    for function in (setup, fast, step):  # the step calls the pair: the same bits
        cg.add(function)  # type: ignore[attr-defined]
    body = inline_helpers(quiet_unused(cg.dump()))  # type: ignore[attr-defined]
    if t.precision == "f32":
        body = floatize(body)
    out_names = [n for _, names in layout.outputs for n in names]
    n_p = f.size1_in(2)  # type: ignore[attr-defined]
    out.files[f"{t.stem}.c"] = _banner(t, "c", out.digest, model, found) + body
    out.files[f"{t.stem}.h"] = _header(
        t, layout, n_p, out_names, _banner(t, "h", out.digest, model, found),
        f.n_instructions(), setup.size1_out(0), fast.n_instructions())  # type: ignore
    for part in ("setup", "fast"):
        out.prototypes += _prototypes(f"{t.symbol}_{part}", real)
    pair = f"{t.symbol}_setup, {t.symbol}_fast"
    f64, f32 = (pair, "0, 0") if real == "double" else ("0, 0", pair)
    lanes = _render_lanes(t, fast, out, found, model)
    lanes64, lanes32 = (lanes, "0, 0, 0, 0, 0, 0") if real == "double" else ("0, 0, 0", lanes)
    out.entries.append(
        f'    {{"{t.registry_name}", {f64}, {f32}, {t.symbol}_setup_work, '
        f"{t.symbol}_fast_work, {layout.nx}, {layout.ny}, {n_p}, "
        f'{setup.size1_out(0)}, {len(out_names)}, "{layout.layout_hash()}", '
        f"{lanes64}, {lanes32}}},")  # type: ignore


def _render_lanes(t: Target, fast: object, out: VehicleFiles, found: dict[str, str],
                  model: VehicleModel) -> str:
    """The SIMD lanes variant of a run-time-parameter target (``.inc`` and ``.c``) and its
    registry pointers (zeros for a baked target or an operation without a lanes form): the
    baseline and AVX2 builds of ``<stem>_lanes.inc`` and the AVX-512 build of
    ``<stem>_lanes512.inc``."""
    none = "0, 0, 0" if t.precision == "f64" else "0, 0, 0, 0, 0, 0"
    if t.baked:
        return none
    try:
        body, _ = emit_lanes_body(fast, t.symbol, t.precision)
        wide, _ = emit_lanes_body(fast, t.symbol, t.precision, wide=True)
    except LaneSupportError:
        return none
    banner = _banner(t, "c", out.digest, model, found).replace(
        f"{t.stem}.c:", f"{t.stem}_lanes.c: SIMD lanes (one drive per lane) of the")
    out.files[f"{t.stem}_lanes.inc"] = banner.replace("_lanes.c:", "_lanes.inc:") + body
    out.files[f"{t.stem}_lanes.c"] = lanes_wrapper(t.stem, t.precision, banner)
    banner512 = banner.replace("_lanes.c:", "_lanes512.c:").replace(
        "SIMD lanes (one drive per lane)", "SIMD lanes (one drive per lane), AVX-512 build,")
    out.files[f"{t.stem}_lanes512.inc"] = banner512.replace("_lanes512.c:", "_lanes512.inc:") + wide
    out.files[f"{t.stem}_lanes512.c"] = lanes_wide_wrapper(t.stem, t.precision, banner512)
    real = "float" if t.precision == "f32" else "double"
    name = f"{t.symbol}_fast_lanes"
    out.prototypes.append(f"MG_LANES_DECLARE(double, {real}, {name})")
    pointers = f"MG_LANES_BASE({name}), MG_LANES_AVX2({name}), MG_LANES_AVX512({name})"
    if real == "double":
        return pointers
    # the float variant's all-float build too (emit_lanes: the road-only run's)
    out.prototypes.append(f"MG_LANES_DECLARE(float, float, {name}_fio)")
    return (f"{pointers}, MG_LANES_BASE({name}_fio), MG_LANES_AVX2({name}_fio), "
            f"MG_LANES_AVX512({name}_fio)")


def _render_truth(model: VehicleModel, nonlinear: bool, out: VehicleFiles,
                  found: dict[str, str]) -> None:
    """The truth simulator's RK4 interval step and instant outputs as C."""
    kind = "nonlinear" if nonlinear else "linear"
    step, outputs = truth_functions(model, nonlinear, COMPILED_SUBSTEPS)
    stem = f"{model.name}_truth_{kind}"
    cg = _codegen(stem)
    cg.add(step)  # type: ignore[attr-defined]
    cg.add(outputs)  # type: ignore[attr-defined]
    banner = (f"/* {stem}.c: the truth simulator of {model.name} ({kind} equations): one output "
              f"interval of RK4 with {COMPILED_SUBSTEPS} sub-steps, and the outputs at an "
              "instant.\n"
              f" * generated by modelgen {__version__} from modelgen/codegen/truth.py and "
              f"{vehicle_file_label(model)} with CasADi {found['casadi']} and SymPy "
              f"{found['sympy']}; inputs sha256 {out.digest}.\n"
              " * DO NOT EDIT: regenerate with `modelgen generate`.\n */\n")
    for f in (step, outputs):
        out.prototypes += _prototypes(f.name())
    out.truths.append(
        f'    {{"{model.name}/{kind}", {step.name()}, {step.name()}_work, {outputs.name()}, '
        f"{outputs.name()}_work, {len(model.coordinates)}, {len(model.inputs)}, "
        f"{len(model.parameter_names)}, {outputs.size1_out(0)}}},")
    out.files[f"{stem}.c"] = banner + inline_helpers(quiet_unused(cg.dump()))  # type: ignore


def _render_model(model: VehicleModel, out: VehicleFiles, found: dict[str, str]) -> None:
    """The model as C: mg_<vehicle>_model(p) -> (M, B, K, C, D, static loads, geometry)."""
    import casadi as ca

    cm = casadi_model(model)
    symbol = f"mg_{model.name}_model"
    parts = [ca.densify(m).T.reshape((-1, 1)) for m in (cm.M, cm.B, cm.K, cm.C, cm.D)]
    values = ca.vertcat(*parts, cm.static_loads, cm.geometry)
    f = ca.Function(symbol, [cm.p], [values], ["p"], ["out"], {"cse": True})
    cg = _codegen(f"{model.name}_model")
    cg.add(f)  # type: ignore[attr-defined]
    banner = (f"/* {model.name}_model.c: the model of {model.name} at runtime parameters: "
              "out = [M, B, K, C, D (row-major), static tyre loads, tyre offsets, track signs, "
              "track width, deflection Jacobian, wheel rows] (modelgen/model/flat.py).\n"
              f" * generated by modelgen {__version__} from {vehicle_file_label(model)} with "
              f"CasADi {found['casadi']} and SymPy {found['sympy']}; inputs sha256 "
              f"{out.digest}.\n * DO NOT EDIT: regenerate with `modelgen generate`.\n */\n")
    out.prototypes += _prototypes(symbol)
    n_q, n_u = len(model.coordinates), len(model.inputs)
    out.models.append(f'    {{"{model.name}", {symbol}, {symbol}_work, {n_q}, {n_u}, '
                      f"{len(model.parameter_names)}, {values.shape[0]}}},")
    out.files[f"{model.name}_model.c"] = banner + inline_helpers(quiet_unused(cg.dump()))  # type: ignore


def registry(parts: Iterable[VehicleFiles]) -> str:
    """``registry.c``: the tables of every generated function of the given vehicles."""
    parts = list(parts)
    found = versions()
    digest = hashlib.sha256("".join(f"{p.vehicle}:{p.digest}\n" for p in
                                    sorted(parts, key=lambda p: p.vehicle)).encode())
    rows = {k: [r for p in parts for r in getattr(p, k)]
            for k in ("prototypes", "entries", "models", "truths")}
    return "\n".join([
        "/* registry.c: the table of every generated observer step function.",
        f" * generated by modelgen {__version__} from modelgen/codegen/render.py with CasADi "
        f"{found['casadi']} and SymPy {found['sympy']};",
        f" * inputs sha256 {digest.hexdigest()} (over the vehicles' input hashes).",
        " * DO NOT EDIT: regenerate with `modelgen generate`.\n */",
        '#include "mg_registry.h"', "",
        *rows["prototypes"], "",
        "const mg_entry mg_registry[] = {", *rows["entries"], "};",
        f"const int mg_registry_size = {len(rows['entries'])};", "",
        "const mg_model mg_models[] = {", *rows["models"], "};",
        f"const int mg_models_size = {len(rows['models'])};", "",
        "const mg_truth mg_truths[] = {", *rows["truths"], "};",
        f"const int mg_truths_size = {len(rows['truths'])};", ""])
