"""The C of an exported package: the public header and the source (core, schedule, causal
preprocessing, the step's calling sequence). Pure text from an :class:`ExportSpec`."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from modelgen.codegen.emit_c import emit_function, float_literal
from modelgen.ecu.schedule import SPEED_QUANTUM
from modelgen.observers.policy import DIVERGENCE_BOUND


@dataclass(frozen=True)
class ExportSpec:
    """Everything the package's C is written from.

    Attributes
    ----------
    vehicle, method, scheme : str
    core : ExportCore
    schedule : GainSchedule
    plan : CausalPlan
    channels : list of (name, unit, what)
        The step's input channels in order.
    inputs : tuple of str
        The road inputs (tyres), in output order.
    dt : float
        Sample time (s).
    notice : str
        The licence and provenance notice (lines without comment markers).
    predict : ndarray (n_q, n_x)
        The observer's one-step prediction of y from its state (gaps: y = A x).
    gaps : GapCounts
        The gap rules in samples (:mod:`modelgen.ecu.bridging`).
    """

    vehicle: str
    method: str
    scheme: str
    core: Any
    schedule: Any
    plan: Any
    channels: list[tuple[str, str, str]]
    inputs: tuple[str, ...]
    dt: float
    notice: str
    predict: Any
    gaps: Any

    @property
    def prefix(self) -> str:
        return f"mg_{self.vehicle}_{self.method.replace('-', '_')}"

    @property
    def macro(self) -> str:
        return self.prefix.upper()

    @property
    def n_integrated(self) -> int:
        return sum(self.plan.integrated) if not self.plan.direct else 0


def c_comment(text: str) -> str:
    """A block comment of the notice lines."""
    lines = text.strip("\n").split("\n")
    return "/*\n" + "".join(f" * {ln}".rstrip() + "\n" for ln in lines) + " */\n"


def macro_name(name: str) -> str:
    return re.sub(r"[^0-9A-Za-z]", "_", name).upper()


def _floats(values: Any, per_line: int = 6, indent: str = "    ") -> str:
    flat = [float_literal(float(np.float32(v))) for v in np.asarray(values).ravel()]
    rows = [", ".join(flat[i:i + per_line]) for i in range(0, len(flat), per_line)]
    return ",\n".join(indent + r for r in rows)


def header(spec: ExportSpec) -> str:
    """``mg_<vehicle>_<observer>.h``: the API, every size, index, unit and status."""
    P, M = spec.prefix, spec.macro
    core = spec.core
    nx, nc, ns = core.fast.size1_in(0), core.fast.size1_in(2), core.coef.size1_in(0)
    lo, hi = spec.schedule.speeds[0], spec.schedule.speeds[-1]
    out = [c_comment(spec.notice)]
    out.append(f"#ifndef {M}_H\n#define {M}_H\n\n#include <stdint.h>\n\n"
               "#ifdef __cplusplus\nextern \"C\" {\n#endif\n")
    out.append(f"""/* {spec.method} sliding-mode observer of {spec.vehicle}
 * ({spec.scheme} scheme, float).
 *
 * Calling sequence, once per sample at {M}_RATE_HZ:
 *
 *     static {P}_state st;                 (static storage: no malloc anywhere)
 *     {P}_init(&st);                       (once; again to restart)
 *     status = {P}_step(&st, y, speed_mps, road, loads);
 *   or, with the caller's validity flags per channel (a bus timeout, a sensor fault bit):
 *     status = {P}_step_masked(&st, y, ok, speed_mps, road, loads);
 *
 * y[{M}_NY]: the raw sensor channels of this sample in the order and units of the
 * {M}_Y_* macros below; speed_mps: the forward speed in m/s (>= 0); road[{M}_NU]: the
 * road height under each tyre in m (relative to the road at the start, positive up);
 * loads[{M}_NU]: the vertical tyre forces in N (0 when a tyre has left the road). Outputs
 * belong to the sample given. road and loads may be the same buffers each call; they must not
 * overlap y or st. The state is written only by {P}_step and {P}_init; one state per vehicle
 * (the functions are reentrant for distinct states). Run time is bounded: straight-line code,
 * no loop depends on the data; no recursion, no double, no errno (build with
 * -fno-math-errno), no libm call but sqrtf and fabsf.
 *
 * A channel is missing when it is NaN or infinite or its ok flag is 0. The sample is then
 * bridged on the observer's model: each coordinate a missing channel feeds takes the
 * observer's own prediction (no output injection from it), and a missing accelerometer is
 * integrated as 0 (its velocity held). A gap longer than
 * {M}_MAX_GAP_SAMPLES restarts the observer and the preprocessing at the first complete
 * sample after it; a gap before the first complete sample skips those samples. The estimate
 * is valid when status has none of the bits {M}_STATUS_NOT_VALID.
 *
 * status is a bit set ({M}_OK = 0): see the {M}_STATUS_* macros. */
