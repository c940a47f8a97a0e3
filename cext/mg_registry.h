/* The interface between the hand-written extension (modelgen_core.c) and the generated
 * registry (generated/registry.c): one entry per generated observer step function.
 *
 * Every generated function has CasADi's calling convention
 *     int f(const real **arg, real **res, long long *iw, real *w, int mem)
 * where real is double or float. The registry holds the split of each step function
 * step(x, y, p, dt) -> (x_next, out) for runs at fixed p and dt: setup with arguments (p, dt)
 * and result c (nc values), and fast with arguments (x, y, c) and results (x_next, out);
 * fast(x, y, setup(p, dt)) equals step(x, y, p, dt) bit for bit.
 */
#ifndef MG_REGISTRY_H
#define MG_REGISTRY_H

typedef long long mg_int;
typedef int (*mg_step_f64)(const double **arg, double **res, mg_int *iw, double *w, int mem);
typedef int (*mg_step_f32)(const float **arg, float **res, mg_int *iw, float *w, int mem);
typedef int (*mg_work)(mg_int *sz_arg, mg_int *sz_res, mg_int *sz_iw, mg_int *sz_w);

/* The SIMD lanes variant of a fast function: L drives per call over structure-of-arrays buffers
 * (element j of lane l at [j * L + l]): x (nx L), y (ny L), c (nc L) -> x_next (nx L),
 * out (nout L); every lane equals fast() bit for bit (modelgen/codegen/emit_lanes.py). x, y,
 * x_next and out are double in both precisions (a float variant converts them inside), c is the
 * variant's precision. One build for the compiler's baseline instruction set, one for AVX2 and
 * one for AVX-512 (x86, GCC or Clang), picked at run time. */
typedef void (*mg_lanes_f64)(const double *, const double *, const double *, double *, double *);
typedef void (*mg_lanes_f32)(const double *, const double *, const float *, double *, double *);
/* ... and a float variant's all-float build (x, y, x_next, out float too) */
typedef void (*mg_lanes_f32f)(const float *, const float *, const float *, float *, float *);
#define MG_LANES_F64 8
#define MG_LANES_F32 16
#if defined(__GNUC__) || defined(__clang__)
#define MG_LANES_BASE(s) s##_base
#if defined(__x86_64__) || defined(__i386__)
#define MG_LANES_AVX2(s) s##_avx2
#define MG_LANES_AVX512(s) s##_avx512
#define MG_LANES_DECLARE(io, real, s) \
    void s##_base(const io *, const io *, const real *, io *, io *); \
    void s##_avx2(const io *, const io *, const real *, io *, io *); \
    void s##_avx512(const io *, const io *, const real *, io *, io *);
#else
#define MG_LANES_AVX2(s) 0
#define MG_LANES_AVX512(s) 0
#define MG_LANES_DECLARE(io, real, s) \
    void s##_base(const io *, const io *, const real *, io *, io *);
#endif
#else
#define MG_LANES_BASE(s) 0
#define MG_LANES_AVX2(s) 0
#define MG_LANES_AVX512(s) 0
#define MG_LANES_DECLARE(io, real, s)
#endif

typedef struct {
    const char *name;        /* "<vehicle>/<observer>/<scheme>/<variant>" */
    mg_step_f64 setup_f64, fast_f64; /* set for double variants, else 0 */
    mg_step_f32 setup_f32, fast_f32; /* set for float variants, else 0 */
    mg_work setup_work, fast_work;   /* work-vector sizes of setup and fast */
    int nx, ny, np, nc, nout; /* state, measurement, parameter, setup-result, output lengths */
    const char *layout_hash; /* sha256 of the layout's names, checked by the Python side */
    mg_lanes_f64 lanes_f64_base, lanes_f64_avx2, lanes_f64_avx512; /* or 0: no lanes variant */
    mg_lanes_f32 lanes_f32_base, lanes_f32_avx2, lanes_f32_avx512;
    mg_lanes_f32f lanes_f32f_base, lanes_f32f_avx2, lanes_f32f_avx512;
} mg_entry;

/* The model of a vehicle: out = [M, B, K (n_q x n_q each), C, D (n_q x n_u each), static tyre
 * loads (n_u), tyre offsets (n_u), track signs (n_u), track width (1), deflection Jacobian
 * (n_u x n_q)], matrices row-major, from the flat vehicle parameter vector. */
typedef struct {
    const char *vehicle;
    mg_step_f64 eval;        /* arg: p; res: out */
    mg_work work;
    int nq, nu, np, nout;
} mg_model;

/* The truth simulator of a vehicle: step(x, u0, v0, u1, v1, p, dt) -> x_next over one output
 * interval (x = [q; q']), out(q, qd, u, ud, p) -> [q''; deflections; corner accelerations;
 * body-point acceleration components (3)], nout values. */
typedef struct {
    const char *name;        /* "<vehicle>/nonlinear" or "<vehicle>/linear" */
    mg_step_f64 step;
    mg_work step_work;
    mg_step_f64 out;
    mg_work out_work;
    int nq, nu, np, nout;
} mg_truth;

extern const mg_entry mg_registry[];
extern const int mg_registry_size;
extern const mg_model mg_models[];
extern const int mg_models_size;
extern const mg_truth mg_truths[];
extern const int mg_truths_size;

#endif
