/* Example firmware loop: the observer at @M@_RATE_HZ from a timer, static buffers only.
 * Replace read_channels(), read_speed() and publish() with the controller's drivers; here
 * they replay silence and print the first outputs (semihosting), so the loop runs on QEMU. */
#include <stdint.h>
#include "@P@.h"
#include "mg_io.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010U)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014U)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018U)
#define CPU_HZ 25000000U /* the MPS2 AN386's clock; 168 MHz on a typical Cortex-M4F ECU */
#define EXAMPLE_SAMPLES 2000U

static @P@_state observer;
static float channels[@M@_NY];
static float road[@M@_NU];
static float loads[@M@_NU];

static void read_channels(float y[@M@_NY])
{
    uint32_t i;
    for (i = 0U; i < @M@_NY; i++) {
        y[i] = 0.0f; /* the sensors' driver: SI units, see the @M@_Y_* macros */
    }
}

static float read_speed(void)
{
    return 20.0f; /* m/s, from the vehicle bus */
}

static void publish(uint32_t status)
{
    (void)status; /* to the bus: road[], loads[], status */
}

int main(void)
{
    uint32_t k;
    uint32_t all = 0U;
    @P@_init(&observer);
    SYST_RVR = (CPU_HZ / @M@_RATE_HZ) - 1U;
    SYST_CVR = 0U;
    SYST_CSR = 5U; /* processor clock, counting, no interrupt: the loop polls COUNTFLAG */
    for (k = 0U; k < EXAMPLE_SAMPLES; k++) {
        uint32_t status;
        while ((SYST_CSR & 0x10000U) == 0U) {
            /* wait for the next sample period */
        }
        read_channels(channels);
        status = @P@_step(&observer, channels, read_speed(), road, loads);
        publish(status);
        all |= status;
    }
    mg_print_u("example: samples ", EXAMPLE_SAMPLES);
    mg_print_u("example: status bits seen ", all);
    return 0;
}
