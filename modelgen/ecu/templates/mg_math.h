/* Deterministic float math for the exported observer: the same bits on every C99 compiler
 * and C library (glibc, newlib, ...), given IEEE-754 single precision without contraction
 * (-ffp-contract=off). Only +, -, *, / and sqrtf (all correctly rounded by IEEE-754) and
 * exact bit operations are used, so a host build predicts the target's outputs bit for bit.
 * Accuracy against the exact result (checked against double-precision libm by modelgen's
 * tests): mg_cbrtf within 2 ulp, mg_expf within 2 ulp, mg_logf within 3 ulp; mg_powf's
 * relative error grows with |y ln x| (about 1e-7 (1 + |y ln x|)): the export writes the
 * exponents 1/2, 1/3, 2/3, 3/2 and 2 through sqrtf and mg_cbrtf instead.
 */
#ifndef MG_MATH_H
#define MG_MATH_H

#include <math.h>
#include <stdint.h>

typedef union {
    float f;
    uint32_t u;
} mg_float_bits;

static inline float mg_from_bits(uint32_t u)
{
    mg_float_bits b;
    b.u = u;
    return b.f;
}

static inline uint32_t mg_bits(float f)
{
    mg_float_bits b;
    b.f = f;
    return b.u;
}

static inline float mg_sq(float x)
{
    return x * x;
}

/* fmaxf/fminf of C99: a NaN argument loses to a number. */
static inline float mg_fmaxf(float a, float b)
{
    return ((a > b) || (b != b)) ? a : b;
}

static inline float mg_fminf(float a, float b)
{
    return ((a < b) || (b != b)) ? a : b;
}

static inline float mg_signf(float x)
{
    return (x < 0.0f) ? -1.0f : ((x > 0.0f) ? 1.0f : x);
}

/* Real cube root of x >= 0 (pow(x, 1/3) semantics: NaN below 0, x itself for 0, inf and
 * NaN). A bit-level first guess (the exponent divided by 3) and three Newton steps. */
static inline float mg_cbrtf(float x)
{
    float r = x;
    if (x < 0.0f) {
        r = NAN;
    } else if ((x > 0.0f) && (x <= 3.4e38f)) {
        float v = x;
        float scale = 1.0f;
        float y;
        if (x < 1.0e-30f) {
            v = x * 1.23794004e27f; /* 2^90 = (2^30)^3: exact scalings */
            scale = 9.31322575e-10f; /* 2^-30 */
        }
        y = mg_from_bits((mg_bits(v) / 3U) + 0x2a51067fU);
        y = y - (((y * y * y) - v) / (3.0f * y * y));
        y = y - (((y * y * y) - v) / (3.0f * y * y));
        y = y - (((y * y * y) - v) / (3.0f * y * y));
        r = y * scale;
    } else {
        /* 0, inf or NaN: the argument itself */
    }
    return r;
}

/* e^x: x = n ln2 + r with |r| <= ln2/2 (ln2 split in two for an exact product), a degree-7
 * Taylor polynomial of e^r, times 2^n built from its bits (in two factors near the ends of
 * the exponent range). */
static inline float mg_expf(float x)
{
    float r = x;
    if (x > 88.7f) {
        r = INFINITY;
    } else if (x < -103.0f) {
        r = 0.0f;
    } else if (x == x) {
        const float t = x * 1.44269504f;
        const int32_t k = (t >= 0.0f) ? (int32_t)(t + 0.5f) : -(int32_t)(0.5f - t);
        const float n = (float)k;
        const int32_t k1 = k / 2;
        const int32_t k2 = k - k1;
        const float e = (x - (n * 0.693145752f)) - (n * 1.42860677e-6f);
        const float p = 1.0f + (e * (1.0f + (e * (0.5f + (e * (0.166666667f + (e * (0.0416666667f
            + (e * (0.00833333333f + (e * (0.00138888889f + (e * 1.98412698e-4f)))))))))))));
        const uint32_t b1 = (uint32_t)k1 + 127U; /* k1, k2 >= -75: normal powers of two */
        const uint32_t b2 = (uint32_t)k2 + 127U;
        r = (p * mg_from_bits(b1 << 23U)) * mg_from_bits(b2 << 23U);
    } else {
        /* NaN: itself */
    }
    return r;
}

/* ln x for x > 0: x = m 2^e with m in [sqrt(1/2), sqrt(2)), ln m = 2 atanh(f / (2 + f)),
 * f = m - 1, by its odd series to s^11. */
static inline float mg_logf(float x)
{
    float r = x;
    if (x < 0.0f) {
        r = NAN;
    } else if (x == 0.0f) {
        r = -INFINITY;
    } else if ((x > 0.0f) && (x <= 3.4e38f)) {
        float v = x;
        float shift = 0.0f;
        float m;
        float high = 0.0f;
        uint32_t u;
        uint32_t ebits;
        int32_t e0;
        float e;
        float f;
        if (x < 1.17549435e-38f) {
            v = x * 16777216.0f; /* 2^24: a subnormal made normal */
            shift = 24.0f;
        }
        u = mg_bits(v);
        m = mg_from_bits((u & 0x007fffffU) | 0x3f800000U);
        if (m > 1.41421356f) {
            m = m * 0.5f;
            high = 1.0f;
        }
        ebits = u >> 23U;
        e0 = (int32_t)ebits - 127;
        e = ((float)e0 + high) - shift;
        f = m - 1.0f;
        const float s = f / (2.0f + f);
        const float z = s * s;
        const float series = 1.0f + (z * (0.333333333f + (z * (0.2f + (z * (0.142857143f
            + (z * (0.111111111f + (z * 0.0909090909f)))))))));
        r = (e * 0.693145752f) + ((e * 1.42860677e-6f) + ((2.0f * s) * series));
    } else {
        /* inf or NaN: itself */
    }
    return r;
}

/* x^y for x >= 0 (NaN below 0): e^(y ln x); 1 when y is 0. */
static inline float mg_powf(float x, float y)
{
    float r;
    if (y == 0.0f) {
        r = 1.0f;
    } else if (x == 0.0f) {
        r = (y > 0.0f) ? 0.0f : INFINITY;
    } else {
        r = mg_expf(y * mg_logf(x));
    }
    return r;
}

#endif /* MG_MATH_H */
