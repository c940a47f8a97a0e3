/* Bare-metal start-up for the Cortex-M4F of the MPS2 AN386: the vector table, the reset
 * handler (FPU on, .data copied, .bss zeroed, main called) and a fault handler that reports
 * through semihosting instead of hanging. */
#include <stdint.h>
#include "mg_io.h"

extern uint32_t _sidata;
extern uint32_t _sdata;
extern uint32_t _edata;
extern uint32_t _sbss;
extern uint32_t _ebss;
extern uint32_t _stack_top;
extern int main(void);

void mg_reset(void);
void mg_fault(void);

__attribute__((section(".vectors"), used))
static void (*const mg_vectors[16])(void) = {
    (void (*)(void))(&_stack_top), mg_reset, mg_fault, mg_fault, mg_fault, mg_fault, mg_fault,
    0, 0, 0, 0, mg_fault, mg_fault, 0, mg_fault, mg_fault
};

void mg_reset(void)
{
    volatile uint32_t *const cpacr = (volatile uint32_t *)0xE000ED88U;
    uint32_t *src = &_sidata;
    uint32_t *dst = &_sdata;
    *cpacr |= (0xFU << 20); /* CP10 and CP11: the FPU */
    __asm volatile ("dsb\n\tisb" ::: "memory");
    while (dst < &_edata) {
        *dst = *src;
        dst++;
        src++;
    }
    for (dst = &_sbss; dst < &_ebss; dst++) {
        *dst = 0U;
    }
    mg_exit(main());
}

void mg_fault(void)
{
    mg_print("fault: the program took an exception\n");
    mg_exit(3);
}
