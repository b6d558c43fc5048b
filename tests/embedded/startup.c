/* Minimal start-up for a Cortex-M4F under QEMU (-M mps2-an386, RAM at address 0), with newlib's
 * semihosting run-time (--specs=rdimon.specs):
 * - a 16-entry vector table in section .vectors (linked at 0 with -Wl,--section-start=.vectors=0x0):
 *   initial stack pointer (__stack_top, from -Wl,--defsym), reset handler, then fault handlers;
 * - the reset handler grants full access to the FPU (CPACR, coprocessors 10 and 11) and calls
 *   newlib's _start, which sets up the C run-time, calls main and exits through semihosting
 *   with main's return value;
 * - any fault or unexpected exception makes the semihosting exit call (SYS_EXIT, 0x18, reason
 *   ADP_Stopped_RunTimeErrorUnknown 0x20023) so that QEMU ends with status 1 instead of hanging.
 */
#include <stdint.h>

extern void _start(void);
extern char __stack_top[];

void sg_reset_handler(void);
void sg_fault_handler(void);

typedef void (*sg_vector)(void);

__attribute__((section(".vectors"), used)) static const sg_vector sg_vectors[16] = {
    (sg_vector)(uintptr_t)__stack_top,
    sg_reset_handler,
    sg_fault_handler, sg_fault_handler, sg_fault_handler, sg_fault_handler, sg_fault_handler,
    sg_fault_handler, sg_fault_handler, sg_fault_handler, sg_fault_handler, sg_fault_handler,
    sg_fault_handler, sg_fault_handler, sg_fault_handler, sg_fault_handler,
};

void sg_reset_handler(void)
{
    volatile uint32_t *const cpacr = (volatile uint32_t *)0xE000ED88u;
    *cpacr |= 0xFu << 20;                       /* CP10, CP11: full access */
    __asm volatile("dsb\n\tisb" ::: "memory");
    _start();
    sg_fault_handler();                         /* _start does not return */
}

void sg_fault_handler(void)
{
    register uint32_t op __asm("r0") = 0x18u;         /* SYS_EXIT */
    register uint32_t reason __asm("r1") = 0x20023u;  /* ADP_Stopped_RunTimeErrorUnknown */
    __asm volatile("bkpt 0xab" : : "r"(op), "r"(reason) : "memory");
    for (;;) {
    }
}