#define {M}_RATE_HZ {round(1.0 / spec.dt)}U
#define {M}_DT_S {float_literal(spec.dt)}
#define {M}_NY {len(spec.channels)}U    /* input channels per sample */
#define {M}_NU {len(spec.inputs)}U    /* road inputs (tyres) */
#define {M}_NX {nx}U   /* observer states */
#define {M}_NC {nc}U   /* coefficients at the held speed */
#define {M}_NS {ns}U   /* schedule vector: speed, then the gains */
#define {M}_NPRE {max(1, 8 * spec.n_integrated)}U   /* causal preprocessing states */
#define {M}_SPEED_MIN_MPS {float_literal(lo)}   /* gain schedule range ({lo * 3.6:.6g} km/h) */
#define {M}_SPEED_MAX_MPS {float_literal(hi)}   /* ({hi * 3.6:.6g} km/h) */
/* the coefficients are renewed when the speed moves this much (m/s) */
#define {M}_SPEED_QUANTUM_MPS {float_literal(SPEED_QUANTUM)}
/* m or rad: |y - q_hat| beyond it the observer has lost sliding */
#define {M}_RESIDUAL_BOUND {float_literal(DIVERGENCE_BOUND)}
/* gaps, in samples: bridged up to this long, then a restart */
#define {M}_MAX_GAP_SAMPLES {spec.gaps.max_gap}U
#define {M}_RECOVER_SAMPLES {spec.gaps.recover}U   /* SETTLING after a bridged gap */
#define {M}_SETTLE_SAMPLES {spec.gaps.settle}U    /* SETTLING after a restart */
""")
    out.append("/* Input channels: index in y, then the unit and what the channel measures. */")
    for k, (name, unit, what) in enumerate(spec.channels):
        out.append(f"#define {M}_Y_{macro_name(name)} {k}   /* {unit}: {what} */")
    out.append("\n/* Road inputs: index in road[] and loads[]. */")
    for j, name in enumerate(spec.inputs):
        out.append(f"#define {M}_U_{macro_name(name)} {j}")
    out.append(f"""
/* Status bits of {P}_step. */
#define {M}_OK 0U
#define {M}_STATUS_SPEED_CLAMPED 1U   /* speed outside the schedule range: the nearest end's
                                           gains */
#define {M}_STATUS_INPUT_REJECTED 2U  /* the speed is not finite, or a channel is missing before
                                           the first complete sample: the sample is skipped
                                           (state held), the outputs repeat the last ones */
#define {M}_STATUS_SLIDING_LOST 4U    /* residual above the bound: the estimate is unreliable
                                           until it returns below (e.g. a road event beyond the
                                           gains' design) */
#define {M}_STATUS_RESTARTED 8U       /* the state became non-finite: the observer restarts at the
                                           next sample from its measurement (the preprocessing
                                           too), the outputs repeat the last ones */
#define {M}_STATUS_BRIDGED 16U        /* a channel is missing: the sample ran on the observer's
                                           model (see the calling sequence) */
#define {M}_STATUS_SETTLING 32U       /* after a gap or a restart: the observer is re-entering its
                                           sliding mode */
/* the bits after which the outputs are not an estimate of this sample's road */
#define {M}_STATUS_NOT_VALID ({M}_STATUS_INPUT_REJECTED | {M}_STATUS_SLIDING_LOST | \\
    {M}_STATUS_RESTARTED | {M}_STATUS_BRIDGED | {M}_STATUS_SETTLING)

