/* The lanes loop of modelgen._core.run_lanes: G groups of L drives of N samples each,
 * advanced L at a time by an observer's SIMD lanes variant (mg_registry.h), no Python inside.
 *
 * The arrays are in the lanes layout already (the Python side interleaves y and pads a short
 * group), so the loop copies nothing: per drive its own p and dt go through the scalar setup
 * (c = setup(p, dt), exactly as a scalar run) into the lane-interleaved c, then per sample the
 * lanes function reads row k - 1 of X and writes row k of X and OUT. Every lane equals the
 * scalar run of its drive bit for bit (tests/test_lanes.py). (An earlier version gathered and
 * scattered row-major drives per sample: the scatter cost more than the arithmetic.)
 */
#ifndef MG_LANES_LOOP_H
#define MG_LANES_LOOP_H

#include "mg_convert.h"
#include "mg_registry.h"

/* Needs work_t and Py_ssize_t: included by modelgen_core.c after work_alloc. */

/* The lanes build this CPU runs: 2 AVX-512 (F and DQ), 1 AVX2, 0 the baseline; the
 * environment's MODELGEN_LANES_ISA=avx2 or =base caps it (to compare the builds, or to rule
 * the wider code out), read once. */
static int mg_lanes_level(void) {
    static int level = -1;  /* a race here only writes the same value twice */
    if (level < 0) {
        const char *isa = getenv("MODELGEN_LANES_ISA");
        int cap = isa && strcmp(isa, "base") == 0 ? 0 : isa && strcmp(isa, "avx2") == 0 ? 1 : 2;
        int have = 0;
#if (defined(__GNUC__) || defined(__clang__)) && (defined(__x86_64__) || defined(__i386__))
        __builtin_cpu_init();
        have = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") ? 2
               : __builtin_cpu_supports("avx2") ? 1 : 0;
#endif
        level = have < cap ? have : cap;
    }
    return level;
}

