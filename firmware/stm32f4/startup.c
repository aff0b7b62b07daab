/* startup.c - vector table, reset handler and fault handlers
 *
 * The Cortex-M4 reads the initial stack pointer and the reset handler's
 * address from the first two words of flash (0x08000000, aliased at 0
 * when booting from main flash). The reset handler enables the FPU (the
 * core is compiled for the hard-float ABI), copies .data from flash,
 * zeroes .bss and calls main().
 *
 * Every fault and every interrupt this port does not use ends in
 * fault_halt(): outputs to their safe levels, interrupts off, and a spin
 * until the independent watchdog resets the MCU. The core then sees a
 * watchdog reset, reports OGM_FAULT_WATCHDOG and requires homing, which is
 * the right outcome for "something went badly wrong".
 */
#include <stdint.h>

#include "internal.h" // gpio_force_safe, tim5_isr, usb_isr
#include "stm32f4.h"  // SCB, IRQ_*

/* Linker script symbols (stm32f4-sections.ld). */
extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[];
extern uint32_t _estack[];

int main(void);

typedef void (*isr_fn)(void);

struct vector_table {
	uint32_t *initial_sp;
	isr_fn exception[15]; /* Reset .. SysTick, vector numbers 1..15 */
	isr_fn irq[IRQ_COUNT];
};

extern const struct vector_table vector_table;

/* Never returns; see the file comment. */
static void __attribute__((noreturn)) fault_halt(void)
{
	__asm volatile("cpsid i" ::: "memory");
	gpio_force_safe();
	for (;;)
		;
}

static void nmi_handler(void)
{
	fault_halt();
}

static void hard_fault_handler(void)
{
	fault_halt();
}

static void unused_handler(void)
{
	fault_halt();
}

/* Everything after the FPU is on: .data, .bss, fault setup, main().
 * noinline keeps all of it (main() and the whole core inline here under
 * LTO) out of reset_handler, so no FP instruction or FP register save can
 * be scheduled before CPACR enables the FPU. The loops stay loops, not
 * memcpy/memset calls, though it hardly matters after that point. */
static void __attribute__((noreturn, noinline,
                           optimize("no-tree-loop-distribute-patterns")))
start_c(void)
{
	const uint32_t *src = _sidata;
	for (uint32_t *dst = _sdata; dst < _edata;)
		*dst++ = *src++;
	for (uint32_t *dst = _sbss; dst < _ebss;)
		*dst++ = 0;

	/* Separate handlers for MemManage/BusFault/UsageFault instead of
	 * escalation to HardFault; divide by zero traps instead of
	 * silently giving 0. */
	SCB->shcsr |= SCB_SHCSR_MEMFAULTENA | SCB_SHCSR_BUSFAULTENA |
	              SCB_SHCSR_USGFAULTENA;
	SCB->ccr |= SCB_CCR_DIV_0_TRP;

	/* Whatever ran before (a bootloader) may have left interrupts
	 * enabled, pending or globally masked: start clean. */
	for (unsigned i = 0; i < 8; i++) {
		NVIC->icer[i] = 0xffffffffu;
		NVIC->icpr[i] = 0xffffffffu;
	}
	__asm volatile("cpsie i" ::: "memory");

	main();
	fault_halt(); /* main() never returns */
}

/* Global: the linker script's ENTRY and the image check name it. */
void reset_handler(void);

void __attribute__((noreturn, used)) reset_handler(void)
{
	/* CP10/CP11 full access before any floating-point instruction. */
	SCB->cpacr |= SCB_CPACR_CP10_CP11_FULL;
	/* Our table, also when entered from the ROM bootloader with BOOT0
	 * high (address 0 then aliases system memory, not this flash). */
	SCB->vtor = (uint32_t)(uintptr_t)&vector_table;
	__asm volatile("dsb\n\tisb" ::: "memory");
	start_c();
}

/* An unused vector points at unused_handler: a stray interrupt is a bug
 * and stops the machine rather than jumping to address 0. The range
 * initialiser is overridden on purpose for the vectors in use. */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Woverride-init"
__attribute__((section(".isr_vector"), used))
const struct vector_table vector_table = {
        .initial_sp = _estack,
        .exception =
                {
                        reset_handler,      /* 1 Reset */
                        nmi_handler,        /* 2 NMI */
                        hard_fault_handler, /* 3 HardFault */
                        unused_handler,     /* 4 MemManage */
                        unused_handler,     /* 5 BusFault */
                        unused_handler,     /* 6 UsageFault */
                        0, 0, 0, 0,         /* 7..10 reserved */
                        unused_handler,     /* 11 SVCall */
                        unused_handler,     /* 12 DebugMonitor */
                        0,                  /* 13 reserved */
                        unused_handler,     /* 14 PendSV */
                        unused_handler,     /* 15 SysTick (unused) */
                },
        .irq =
                {
                        [0 ... IRQ_COUNT - 1] = unused_handler,
                        [IRQ_TIM5] = tim5_isr,
                        [IRQ_OTG_FS] = usb_isr,
                },
};
#pragma GCC diagnostic pop

_Static_assert(sizeof(struct vector_table) == 4 * (16 + IRQ_COUNT),
               "vector table layout");