typedef struct {{
    float x[2][{M}_NX];      /* observer state, double-buffered (x[cur] is current) */
    float c[{M}_NC];         /* coefficients at held_speed */
    float pre[{M}_NPRE];     /* integrators and high-pass states of the accelerometers */
    float road[{M}_NU];      /* last outputs */
    float loads[{M}_NU];
    float held_speed;        /* m/s: the speed c was computed at */
    uint32_t samples;        /* samples processed since init */
    uint32_t gap;            /* missing samples in the current gap */
    uint32_t settling;       /* samples still flagged SETTLING */
    uint8_t cur;             /* 0 or 1 */
    uint8_t started;         /* 0 until the first accepted sample */
    uint8_t clamped;         /* held_speed is outside the schedule range */
    uint8_t probe;           /* the next states checked for finiteness */
    uint8_t restart;         /* restart at the next complete sample */
}} {P}_state;

/* Reset the state: the next sample starts the observer at its measurement. */
void {P}_init({P}_state *st);

/* One sample (see the calling sequence above); returns the status bits. */
uint32_t {P}_step({P}_state *st, const float y[{M}_NY], float speed_mps,
                  float road[{M}_NU], float loads[{M}_NU]);

/* The same with the caller's flags: channel j is used only when ok[j] != 0. */
uint32_t {P}_step_masked({P}_state *st, const float y[{M}_NY], const uint8_t ok[{M}_NY],
                         float speed_mps, float road[{M}_NU], float loads[{M}_NU]);

#ifdef __cplusplus
}}
#endif

#endif /* {M}_H */
""")
    return "\n".join(out)


def source(spec: ExportSpec) -> str:
    """``mg_<vehicle>_<observer>.c``: the core, the schedule, the preprocessing, the step."""
    P, M = spec.prefix, spec.macro
    core, schedule, plan = spec.core, spec.schedule, spec.plan
    coef_src, _ = emit_function(core.coef, f"{P}_coef", ["s"], ["c"])
    fast_src, _ = emit_function(core.fast, f"{P}_fast", ["x", "y", "c"],
                                ["x_next", "road", "loads", "residual"])
    n_nodes, n_gains = schedule.gains.shape
    out = [c_comment(spec.notice)]
    out.append(f'#include "{P}.h"\n#include "mg_math.h"\n')
    nx = core.fast.size1_in(0)
    probe = max(d for d in (1, 2, 3, 4) if nx % d == 0)
    out.append(f"#define {M}_NODES {n_nodes}U\n#define {M}_NQ {core.fast.size1_in(1)}U\n"
               f"#define {M}_PROBE {probe}U   /* states checked for finiteness per sample */\n")
    tables = {"schedule": _schedule_tables(P, M, schedule), "coordinates": "", "highpass": ""}
    if not plan.direct:
        tables["coordinates"] = (
            "    /* y = G b: the coordinates from the channels (weighted least squares). */\n"
            f"    static const float G[{M}_NQ][{M}_NY] = {{\n" + ",\n".join(
                "        {\n" + _floats(row, indent="            ") + "\n        }"
                for row in plan.G) + "\n    };\n")
        if plan.svf is not None:
            f, q = plan.svf
            tables["highpass"] = (
                f"    /* state-variable high-pass at {plan.cutoff_hz:.6g} Hz: f = 2 sin(pi f_c "
                "dt), q = sqrt 2 */\n"
                f"    const float f = {float_literal(f)};\n"
                f"    const float q = {float_literal(q)};\n")
            flags = _flags(plan.integrated)
            tables["coordinates"] += (f"    static const uint8_t integrated[{M}_NY] = "
                                      f"{{ {flags} }};\n")
    out.append("/* The observer's core, emitted from its CasADi expression graph. */")
    out.append(coef_src)
    out.append(fast_src)
    out.append(_schedule_c(P, M, n_gains, tables["schedule"]))
    out.append(_preprocess_c(spec, tables))
    out.append(_bridge_c(spec))
    out.append(_step_c(P, M))
    return "\n".join(out)


def _schedule_tables(P: str, M: str, schedule: Any) -> str:
    n_gains = schedule.gains.shape[1]
    return (f"    /* node speeds (m/s) and the gains designed at each node: "
            f"{', '.join(schedule.names)} */\n"
            f"    static const float node_speed[{M}_NODES] = {{\n"
            f"{_floats(schedule.speeds, indent='        ')}\n    }};\n"
            f"    static const float node_gain[{M}_NODES][{n_gains}] = {{\n" + ",\n".join(
                "        {\n" + _floats(row, indent="            ") + "\n        }"
                for row in schedule.gains) + "\n    };\n")


def _schedule_c(P: str, M: str, n_gains: int, tables: str) -> str:
    return f"""/* s = [speed, gains(speed)], linear between nodes, clamped at the ends; returns 1
 * when clamped. The order of operations is the Python mirror's (modelgen.ecu.schedule). */
