/* Target benchmark: the stack the run uses below main (a painted region, scanned after
 * the run: the benchmark loop's frame and the step's) and markers around each step for counting the instructions it
 * executes (modelgen bench ecu runs this under QEMU with an instruction trace). */
#include <stdint.h>
#include "@P@.h"
#include "golden.h"
#include "mg_io.h"

#define PAINT_WORDS 1024U
#define PAINT 0xA5C3E1F7U
#ifndef BENCH_STEPS
#define BENCH_STEPS 40U
#endif
#ifndef BENCH_FIRST
#define BENCH_FIRST 0U
#endif

static @P@_state state;

__attribute__((noinline)) void mg_bench_begin(void)
{
    __asm volatile ("" ::: "memory");
}

__attribute__((noinline)) void mg_bench_end(void)
{
    __asm volatile ("" ::: "memory");
}

/* The stack pointer of the caller. */
__attribute__((noinline)) static uint32_t stack_pointer(void)
{
    uint32_t sp;
    __asm volatile ("mov %0, sp" : "=r"(sp));
    return sp;
}

/* Paint PAINT_WORDS words below top (the region starts 16 words below it, below this
 * function's own frame). */
__attribute__((noinline)) static void paint(uint32_t top)
{
    volatile uint32_t *p = (volatile uint32_t *)(top - 64U);
    uint32_t i;
    for (i = 0U; i < PAINT_WORDS; i++) {
        *(p - i) = PAINT;
    }
}

/* Bytes below top that the run wrote (the lowest unpainted word of the region). */
static uint32_t used_below(uint32_t top)
{
    const volatile uint32_t *p = (const volatile uint32_t *)(top - 64U) - (PAINT_WORDS - 1U);
    uint32_t i = 0U;
    while ((i < PAINT_WORDS) && (p[i] == PAINT)) {
        i++;
    }
    return 64U + ((PAINT_WORDS - 1U - i) * 4U);
}

__attribute__((noinline)) static uint32_t run(uint32_t first, uint32_t n, int marked)
{
    float y[@M@_NY];
    float road[@M@_NU];
    float loads[@M@_NU];
    uint32_t k;
    uint32_t i;
    uint32_t status = 0U;
    for (k = 0U; (k < first + n) && (k < GOLDEN_N); k++) {
        for (i = 0U; i < @M@_NY; i++) {
            y[i] = mg_io_float(golden_y[k][i]);
        }
        if (marked && (k >= first)) {
            mg_bench_begin();
        }
        status |= @P@_step(&state, y, mg_io_float(golden_speed[k]), road, loads);
        if (marked && (k >= first)) {
            mg_bench_end();
        }
    }
    return status;
}

int main(void)
{
    uint32_t top;
    uint32_t status;
    @P@_init(&state);
    top = stack_pointer();
    paint(top);
    status = run(0U, GOLDEN_N, 0);
    mg_print_u("bench: stack bytes below main ", used_below(top));
    mg_print_u("bench: state bytes ", (uint32_t)sizeof state);
    @P@_init(&state);
    status |= run(BENCH_FIRST, BENCH_STEPS, 1);
    mg_print_u("bench: status bits ", status);
    return 0;
}