/* The build of one variant at the CPU's level, falling back to narrower builds. */
#define MG_LANES_PICK(e, kind) \
    (mg_lanes_level() >= 2 && (e)->kind##_avx512 ? (e)->kind##_avx512 \
     : mg_lanes_level() >= 1 && (e)->kind##_avx2 ? (e)->kind##_avx2 : (e)->kind##_base)

static const char *mg_lanes_isa(const mg_entry *e) {
    const void *base = e->fast_f64 ? (const void *)e->lanes_f64_base
                                   : (const void *)e->lanes_f32_base;
    const void *avx2 = e->fast_f64 ? (const void *)e->lanes_f64_avx2
                                   : (const void *)e->lanes_f32_avx2;
    const void *avx512 = e->fast_f64 ? (const void *)e->lanes_f64_avx512
                                     : (const void *)e->lanes_f32_avx512;
    if (avx512 && mg_lanes_level() >= 2) return "avx512";
    if (avx2 && mg_lanes_level() >= 1) return "avx2";
    if (base)
#if defined(__x86_64__)
        return "sse2";
#else
        return "base";
#endif
    return NULL;
}

static int mg_lanes_of(const mg_entry *e) { return e->fast_f64 ? MG_LANES_F64 : MG_LANES_F32; }

/* A group's X and OUT rows past the last-level cache are written with non-temporal
 * (streaming) stores: beyond the cache an ordinary store first reads the line it writes (a
 * read-for-ownership), so the full-output run moved each state and output twice; streamed, the
 * lanes function writes its rows into cache-resident buffers and whole lines go straight to
 * memory (full-car sta-implicit, double, 1e6 sample-lanes: 36 -> 20 ns per sample-lane, the
 * in-cache speed, on a Zen 5 host). Inside the cache the rows are written in place: they stay
 * there for whoever reads them next, and the copy costs up to a quarter (the quarter car's
 * short step). The size is the last-level cache one core reaches, read once: on Linux the
 * highest-level unified cache of cpu0 in sysfs (one instance: what its sharing cores have),
 * else the L3 (else L2) that sysconf reports, else 32 MiB. (glibc's sysconf can report the
 * socket's total instead: 384 MiB on a 2-core Zen 5 guest whose L3 instance is 32 MiB, and the
 * full-output float run then stayed in place at half the streamed speed.) */
#if defined(__unix__) || defined(__APPLE__)
#include <unistd.h>
#endif
#include <stdio.h>

/* The size in bytes of sysfs' highest-level unified cache of cpu0, or 0. */
static long mg_sysfs_llc(void) {
    long best = 0;
    int best_level = 0;
#if defined(__linux__)
    for (int index = 0; index < 8; ++index) {
        char path[96], text[32] = {0}, type[32] = {0};
        int level = 0;
        long size = 0;
        char unit = 0;
        FILE *f;
        snprintf(path, sizeof path, "/sys/devices/system/cpu/cpu0/cache/index%d/level", index);
        if (!(f = fopen(path, "r"))) break;
        if (fscanf(f, "%d", &level) != 1) level = 0;
        fclose(f);
        snprintf(path, sizeof path, "/sys/devices/system/cpu/cpu0/cache/index%d/type", index);
        if ((f = fopen(path, "r"))) {
            if (fscanf(f, "%31s", type) != 1) type[0] = 0;
            fclose(f);
        }
        snprintf(path, sizeof path, "/sys/devices/system/cpu/cpu0/cache/index%d/size", index);
        if ((f = fopen(path, "r"))) {
            if (fscanf(f, "%31s", text) != 1) text[0] = 0;
            fclose(f);
        }
        if (sscanf(text, "%ld%c", &size, &unit) < 1 || size <= 0) continue;
        size *= unit == 'K' ? 1L << 10 : unit == 'M' ? 1L << 20 : unit == 'G' ? 1L << 30 : 1;
        if (strcmp(type, "Unified") == 0 && level > best_level) {
            best_level = level;
            best = size;
        }
    }
#endif
    return best;
}

static Py_ssize_t mg_stream_bytes(void) {
    static Py_ssize_t bytes = 0;  /* a race here only writes the same value twice */
    if (bytes == 0) {
        long llc = mg_sysfs_llc();
#if defined(_SC_LEVEL3_CACHE_SIZE)
        if (llc <= 0) llc = sysconf(_SC_LEVEL3_CACHE_SIZE);
#endif
#if defined(_SC_LEVEL2_CACHE_SIZE)
        if (llc <= 0) llc = sysconf(_SC_LEVEL2_CACHE_SIZE);
#endif
        bytes = llc > 0 ? (Py_ssize_t)llc : (Py_ssize_t)32 << 20;
    }
    return bytes;
}

/* dst[0:n] = src[0:n] in non-temporal stores, n a multiple of 4, both 32-byte aligned (one
 * 16- or 32-byte vector at a time; exact copies, so every lane keeps its bits). */
typedef void (*mg_stream_f)(double *restrict, const double *restrict, Py_ssize_t);
#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#include <immintrin.h>
static void mg_stream_base(double *restrict dst, const double *restrict src, Py_ssize_t n) {
    for (Py_ssize_t i = 0; i < n; i += 2) _mm_stream_pd(dst + i, _mm_load_pd(src + i));
}
__attribute__((target("avx2")))
static void mg_stream_avx2(double *restrict dst, const double *restrict src, Py_ssize_t n) {
    for (Py_ssize_t i = 0; i < n; i += 4) _mm256_stream_pd(dst + i, _mm256_load_pd(src + i));
}
#define MG_STREAM_FENCE() _mm_sfence()
#else
#define mg_stream_base NULL
#define mg_stream_avx2 NULL
#define MG_STREAM_FENCE() ((void)0)
#endif

/* Whether a group's X and OUT (`bytes` of them) are streamed (mg_lanes_run's `streamed`):
 * with a stream copy on this machine and both 32-byte aligned. */
static int mg_lanes_streams(mg_stream_f stream, const void *X, const void *OUT, int streamed,
                            Py_ssize_t bytes) {
    return stream && ((uintptr_t)X | (uintptr_t)OUT) % 32 == 0 &&
           (streamed > 0 || (streamed < 0 && bytes > mg_stream_bytes()));
}

/* c = setup(p, dt) of each of the L drives of group g, into the lane-interleaved c of the
 * variant's precision (the float variant through the scalar float run's own buffers, p and dt
 * rounded to float exactly as there). Returns 0, or -1 when a setup call fails. */
static int mg_lanes_setup(const mg_entry *e, work_t *m, Py_ssize_t g, int L, const double *p,
                          const double *dt, void *c) {
    const int nx = e->nx, ny = e->ny, np = e->np, nc = e->nc > 0 ? e->nc : 1, nout = e->nout;
    for (int l = 0; l < L; ++l) {
        Py_ssize_t d = g * L + l;
        if (e->fast_f64) {
            m->arg[0] = p + d * np; m->arg[1] = dt + d; m->res[0] = m->c;
            if (e->setup_f64(m->arg, m->res, m->iw, m->w, 0)) return -1;
            for (int j = 0; j < nc; ++j) ((double *)c)[j * L + l] = m->c[j];
        } else {
            float *pf = m->buf + 2 * nx + ny, *dtf = pf + np, *cf = dtf + 1 + nout;
            for (int j = 0; j < np; ++j) pf[j] = (float)p[d * np + j];
            *dtf = (float)dt[d];
            m->argf[0] = pf; m->argf[1] = dtf; m->resf[0] = cf;
            if (e->setup_f32(m->argf, m->resf, m->iw, m->wf, 0)) return -1;
            for (int j = 0; j < nc; ++j) ((float *)c)[j * L + l] = cf[j];
        }
    }
    return 0;
}

/* Run G groups of L drives, every array in the lanes layout (element j of lane l of a row at
 * [j * L + l]): x0 (G, nx, L), Y (G, N, ny, L), p (G L, np), dt (G L). With cols == NULL:
 * X (G, N, nx, L) and OUT (G, N, nout, L), every state and output of every sample; the lanes
 * function reads the previous row of X and writes the next rows of X and OUT in place (a
 * float variant's double build converts inside). With cols (ncols output indices): X (G, nx, L)
 * receives the state after the last sample and OUT (G, N, ncols, L) the selected outputs only;
 * the states and the full output row stay in two rows of `buf` (in cache), so the memory
 * traffic per sample is y in, ncols values out (a float variant runs its all-float build over
 * float rows there and converts y in and the selected outputs out).
 * `streamed`: 1 streams X and OUT (mg_stream_bytes) whenever they are 32-byte aligned, 0
 * never, -1 when a group writes more than the last-level cache holds.
 * Work memory: `m` (work_alloc) and `buf` of nc + 2 nx + ny + nout + ncols doubles per lane,
 * 64-byte aligned (c in the variant's precision, two state rows, a float y row, one output row,
 * a float row of the selected outputs).
 * Returns 0, or -1 when a setup call fails. */
static int mg_lanes_run(const mg_entry *e, work_t *m, void *buf, Py_ssize_t G, Py_ssize_t N,
                        const double *x0, const double *Y, const double *p, const double *dt,
                        double *X, double *OUT, const int *cols, int ncols, int streamed) {
    const int nx = e->nx, ny = e->ny, nc = e->nc > 0 ? e->nc : 1, nout = e->nout;
    const int L = mg_lanes_of(e), avx2 = mg_lanes_level() >= 1;
    const Py_ssize_t sx = (Py_ssize_t)nx * L, sy = (Py_ssize_t)ny * L;
    const Py_ssize_t so = (Py_ssize_t)nout * L, ss = (Py_ssize_t)ncols * L;
    mg_lanes_f64 f64 = e->fast_f64 ? MG_LANES_PICK(e, lanes_f64) : 0;
    mg_lanes_f32 f32 = e->fast_f32 ? MG_LANES_PICK(e, lanes_f32) : 0;
    mg_lanes_f32f f32f = e->fast_f32 ? MG_LANES_PICK(e, lanes_f32f) : 0;
    void *c = buf;  /* sized as doubles in both precisions: the rows after it stay aligned */
    double *xa = (double *)buf + (Py_ssize_t)nc * L, *xb = xa + sx, *out = xb + sx;
    /* the all-float rows of a float variant's road-only run, in the same space */
    float *fa = (float *)xa, *fb = fa + sx, *fy = fb + sx, *fo = fy + sy, *fs = fo + so;
    mg_narrow_f narrow = avx2 ? mg_narrow_avx2 : mg_narrow_base;
    mg_widen_f widen = avx2 ? mg_widen_avx2 : mg_widen_base;
    mg_stream_f stream = avx2 ? mg_stream_avx2 : mg_stream_base;
#define MG_LANES_STEP(xp, yp, xn, op) \
    (f64 ? f64(xp, yp, (const double *)c, xn, op) : f32(xp, yp, (const float *)c, xn, op))
    for (Py_ssize_t g = 0; g < G; ++g) {
        const double *xg = x0 + g * sx, *Yg = Y + g * N * sy;
        double *Xg = cols ? X + g * sx : X + g * N * sx;
        double *Og = OUT + g * N * (cols ? ss : so);
        if (mg_lanes_setup(e, m, g, L, p, dt, c)) return -1;
        if (!cols && mg_lanes_streams(stream, Xg, Og, streamed,
                                      N * (sx + so) * (Py_ssize_t)sizeof(double))) {
            memcpy(xa, xg, (size_t)sx * sizeof(double));
            for (Py_ssize_t k = 0; k < N; ++k) {
                MG_LANES_STEP(xa, Yg + k * sy, xb, out);
                stream(Xg + k * sx, xb, sx);
                stream(Og + k * so, out, so);
                double *t = xa; xa = xb; xb = t;
            }
            MG_STREAM_FENCE();  /* the streamed rows visible before the caller reads them */
            continue;
        }
        if (!cols) {
            for (Py_ssize_t k = 0; k < N; ++k)
                MG_LANES_STEP(k ? Xg + (k - 1) * sx : xg, Yg + k * sy, Xg + k * sx, Og + k * so);
            continue;
        }
        if (!f64) {  /* float rows in the cache; y narrowed in, the selection widened out */
            narrow(fa, xg, sx);
            for (Py_ssize_t k = 0; k < N; ++k) {
                narrow(fy, Yg + k * sy, sy);
                f32f(fa, fy, (const float *)c, fb, fo);
                for (int j = 0; j < ncols; ++j)
                    memcpy(fs + (Py_ssize_t)j * L, fo + (Py_ssize_t)cols[j] * L,
                           (size_t)L * sizeof(float));
                widen(Og + k * ss, fs, ss);
                float *t = fa; fa = fb; fb = t;
            }
            widen(Xg, fa, sx);
            continue;
        }
        memcpy(xa, xg, (size_t)sx * sizeof(double));
        for (Py_ssize_t k = 0; k < N; ++k) {
            MG_LANES_STEP(xa, Yg + k * sy, xb, out);
            double *row = Og + k * ss;
            for (int j = 0; j < ncols; ++j)
                memcpy(row + (Py_ssize_t)j * L, out + (Py_ssize_t)cols[j] * L,
                       (size_t)L * sizeof(double));
            double *t = xa; xa = xb; xb = t;
        }
        memcpy(Xg, xa, (size_t)sx * sizeof(double));
    }
#undef MG_LANES_STEP
    return 0;
}

/* mg_lanes_run for a float variant over float arrays end to end (x0, Y, X and OUT float32,
 * p and dt double): the all-float build reads and writes the caller's rows directly, with no
 * conversion, and moves half the bytes of the double arrays. Every value is the one the
 * double-array run writes (the float step's results, exactly representable either way), so a
 * lane equals the scalar run of its drive with y rounded to float first: the scalar float run
 * rounds it so too. Same layouts, work memory, `cols` and `streamed` as mg_lanes_run (the
 * streamed copy moves the float rows as bits, two floats per double). */
static int mg_lanes_run_float(const mg_entry *e, work_t *m, void *buf, Py_ssize_t G,
                              Py_ssize_t N, const float *x0, const float *Y, const double *p,
                              const double *dt, float *X, float *OUT, const int *cols,
                              int ncols, int streamed) {
    const int nx = e->nx, ny = e->ny, nc = e->nc > 0 ? e->nc : 1, nout = e->nout;
    const int L = mg_lanes_of(e);
    const Py_ssize_t sx = (Py_ssize_t)nx * L, sy = (Py_ssize_t)ny * L;
    const Py_ssize_t so = (Py_ssize_t)nout * L, ss = (Py_ssize_t)ncols * L;
    mg_lanes_f32f step = MG_LANES_PICK(e, lanes_f32f);
    mg_stream_f stream = mg_lanes_level() >= 1 ? mg_stream_avx2 : mg_stream_base;
    void *c = buf;
    float *fa = (float *)((double *)buf + (Py_ssize_t)nc * L), *fb = fa + sx, *fo = fb + sx;
    for (Py_ssize_t g = 0; g < G; ++g) {
        const float *xg = x0 + g * sx, *Yg = Y + g * N * sy;
        float *Xg = cols ? X + g * sx : X + g * N * sx;
        float *Og = OUT + g * N * (cols ? ss : so);
        if (mg_lanes_setup(e, m, g, L, p, dt, c)) return -1;
        if (!cols && mg_lanes_streams(stream, Xg, Og, streamed,
                                      N * (sx + so) * (Py_ssize_t)sizeof(float))) {
            memcpy(fa, xg, (size_t)sx * sizeof(float));
            for (Py_ssize_t k = 0; k < N; ++k) {
                step(fa, Yg + k * sy, (const float *)c, fb, fo);
                /* L = 16 floats: every row is a whole number of 32-byte vectors */
                stream((double *)(void *)(Xg + k * sx), (const double *)(void *)fb, sx / 2);
                stream((double *)(void *)(Og + k * so), (const double *)(void *)fo, so / 2);
                float *t = fa; fa = fb; fb = t;
            }
            MG_STREAM_FENCE();
            continue;
        }
        if (!cols) {
            for (Py_ssize_t k = 0; k < N; ++k)
                step(k ? Xg + (k - 1) * sx : xg, Yg + k * sy, (const float *)c, Xg + k * sx,
                     Og + k * so);
            continue;
        }
        memcpy(fa, xg, (size_t)sx * sizeof(float));
        for (Py_ssize_t k = 0; k < N; ++k) {
            step(fa, Yg + k * sy, (const float *)c, fb, fo);
            float *row = Og + k * ss;
            for (int j = 0; j < ncols; ++j)
                memcpy(row + (Py_ssize_t)j * L, fo + (Py_ssize_t)cols[j] * L,
                       (size_t)L * sizeof(float));
            float *t = fa; fa = fb; fb = t;
        }
        memcpy(Xg, fa, (size_t)sx * sizeof(float));
    }
    return 0;
}

#endif /* MG_LANES_LOOP_H */
