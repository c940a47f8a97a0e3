"""Plain C from a CasADi SX function: one static function, straight-line code, no templates.

CasADi's own generator writes a runtime template around every function (null checks on each
argument, metadata functions, ``casadi_int`` work sizes, a DLL export macro) that an ECU build
does not use and that MISRA C:2012 flags. Here the function's instruction list (CasADi's
``instruction_id/input/output/constant``) is written out one statement per instruction, over the
same work slots CasADi allocated (``w0 .. w<sz_w - 1>`` as locals), with:

* inputs and outputs as typed arrays of fixed size (``const float x[28]``);
* float arithmetic only: constants as correctly rounded float literals, every operation on
  floats (no double promotion); a division by a constant is a multiplication by the constant's
  reciprocal (within 1 ulp; a divide takes 14 cycles on a Cortex-M4F, a multiply 1);
* the libm calls whose results differ between C libraries (newlib, glibc) replaced by the
  package's own deterministic functions (``mg_cbrtf``, ``mg_expf``, ``mg_logf``, ``mg_powf``,
  :file:`templates/mg_math.h`), so the host build and the target build give the same bits;
  ``sqrtf`` and ``fabsf`` stay (IEEE-exact in hardware); ``fminf``/``fmaxf`` are inline and
  NaN-correct (``mg_fminf``, ``mg_fmaxf``).

Outputs are written as the instructions produce them: an output array must not alias an input
array (the package double-buffers its state instead of copying it).
"""

from __future__ import annotations

from typing import Any

from modelgen.errors import SpecError

#: Binary operators written infix.
_INFIX = {"OP_ADD": "+", "OP_SUB": "-", "OP_MUL": "*", "OP_DIV": "/"}
#: Comparisons and logic, as 0/1 floats.
_COMPARE = {"OP_LT": "<", "OP_LE": "<=", "OP_EQ": "==", "OP_NE": "!="}
#: Unary functions of the package's mg_math.h or the exact libm subset.
_UNARY = {"OP_SQRT": "sqrtf", "OP_FABS": "fabsf", "OP_EXP": "mg_expf", "OP_LOG": "mg_logf",
          "OP_FLOOR": "floorf", "OP_CEIL": "ceilf"}
_BINARY = {"OP_FMIN": "mg_fminf", "OP_FMAX": "mg_fmaxf"}
_EXACT_POWERS = {0.5: "sqrtf({x})", 1.0 / 3.0: "mg_cbrtf({x})",
                 2.0 / 3.0: "mg_sq(mg_cbrtf({x}))", 1.5: "({x} * sqrtf({x}))",
                 2.0: "({x} * {x})", 1.0: "{x}"}


def float_literal(value: float) -> str:
    """A C float literal of the float nearest ``value`` (the compiler rounds it correctly)."""
    if value != value or value in (float("inf"), float("-inf")):
        raise SpecError(f"the expression graph holds a non-finite constant {value!r}")
    text = repr(float(value))
    if "e" not in text and "." not in text:
        text += ".0"
    return f"{text}f"


def _op_names() -> dict[int, str]:
    import casadi as ca

    return {getattr(ca, n): n for n in dir(ca) if n.startswith("OP_")}


