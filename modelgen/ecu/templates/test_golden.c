/* Golden test: replay the recorded inputs of test/golden.h through @P@_step and require
 * the recorded outputs bit for bit (road, loads and status of every sample). Exit status 0
 * when all agree, 1 otherwise; the first differences are printed. */
#include <stdint.h>
#include "@P@.h"
#include "golden.h"
#include "mg_io.h"

static @P@_state state;

int main(void)
{
    float y[@M@_NY];
    float road[@M@_NU];
    float loads[@M@_NU];
    uint32_t k;
    uint32_t i;
    uint32_t bad = 0U;
    @P@_init(&state);
    for (k = 0U; k < GOLDEN_N; k++) {
        uint32_t status;
        uint32_t wrong = 0U;
        for (i = 0U; i < @M@_NY; i++) {
            y[i] = mg_io_float(golden_y[k][i]);
        }
        status = @P@_step(&state, y, mg_io_float(golden_speed[k]), road, loads);
        for (i = 0U; i < @M@_NU; i++) {
            wrong += (mg_io_bits(road[i]) != golden_road[k][i]) ? 1U : 0U;
            wrong += (mg_io_bits(loads[i]) != golden_loads[k][i]) ? 1U : 0U;
        }
        wrong += (status != golden_status[k]) ? 1U : 0U;
        if ((wrong != 0U) && (bad < 5U)) {
            mg_print_u("golden: outputs differ at sample ", k);
        }
        bad += (wrong != 0U) ? 1U : 0U;
    }
    mg_print_u("golden: samples ", GOLDEN_N);
    mg_print_u("golden: samples that differ ", bad);
    mg_print((bad == 0U) ? "golden: PASS\n" : "golden: FAIL\n");
    return (bad == 0U) ? 0 : 1;
}