static uint8_t {P}_schedule(float speed, float s[{M}_NS])
{{
{tables}    uint32_t k = 0U;
    uint32_t j;
    float v = speed;
    float frac;
    uint8_t clamped = 0U;
    if (v < node_speed[0]) {{
        v = node_speed[0];
        clamped = 1U;
    }}
    if (v > node_speed[{M}_NODES - 1U]) {{
        v = node_speed[{M}_NODES - 1U];
        clamped = 1U;
    }}
    while ((k < ({M}_NODES - 2U)) && (v > node_speed[k + 1U])) {{
        k++;
    }}
    frac = (v - node_speed[k]) / (node_speed[k + 1U] - node_speed[k]);
    s[0] = v;
    for (j = 0U; j < {n_gains}U; j++) {{
        s[j + 1U] = node_gain[k][j] + (frac * (node_gain[k + 1U][j] - node_gain[k][j]));
    }}
    return clamped;
}}
"""


def _preprocess_c(spec: ExportSpec, tables: dict[str, str]) -> str:
    P, M = spec.prefix, spec.macro
    if spec.plan.direct:
        return f"""/* The suite measures every coordinate: y is the channels as they are. */
static void {P}_coordinates(float pre[{M}_NPRE], const float b[{M}_NY], float q[{M}_NQ],
                            uint8_t first)
{{
    uint32_t i;
    (void)pre;
    (void)first;
    for (i = 0U; i < {M}_NQ; i++) {{
        q[i] = b[i];
    }}
}}
"""
    integrate = ""
    if spec.plan.svf is not None:
        integrate = f"""
/* One step of the state-variable high-pass, state z = (low, band): well conditioned at a
 * cut-off of 1e-5 of the sample rate, where a direct-form biquad is not (modelgen.ecu.causal). */
static float {P}_highpass(float z[2], float x)
{{
{tables["highpass"]}    float h;
    z[0] = z[0] + (f * z[1]);
    h = (x - z[0]) - (q * z[1]);
    z[1] = z[1] + (f * h);
    return h;
}}

/* Acceleration (m/s^2) to displacement (m): trapezoid, high-pass, trapezoid, high-pass, from
 * rest. p[8]: previous acceleration, first integral, its filter (2), previous filtered rate,
 * second integral, its filter (2). */
static float {P}_integrate_twice(float p[8], float a, uint8_t first)
{{
    float h1;
    float h2;
    if (first != 0U) {{
        p[0] = a;
        p[1] = 0.0f;
        p[2] = 0.0f;
        p[3] = 0.0f;
        p[4] = 0.0f;
        p[5] = 0.0f;
        p[6] = 0.0f;
        p[7] = 0.0f;
    }} else {{
        p[1] = p[1] + ((0.5f * {M}_DT_S) * (a + p[0]));
        p[0] = a;
    }}
    h1 = {P}_highpass(&p[2], p[1]);
    if (first == 0U) {{
        p[5] = p[5] + ((0.5f * {M}_DT_S) * (h1 + p[4]));
    }}
    p[4] = h1;
    h2 = {P}_highpass(&p[6], p[5]);
    return h2;
}}
"""
    body = f"""{integrate}
