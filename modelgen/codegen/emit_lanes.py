"""SIMD lanes of an observer's fast step: L independent drives advanced by one call, bit for bit.

A fleet batch is many drives of one vehicle. ``<symbol>_fast_lanes`` runs the observer's fast
step (x, y, c) -> (x_next, out) for L drives at once, one drive per SIMD lane, over
structure-of-arrays buffers: element j of lane l at ``[j * L + l]``. It is written from the fast
function's CasADi instruction list, one vector statement per instruction over the same work
slots, with GCC/Clang vector extensions (``vector_size``), so every lane computes the scalar
code's operations in the scalar code's order with IEEE semantics (no fast-math, no FMA
contraction under ISO C): each lane equals the scalar step bit for bit.

* ``+ - * /``, negation and comparisons are vector operations (a divide stays a divide);
* fmin/fmax are the scalar helpers' NaN-correct selects, sign and ``if_else_zero`` selects on
  comparison masks, fabs clears the sign bit;
* sqrt and pow go lane by lane through the same libm functions as the scalar code (the
  compiler turns the sqrt loop into a vector square root: sqrt is exact in IEEE 754).

A float variant computes in float and is built twice. Once it reads x and y and writes x_next and
out as double, converting each vector on the way in and out (the scalar float run's own casts,
so still bit-equal): the Python arrays are double, and converting inside the step saves float
staging buffers and their separate conversion passes (the run writing every state and output
uses it). Once (``..._fio``) all in float, for the run writing the road only: its states and
outputs stay in float buffers in the cache, and only the few selected outputs are converted.
The setup values c are float in both (the float setup writes them once per drive).

Each generated ``<stem>_lanes.inc`` holds the function once, named ``MG_LANES_NAME(symbol)`` with
``MG_LANES_ATTR`` before it; ``<stem>_lanes.c`` includes it twice, as ``..._base`` (the build's
instruction set: SSE2 on x86-64) and as ``..._avx2`` (``__attribute__((target("avx2")))``, x86
only). ``<stem>_lanes512.inc`` is the same step over one chain of 64-byte vectors (the same L
and layout), which ``<stem>_lanes512.c`` builds as ``..._avx512`` (``target("avx512f,
avx512dq")``, x86 only): less than half the instructions of the two chains of 32-byte
vectors, and with 32 registers a sixth of their stack traffic (the full car's sta-implicit
step: 617 instructions and 48 stack references against 1512 and 320). The
extension picks one build at run time by CPU feature. Compilers without vector extensions
(MSVC) build none and the registry holds null pointers.
"""

from __future__ import annotations

from typing import Any

from modelgen.codegen.emit_c import _op_names
from modelgen.errors import SpecError

__all__ = ["LANES", "LaneSupportError", "emit_lanes_body", "lanes_wide_wrapper",
           "lanes_wrapper"]

#: Lanes per precision: two chains of 32-byte vectors. One 32-byte vector is one AVX2 register
#: (a 64-byte vector type makes GCC 12 scalarize every comparison: it lowers a 64-byte compare
#: lane by lane on AVX2); two independent chains of them, written interleaved, hide the
#: latency of the step's long dependency chains (divides, square roots): one chain alone gave
#: 2.2x over the scalar core, two about twice that.
LANES = {"f64": 8, "f32": 16}
#: Elements per 32-byte vector, and vectors (independent chains) per lanes group.
VECTOR = {"f64": 4, "f32": 8}
CHAINS = 2
#: The AVX-512 build: one chain of 64-byte vectors over the same L lanes (on a Zen 5 core one
#: chain of them is not latency-bound: 8.8 against 13-15 ns per sample-lane for the full car's
#: sta-implicit step, double; two chains of them, L = 16, were no faster).
WIDE_VECTOR = {"f64": 8, "f32": 16}


class LaneSupportError(SpecError):
    """The function uses an operation the lanes emitter does not write (no lanes variant)."""


def _literal(value: float, real: str) -> str:
    # CasADi writes constants as %.16e: the same decimal, so a float variant rounds it the same
    text = f"{value:.16e}"
    return f"{text}f" if real == "float" else text