def emit_function(f: Any, name: str, arg_names: list[str], res_names: list[str],
                  qualifier: str = "static") -> tuple[str, dict[str, int]]:
    """The C definition of SX function ``f`` named ``name``, and its operation counts.

    Parameters
    ----------
    f : casadi.Function
        An SX function with dense column inputs and outputs.
    name : str
        The C identifier.
    arg_names, res_names : list of str
        The parameter names of the inputs (``const float a[n]``) and outputs (``float r[n]``).
    qualifier : str
        ``"static"`` for a file-local function, ``""`` for an exported one.

    Returns
    -------
    source : str
    counts : dict
        ``operations`` (arithmetic instructions), ``inputs``, ``outputs`` and ``slots``.
    """
    ops = _op_names()
    sig = [f"const float {a}[{f.size1_in(i)}]" for i, a in enumerate(arg_names)]
    sig += [f"float {r}[{f.size1_out(i)}]" for i, r in enumerate(res_names)]
    head = f"{qualifier + ' ' if qualifier else ''}void {name}({', '.join(sig)})"
    slots = f.sz_w()
    lines = [head, "{"]
    if slots:
        lines += [f"    float w{k};" for k in range(slots)]
    counts = {"operations": 0, "inputs": 0, "outputs": 0, "slots": slots}
    for k in range(f.n_instructions()):
        op = ops.get(f.instruction_id(k), str(f.instruction_id(k)))
        i, o = f.instruction_input(k), f.instruction_output(k)
        if op == "OP_INPUT":
            lines.append(f"    w{o[0]} = {arg_names[i[0]]}[{i[1]}];")
            counts["inputs"] += 1
            continue
        if op == "OP_OUTPUT":
            lines.append(f"    {res_names[o[0]]}[{o[1]}] = w{i[0]};")
            counts["outputs"] += 1
            continue
        lines.append(f"    w{o[0]} = {_expression(op, i, f.instruction_constant(k), f, k)};")
        counts["operations"] += op != "OP_CONST"
    lines.append("}")
    used_args = {f.instruction_input(k)[0] for k in range(f.n_instructions())
                 if ops.get(f.instruction_id(k)) == "OP_INPUT"}
    unused = [f"    (void){a};" for j, a in enumerate(arg_names) if j not in used_args]
    if unused:
        lines[2:2] = unused
    return "\n".join(lines) + "\n", counts


def _constant_of(f: Any, k: int, slot: int) -> float | None:
    """The constant an earlier instruction last wrote into ``slot``, if it was a constant."""
    ops = _op_names()
    for j in range(k - 1, -1, -1):
        if f.instruction_output(j) and f.instruction_output(j)[0] == slot and \
                ops.get(f.instruction_id(j)) not in ("OP_OUTPUT",):
            return f.instruction_constant(j) if ops.get(f.instruction_id(j)) == "OP_CONST" \
                else None
    return None


def _expression(op: str, i: list[int], constant: float, f: Any, k: int) -> str:
    a = [f"w{j}" for j in i]
    if op == "OP_CONST":
        return float_literal(constant)
    if op == "OP_DIV":
        divisor = _constant_of(f, k, i[1])
        if divisor is not None and divisor != 0.0:
            # a multiply (1 cycle on a Cortex-M4F) instead of a divide (14): within 1 ulp
            return f"{a[0]} * {float_literal(1.0 / divisor)}"
    if op in _INFIX:
        return f"{a[0]} {_INFIX[op]} {a[1]}"
    if op in _COMPARE:
        return f"(({a[0]} {_COMPARE[op]} {a[1]}) ? 1.0f : 0.0f)"
    if op in _UNARY:
        return f"{_UNARY[op]}({a[0]})"
    if op in _BINARY:
        return f"{_BINARY[op]}({a[0]}, {a[1]})"
    simple = {
        "OP_ASSIGN": "{0}", "OP_NEG": "-{0}", "OP_SQ": "{0} * {0}", "OP_TWICE": "{0} + {0}",
        "OP_INV": "1.0f / {0}", "OP_SIGN": "mg_signf({0})",
        "OP_IF_ELSE_ZERO": "(({0} != 0.0f) ? {1} : 0.0f)",
        "OP_NOT": "(({0} == 0.0f) ? 1.0f : 0.0f)",
        "OP_AND": "((({0} != 0.0f) && ({1} != 0.0f)) ? 1.0f : 0.0f)",
        "OP_OR": "((({0} != 0.0f) || ({1} != 0.0f)) ? 1.0f : 0.0f)",
    }
    if op in simple:
        return simple[op].format(*a)
    if op in ("OP_CONSTPOW", "OP_POW"):
        exponent = _constant_of(f, k, i[1])
        if exponent is not None:
            for value, form in _EXACT_POWERS.items():
                if abs(exponent - value) <= 1e-15:
                    return form.format(x=a[0])
        return f"mg_powf({a[0]}, {a[1]})"
    raise SpecError(f"the ECU export cannot write CasADi operation {op} (instruction {k} of "
                    f"{f.name()}); supported: arithmetic, comparisons, sqrt, fabs, fmin, fmax, "
                    "sign, exp, log, pow, if_else")
