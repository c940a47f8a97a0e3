/* Text output and exit for the tests and benchmarks: stdio on a host, semihosting on the
 * target (MG_SEMIHOSTING: the debugger or QEMU prints and takes the exit status). */
#ifndef MG_IO_H
#define MG_IO_H

#include <stdint.h>
#include <string.h>

#ifdef MG_SEMIHOSTING
static inline uint32_t mg_semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm("r0") = op;
    register const void *r1 __asm("r1") = arg;
    __asm volatile ("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static inline void mg_print(const char *text)
{
    (void)mg_semihost(0x04U, text); /* SYS_WRITE0 */
}

static inline void mg_exit(int code)
{
    uint32_t block[2];
    block[0] = 0x20026U; /* ADP_Stopped_ApplicationExit */
    block[1] = (uint32_t)code;
    (void)mg_semihost(0x20U, block); /* SYS_EXIT_EXTENDED */
    for (;;) {
    }
}
#else
#include <stdio.h>
#include <stdlib.h>

static inline void mg_print(const char *text)
{
    (void)fputs(text, stdout);
}

static inline void mg_exit(int code)
{
    exit(code);
}
#endif

/* A float from its bits and back (the golden data are stored as bits). */
static inline float mg_io_float(uint32_t u)
{
    float f;
    (void)memcpy(&f, &u, sizeof f);
    return f;
}

static inline uint32_t mg_io_bits(float f)
{
    uint32_t u;
    (void)memcpy(&u, &f, sizeof u);
    return u;
}

/* Decimal text of an unsigned number into buf (at least 11 chars); returns buf. */
static inline char *mg_utoa(uint32_t v, char *buf)
{
    char tmp[11];
    uint32_t n = 0U;
    uint32_t i;
    do {
        tmp[n] = (char)('0' + (char)(v % 10U));
        n++;
        v /= 10U;
    } while (v != 0U);
    for (i = 0U; i < n; i++) {
        buf[i] = tmp[n - 1U - i];
    }
    buf[n] = '\0';
    return buf;
}

static inline void mg_print_u(const char *label, uint32_t v)
{
    char buf[12];
    mg_print(label);
    mg_print(mg_utoa(v, buf));
    mg_print("\n");
}

#endif /* MG_IO_H */