def emit_lanes_body(f: Any, symbol: str, precision: str, wide: bool = False
                    ) -> tuple[str, dict[str, int]]:
    """The ``.inc`` text of ``MG_LANES_NAME(<symbol>_fast_lanes)`` for CasADi function ``f``.

    Parameters
    ----------
    f : casadi.Function
        The fast step (x, y, c) -> (x_next, out), SX, dense column inputs and outputs.
    symbol : str
        The observer's C symbol (``mg_full_car_sta_implicit``).
    precision : {"f64", "f32"}
    wide : bool
        One chain of 64-byte vectors (the AVX-512 build) instead of two of 32-byte ones; the
        lanes and their layout are the same.

    Returns
    -------
    source : str
    counts : dict
        Per-lane operation counts: ``operations`` (arithmetic instructions), ``divides``,
        ``sqrt``, ``pow`` (calls per lane), ``inputs``, ``outputs``.

    Raises
    ------
    LaneSupportError
        For an operation without a lanes form (the target then has no lanes variant).
    """
    ops = _op_names()
    real = "float" if precision == "f32" else "double"
    width = WIDE_VECTOR[precision] if wide else VECTOR[precision]
    chains = LANES[precision] // width
    fn = {"sqrt": "sqrtf" if real == "float" else "sqrt",
          "pow": "powf" if real == "float" else "pow"}
    names = ("x", "y", "c")
    results = ("x_next", "out")
    # x, y, x_next, out: double, or MG_IO for a float variant (see the module docstring); c:
    # the variant's own precision
    io = "MG_IO" if real == "float" else "double"
    sig = ", ".join([f"const {real if a == 'c' else io} *restrict {a}" for a in names]
                    + [f"{io} *restrict {r}" for r in results])
    lines = [f"MG_LANES_ATTR void MG_LANES_NAME({symbol}_fast_lanes)({sig})", "{"]
    slots = f.sz_w()
    lines += [f"    mg_v w{k}_{h};" for k in range(slots) for h in range(chains)]
    lines.append("    int l;")
    counts = {"operations": 0, "divides": 0, "sqrt": 0, "pow": 0, "inputs": 0, "outputs": 0}

    def splat(value: float) -> str:
        lit = _literal(value, real)
        return "((mg_v){" + ", ".join([lit] * width) + "})"

    zero, one = splat(0.0), splat(1.0)
    for k in range(f.n_instructions()):
        op = ops.get(f.instruction_id(k), str(f.instruction_id(k)))
        i, o = f.instruction_input(k), f.instruction_output(k)
        if op == "OP_INPUT":
            counts["inputs"] += 1
        elif op == "OP_OUTPUT":
            counts["outputs"] += 1
        elif op != "OP_CONST":
            counts["operations"] += 1
            counts["divides"] += op in ("OP_DIV", "OP_INV")
            counts["sqrt"] += op == "OP_SQRT"
            counts["pow"] += op in ("OP_CONSTPOW", "OP_POW")
        for h in range(chains):  # the chains' statements interleaved: independent work
            lines.append("    " + _statement(op, i, o, h, f, k, real, width, names, results,
                                             fn, zero, one, splat))
    lines.append("    (void)l;")
    lines.append("}")
    return "\n".join(lines) + "\n", counts


def _statement(op: str, i: list[int], o: list[int], h: int, f: Any, k: int, real: str,
               width: int, names: tuple[str, ...], results: tuple[str, ...],
               fn: dict[str, str], zero: str, one: str, splat: Any) -> str:
    """The C statement of instruction ``k`` for chain ``h`` (lanes h width .. (h + 1) width)."""
    lanes = LANES["f32" if real == "float" else "f64"]
    converted = real == "float"  # float arithmetic over double x, y, x_next, out
    if op == "OP_INPUT":
        at = f"{names[i[0]]} + {i[1] * lanes + h * width}"
        if converted and names[i[0]] != "c":
            return f"MG_IN(w{o[0]}_{h}, {at});"
        return f"memcpy(&w{o[0]}_{h}, {at}, sizeof(mg_v));"
    if op == "OP_OUTPUT":
        at = f"{results[o[0]]} + {o[1] * lanes + h * width}"
        if converted:
            return f"MG_OUT({at}, w{i[0]}_{h});"
        return f"memcpy({at}, &w{i[0]}_{h}, sizeof(mg_v));"
    a = [f"w{j}_{h}" for j in i]
    w = f"w{o[0]}_{h}" if o else ""
    binary = {"OP_ADD": "+", "OP_SUB": "-", "OP_MUL": "*", "OP_DIV": "/"}
    compare = {"OP_LT": "<", "OP_LE": "<=", "OP_EQ": "==", "OP_NE": "!="}
    if op == "OP_CONST":
        return f"{w} = {splat(f.instruction_constant(k))};"
    if op in binary:
        return f"{w} = {a[0]} {binary[op]} {a[1]};"
    if op in compare:
        return f"{w} = MG_SEL((mg_m)({a[0]} {compare[op]} {a[1]}), {one}, {zero});"
    simple = {"OP_NEG": "-{0}", "OP_ASSIGN": "{0}", "OP_SQ": "{0} * {0}",
              "OP_TWICE": _literal(2.0, real) + " * {0}", "OP_INV": _literal(1.0, real) + " / {0}",
              "OP_FABS": "(mg_v)((mg_m){0} & MG_ABS_MASK)",
              # the scalar helpers' NaN-correct selects
              "OP_FMAX": "MG_SEL((mg_m)({0} > {1}) | (mg_m)({1} != {1}), {0}, {1})",
              "OP_FMIN": "MG_SEL((mg_m)({0} < {1}) | (mg_m)({1} != {1}), {0}, {1})",
              # x<0 ? -1 : x>0 ? 1 : x
              "OP_SIGN": "MG_SEL((mg_m)({0} < ZERO), MINUS, MG_SEL((mg_m)({0} > ZERO), ONE, {0}))",
              # c ? x : 0, NaN counting as true
              "OP_IF_ELSE_ZERO": "MG_SEL((mg_m)({0} != ZERO), {1}, ZERO)"}
    if op in simple:
        text = simple[op].format(*a)  # constants after formatting: their braces are C's
        return (f"{w} = " + text.replace("ZERO", zero).replace("ONE", one)
                .replace("MINUS", splat(-1.0)) + ";")
    if op == "OP_SQRT":
        return f"for (l = 0; l < {width}; ++l) {w}[l] = {fn['sqrt']}({a[0]}[l]);"
    if op in ("OP_CONSTPOW", "OP_POW"):
        return f"for (l = 0; l < {width}; ++l) {w}[l] = {fn['pow']}({a[0]}[l], {a[1]}[l]);"
    raise LaneSupportError(f"no lanes form for CasADi operation {op} (instruction {k} of "
                           f"{f.name()})")