/* The coordinates q from the channels b: accelerations integrated causally, then q = G b. */
static void {P}_coordinates(float pre[{M}_NPRE], const float b[{M}_NY], float q[{M}_NQ],
                            uint8_t first)
{{
{tables["coordinates"]}    float v[{M}_NY];
    uint32_t i;
    uint32_t j;
    uint32_t n = 0U;
    for (j = 0U; j < {M}_NY; j++) {{
"""
    if spec.plan.svf is not None:
        body += f"""        if (integrated[j] != 0U) {{
            v[j] = {P}_integrate_twice(&pre[8U * n], b[j], first);
            n++;
        }} else {{
            v[j] = b[j];
        }}
"""
    else:
        body += "        v[j] = b[j];\n"
    body += f"""    }}
    for (i = 0U; i < {M}_NQ; i++) {{
        float acc = 0.0f;
        for (j = 0U; j < {M}_NY; j++) {{
            acc += G[i][j] * v[j];
        }}
        q[i] = acc;
    }}
    (void)n;
    (void)pre;
    (void)first;
}}
"""
    return body


def _flags(values: Any) -> str:
    return ", ".join("1U" if v else "0U" for v in values)


def _bridge_c(spec: ExportSpec) -> str:
    """The coordinates missing channels feed, from the observer's prediction
    (:mod:`modelgen.ecu.bridging`)."""
    from modelgen.ecu.bridging import coordinate_uses

    P, M = spec.prefix, spec.macro
    A = np.asarray(spec.predict)
    uses = coordinate_uses(spec.plan, A.shape[0])
    rows = ",\n".join("        {\n" + _floats(r, indent="            ") + "\n        }"
                      for r in A)
    use_rows = ",\n".join(f"        {{ {_flags(r)} }}" for r in uses)
    return f"""/* Each coordinate of y a missing channel feeds takes the observer's one-step
 * prediction y = A x from its state x after the previous sample (the value that makes its
 * output error zero: no injection from it). */
static void {P}_predict(const float x[{M}_NX], const uint8_t miss[{M}_NY], float q[{M}_NQ])
{{
    static const float A[{M}_NQ][{M}_NX] = {{
{rows}
    }};
    /* uses[i][j]: coordinate i is formed from channel j */
    static const uint8_t uses[{M}_NQ][{M}_NY] = {{
{use_rows}
    }};
    uint32_t i;
    uint32_t j;
    for (i = 0U; i < {M}_NQ; i++) {{
        uint8_t gone = 0U;
        for (j = 0U; j < {M}_NY; j++) {{
            if ((uses[i][j] != 0U) && (miss[j] != 0U)) {{
                gone = 1U;
            }}
        }}
        if (gone != 0U) {{
            float acc = 0.0f;
            for (j = 0U; j < {M}_NX; j++) {{
                acc += A[i][j] * x[j];
            }}
            q[i] = acc;
        }}
    }}
}}
"""


def _step_c(P: str, M: str) -> str:
    return f"""void {P}_init({P}_state *st)
{{
    uint32_t i;
    for (i = 0U; i < {M}_NX; i++) {{
        st->x[0][i] = 0.0f;
        st->x[1][i] = 0.0f;
    }}
    for (i = 0U; i < {M}_NC; i++) {{
        st->c[i] = 0.0f;
    }}
    for (i = 0U; i < {M}_NPRE; i++) {{
        st->pre[i] = 0.0f;
    }}
    for (i = 0U; i < {M}_NU; i++) {{
        st->road[i] = 0.0f;
        st->loads[i] = 0.0f;
    }}
    st->held_speed = 0.0f;
    st->samples = 0U;
    st->cur = 0U;
    st->started = 0U;
    st->clamped = 0U;
    st->probe = 0U;
    st->gap = 0U;
    st->settling = 0U;
    st->restart = 0U;
}}

uint32_t {P}_step({P}_state *st, const float y[{M}_NY], float speed_mps,
                  float road[{M}_NU], float loads[{M}_NU])
{{
    uint8_t ok[{M}_NY];
    uint32_t j;
    for (j = 0U; j < {M}_NY; j++) {{
        ok[j] = 1U;
    }}
    return {P}_step_masked(st, y, ok, speed_mps, road, loads);
}}

/* The gap bookkeeping at a complete sample after missing ones: the restart or the recovery. */
static void {P}_gap_closed({P}_state *st)
{{
    uint32_t hold = {M}_RECOVER_SAMPLES;
    if (st->restart != 0U) {{
        st->started = 0U;
        hold = {M}_SETTLE_SAMPLES;
    }}
    if (st->settling < hold) {{
        st->settling = hold;
    }}
    st->gap = 0U;
    st->restart = 0U;
}}

