/* irq.c - board/irq.h on the Cortex-M4: PRIMASK masks every interrupt */
#include <stdint.h>

#include "board/irq.h"
#include "internal.h" // nvic_enable
#include "stm32f4.h"  // NVIC

void irq_disable(void)
{
	__asm volatile("cpsid i" ::: "memory");
}

void irq_enable(void)
{
	__asm volatile("cpsie i" ::: "memory");
}

irqstatus_t irq_save(void)
{
	irqstatus_t flag;
	__asm volatile("mrs %0, primask\n\tcpsid i" : "=r"(flag)::"memory");
	return flag;
}

void irq_restore(irqstatus_t flag)
{
	__asm volatile("msr primask, %0" ::"r"(flag) : "memory");
}

/* WFI also wakes on an interrupt that is pending while PRIMASK masks it,
 * so a caller that disabled interrupts to check for work cannot miss one.
 * TIM5's 10 ms heartbeat (tim5.c) bounds the sleep, so the main loop
 * always comes round to kick the watchdog. */
void irq_wait(void)
{
	__asm volatile("dsb\n\twfi" ::: "memory");
}

void nvic_enable(unsigned irq, uint8_t prio)
{
	NVIC->ipr[irq] = prio;
	NVIC->icpr[irq >> 5] = 1u << (irq & 31);
	NVIC->iser[irq >> 5] = 1u << (irq & 31);
}