# A float variant's double I/O. Generic: the halves through memcpy (SSE2 gets cvtpd2ps and
# cvtps2pd on registers). AVX2 by intrinsics: GCC 12 splits a generic float-to-double
# conversion of 4 lanes into pairs even under AVX2.
_GENERIC_IO = """#define MG_IO double
#define MG_IN(w, p) do { mg_vdh a_, b_; mg_vh u_, v_; \\
    memcpy(&a_, (p), sizeof a_); memcpy(&b_, (p) + 4, sizeof b_); \\
    u_ = __builtin_convertvector(a_, mg_vh); \\
    v_ = __builtin_convertvector(b_, mg_vh); memcpy(&(w), &u_, sizeof u_); \\
    memcpy((char *)&(w) + sizeof u_, &v_, sizeof v_); } while (0)
#define MG_OUT(p, w) do { mg_vh u_, v_; mg_vdh a_, b_; memcpy(&u_, &(w), sizeof u_); \\
    memcpy(&v_, (const char *)&(w) + sizeof u_, sizeof v_); \\
    a_ = __builtin_convertvector(u_, mg_vdh); b_ = __builtin_convertvector(v_, mg_vdh); \\
    memcpy((p), &a_, sizeof a_); memcpy((p) + 4, &b_, sizeof b_); } while (0)
"""
_FLOAT_IO = """#define MG_IO float
#define MG_IN(w, p) memcpy(&(w), (p), sizeof(mg_v))
#define MG_OUT(p, w) memcpy((p), &(w), sizeof(mg_v))
#define MG_LANES_ATTR{attr}
#define MG_LANES_NAME(s) s##_fio_{suffix}
#include "{stem}_lanes.inc"
#undef MG_LANES_ATTR
#undef MG_LANES_NAME
{undef}"""
_AVX2_IO = """#include <immintrin.h>
#define MG_IO double
#define MG_IN(w, p) ((w) = (mg_v)_mm256_insertf128_ps( \\
    _mm256_castps128_ps256(_mm256_cvtpd_ps(_mm256_loadu_pd(p))), \\
    _mm256_cvtpd_ps(_mm256_loadu_pd((p) + 4)), 1))
#define MG_OUT(p, w) ( \\
    _mm256_storeu_pd((p), _mm256_cvtps_pd(_mm256_castps256_ps128((__m256)(w)))), \\
    _mm256_storeu_pd((p) + 4, _mm256_cvtps_pd(_mm256_extractf128_ps((__m256)(w), 1))))
"""


