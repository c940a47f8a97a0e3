/* float <-> double over n values for the float runs (scalar, and the lanes' road-only runs):
 * blocks of 16 with a compile-time inner trip count, so the compiler converts whole vectors
 * (cvtps2pd, cvtpd2ps: the scalar casts' IEEE results, so the float runs stay bit-equal to the
 * float core), then the tail one by one; an AVX2 copy next to the baseline on x86
 * (mg_convert_avx2 picks one). Element by element the conversions cost more than the float
 * step itself. */
#ifndef MG_CONVERT_H
#define MG_CONVERT_H

#include <Python.h>

#define MG_CONVERT_BLOCK 16

#define MG_CONVERSIONS(suffix, attr) \
    attr static void mg_narrow_##suffix(float *restrict dst, const double *restrict src, \
                                        Py_ssize_t n) { \
        Py_ssize_t i = 0; \
        for (; i + MG_CONVERT_BLOCK <= n; i += MG_CONVERT_BLOCK) \
            for (int l = 0; l < MG_CONVERT_BLOCK; ++l) dst[i + l] = (float)src[i + l]; \
        for (; i < n; ++i) dst[i] = (float)src[i]; \
    } \
    attr static void mg_widen_##suffix(double *restrict dst, const float *restrict src, \
                                       Py_ssize_t n) { \
        Py_ssize_t i = 0; \
        for (; i + MG_CONVERT_BLOCK <= n; i += MG_CONVERT_BLOCK) \
            for (int l = 0; l < MG_CONVERT_BLOCK; ++l) dst[i + l] = (double)src[i + l]; \
        for (; i < n; ++i) dst[i] = (double)src[i]; \
    }

MG_CONVERSIONS(base, )
#if (defined(__GNUC__) || defined(__clang__)) && (defined(__x86_64__) || defined(__i386__))
MG_CONVERSIONS(avx2, __attribute__((target("avx2"))))
static int mg_convert_avx2(void) { return __builtin_cpu_supports("avx2"); }
#else
#define mg_narrow_avx2 mg_narrow_base
#define mg_widen_avx2 mg_widen_base
static int mg_convert_avx2(void) { return 0; }
#endif

typedef void (*mg_narrow_f)(float *, const double *, Py_ssize_t);
typedef void (*mg_widen_f)(double *, const float *, Py_ssize_t);

#endif /* MG_CONVERT_H */
