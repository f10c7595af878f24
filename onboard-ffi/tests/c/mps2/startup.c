/* Reset and fault handlers of the C firmware for QEMU's mps2-an386 (Cortex-M4F): the vector
 * table, the FPU switched on, then newlib's start-up (libgloss's rdimon crt0: .bss cleared,
 * semihosting opened, the command line from QEMU as argv, main, exit through semihosting).
 * A fault exits with status 3 instead of hanging the emulator.
 */
#include <stdint.h>
#include <stdlib.h>

extern void _start(void);
extern uint32_t __stack;

void Reset_Handler(void) {
    /* CPACR: full access to CP10 and CP11 (the FPU) before the first float instruction. */
    *(volatile uint32_t *)0xE000ED88 |= 0xFu << 20;
    __asm volatile("dsb\n\tisb");
    _start();
    for (;;) {
    }
}

static void Fault_Handler(void) { _Exit(3); }

__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))(&__stack), /* initial stack pointer */
    Reset_Handler,
    Fault_Handler, /* NMI */
    Fault_Handler, /* HardFault */
    Fault_Handler, /* MemManage */
    Fault_Handler, /* BusFault */
    Fault_Handler, /* UsageFault */
};