def lanes_wrapper(stem: str, precision: str, banner: str) -> str:
    """The ``<stem>_lanes.c`` that builds the ``.inc`` for the baseline and the AVX2 ISA."""
    real = "float" if precision == "f32" else "double"
    mask = "int" if precision == "f32" else "long long"
    lanes = LANES[precision]
    abs_mask = "0x7fffffff" if precision == "f32" else "0x7fffffffffffffffLL"
    vd = vd_note = base_io = avx2_io = undef_io = fio_base = fio_avx2 = ""
    if precision == "f32":
        vd_note = (";\n * MG_IN / MG_OUT: 8 doubles to and from one vector, as two halves of 4 "
                   "(a single\n * 8-double vector type makes GCC 12 move every element through "
                   "the stack)")
        vd = ("\ntypedef float mg_vh __attribute__((vector_size(16)));"
              "\ntypedef double mg_vdh __attribute__((vector_size(32)));")
        base_io = _GENERIC_IO
        avx2_io = _AVX2_IO
        undef_io = "#undef MG_IN\n#undef MG_OUT\n#undef MG_IO\n"
        fio_base, fio_avx2 = (_FLOAT_IO.format(suffix=sfx, stem=stem, attr=attr, undef=undef_io)
                              for sfx, attr in (("base", ""),
                                                ("avx2", ' __attribute__((target("avx2")))')))
    return f"""{banner}#if defined(__GNUC__) || defined(__clang__)
#include <math.h>
#include <string.h>

/* {lanes} lanes of {real}: {CHAINS} chains of one 32-byte vector ({VECTOR[precision]} lanes each);
 * the vector, its comparison mask, a select on the mask{vd_note}. */
typedef {real} mg_v __attribute__((vector_size(32)));{vd}
typedef {mask} mg_m __attribute__((vector_size(32)));
#define MG_SEL(m, a, b) ((mg_v)(((m) & (mg_m)(a)) | (~(m) & (mg_m)(b))))
#define MG_ABS_MASK (({mask}){abs_mask})

{base_io}#define MG_LANES_ATTR
#define MG_LANES_NAME(s) s##_base
#include "{stem}_lanes.inc"
#undef MG_LANES_ATTR
#undef MG_LANES_NAME
{undef_io}{fio_base}
#if defined(__x86_64__) || defined(__i386__)
{avx2_io}#define MG_LANES_ATTR __attribute__((target("avx2")))
#define MG_LANES_NAME(s) s##_avx2
#include "{stem}_lanes.inc"
#undef MG_LANES_ATTR
#undef MG_LANES_NAME
{undef_io}{fio_avx2}#endif
#else
typedef int mg_lanes_unavailable; /* ISO C forbids an empty translation unit */
#endif
"""


# A float variant's double I/O in the AVX-512 build: 16 doubles to and from one 16-float vector
# as two halves of 8 (cvtpd2ps and cvtps2pd on 64-byte registers).
_AVX512_IO = """#define MG_IO double
#define MG_IN(w, p) ((w) = (mg_v)_mm512_insertf32x8( \\
    _mm512_castps256_ps512(_mm512_cvtpd_ps(_mm512_loadu_pd(p))), \\
    _mm512_cvtpd_ps(_mm512_loadu_pd((p) + 8)), 1))
#define MG_OUT(p, w) ( \\
    _mm512_storeu_pd((p), _mm512_cvtps_pd(_mm512_castps512_ps256((__m512)(w)))), \\
    _mm512_storeu_pd((p) + 8, _mm512_cvtps_pd(_mm512_extractf32x8_ps((__m512)(w), 1))))
"""
_AVX512 = ' __attribute__((target("avx512f,avx512dq")))'


def lanes_wide_wrapper(stem: str, precision: str, banner: str) -> str:
    """The ``<stem>_lanes512.c`` that builds ``<stem>_lanes512.inc`` (:func:`emit_lanes_body`
    with ``wide``) for AVX-512F and DQ (x86 with GCC or Clang only)."""
    real = "float" if precision == "f32" else "double"
    mask = "int" if precision == "f32" else "long long"
    abs_mask = "0x7fffffff" if precision == "f32" else "0x7fffffffffffffffLL"
    io = undef_io = fio = ""
    if precision == "f32":
        io = _AVX512_IO
        undef_io = "#undef MG_IN\n#undef MG_OUT\n#undef MG_IO\n"
        fio = _FLOAT_IO.format(suffix="avx512", stem=stem, attr=_AVX512,
                               undef=undef_io).replace("_lanes.inc", "_lanes512.inc")
    guard = ("(defined(__GNUC__) || defined(__clang__)) && "
             "(defined(__x86_64__) || defined(__i386__))")
    return f"""{banner}#if {guard}
#include <immintrin.h>
#include <math.h>
#include <string.h>

/* {LANES[precision]} lanes of {real}: one chain of one 64-byte vector (an AVX-512 register);
 * the vector, its comparison mask, a select on the mask. */
typedef {real} mg_v __attribute__((vector_size(64)));
typedef {mask} mg_m __attribute__((vector_size(64)));
#define MG_SEL(m, a, b) ((mg_v)(((m) & (mg_m)(a)) | (~(m) & (mg_m)(b))))
#define MG_ABS_MASK (({mask}){abs_mask})

{io}#define MG_LANES_ATTR{_AVX512}
#define MG_LANES_NAME(s) s##_avx512
#include "{stem}_lanes512.inc"
#undef MG_LANES_ATTR
#undef MG_LANES_NAME
{undef_io}{fio}#else
typedef int mg_lanes_unavailable; /* ISO C forbids an empty translation unit */
#endif
"""