uint32_t {P}_step_masked({P}_state *st, const float y[{M}_NY], const uint8_t ok[{M}_NY],
                         float speed_mps, float road[{M}_NU], float loads[{M}_NU])
{{
    uint32_t status = {M}_OK;
    uint32_t i;
    float q[{M}_NQ];
    float residual[1];
    float s[{M}_NS];
    float b[{M}_NY];
    uint8_t miss[{M}_NY];
    uint8_t missing = 0U;
    uint8_t first;
    float bad = speed_mps - speed_mps; /* NaN when a value is inf or NaN, else 0 */
    for (i = 0U; i < {M}_NY; i++) {{
        const float d = y[i] - y[i];
        miss[i] = ((ok[i] == 0U) || (d != 0.0f)) ? 1U : 0U;
        missing |= miss[i];
    }}
    if ((bad != 0.0f) || ((missing != 0U) && (st->started == 0U))) {{
        if (bad == 0.0f) {{
            st->restart = 1U; /* a gap before the first complete sample: settle after it */
        }}
        status |= {M}_STATUS_INPUT_REJECTED;
        for (i = 0U; i < {M}_NU; i++) {{
            road[i] = st->road[i];
            loads[i] = st->loads[i];
        }}
        return status;
    }}
    if (missing != 0U) {{
        status |= {M}_STATUS_BRIDGED;
        if (st->gap < {M}_MAX_GAP_SAMPLES) {{
            st->gap++;
        }} else {{
            st->restart = 1U;
        }}
    }} else if ((st->gap > 0U) || (st->restart != 0U)) {{
        {P}_gap_closed(st);
    }} else {{
        /* a complete sample in a complete run */
    }}
    first = (st->started == 0U) ? 1U : 0U;
    if ((first != 0U) || (fabsf(speed_mps - st->held_speed) >= {M}_SPEED_QUANTUM_MPS)) {{
        st->held_speed = speed_mps;
        st->clamped = {P}_schedule(speed_mps, s);
        {P}_coef(s, st->c);
    }}
    for (i = 0U; i < {M}_NY; i++) {{
        /* a missing accelerometer is integrated as 0: its velocity held through the gap */
        b[i] = (miss[i] != 0U) ? 0.0f : y[i];
    }}
    {P}_coordinates(st->pre, b, q, first);
    if (missing != 0U) {{
        {P}_predict(st->x[st->cur], miss, q);
    }}
    if (first != 0U) {{
        for (i = 0U; i < {M}_NX; i++) {{
            st->x[st->cur][i] = (i < {M}_NQ) ? q[i] : 0.0f;
        }}
        st->started = 1U;
        st->probe = 0U;
    }}
    {P}_fast(st->x[st->cur], q, st->c, st->x[st->cur ^ 1U], road, loads, residual);
    st->cur ^= 1U;
    st->samples++;
    /* the outputs every sample, {M}_PROBE states in turn (a non-finite state reaches the
     * outputs within a few samples anyway) */
    bad = residual[0] - residual[0];
    for (i = 0U; i < {M}_NU; i++) {{
        bad += (road[i] - road[i]) + (loads[i] - loads[i]);
    }}
    for (i = 0U; i < {M}_PROBE; i++) {{
        const float v = st->x[st->cur][st->probe + i];
        bad += v - v;
    }}
    st->probe = ((st->probe + {M}_PROBE) < {M}_NX) ? (uint8_t)(st->probe + {M}_PROBE) : 0U;
    if (bad != 0.0f) {{
        status |= {M}_STATUS_RESTARTED;
        st->started = 0U;
        for (i = 0U; i < {M}_NU; i++) {{
            road[i] = st->road[i];
            loads[i] = st->loads[i];
        }}
    }} else {{
        for (i = 0U; i < {M}_NU; i++) {{
            st->road[i] = road[i];
            st->loads[i] = loads[i];
        }}
        if (residual[0] > {M}_RESIDUAL_BOUND) {{
            status |= {M}_STATUS_SLIDING_LOST;
        }}
    }}
    if (st->clamped != 0U) {{
        status |= {M}_STATUS_SPEED_CLAMPED;
    }}
    if (st->settling > 0U) {{
        status |= {M}_STATUS_SETTLING;
        st->settling--;
    }}
    return status;
}}
"""
