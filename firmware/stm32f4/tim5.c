/* tim5.c - board/clock.h and board/timer.h on TIM5, a 32-bit timer
 *
 * TIM5 counts at 1 MHz (APB1 timer clock / PSC) from 0 to 0xffffffff and
 * wraps every 71.6 minutes; the update interrupt of each wrap increments
 * the upper 32 bits of clock_now_us(). Three jobs share the one counter
 * and its interrupt (RM0383 13.3):
 *
 *   update (UIF)     the 64-bit extension
 *   compare 1 (CC1)  timer_arm(): the scheduler's one-shot
 *   compare 2 (CC2)  a 10 ms heartbeat that only wakes irq_wait()'s WFI,
 *                    so the main loop kicks the watchdog even when idle
 *
 * No SysTick: one time base for timestamps and step timing, so they can
 * never drift apart.
 */
#include <stdint.h>

#include "board/clock.h" // clock_now_us
#include "board/irq.h"   // irq_save
#include "board/timer.h" // timer_arm
#include "fw.h"          // fw_timer_isr
#include "internal.h"    // RCC_APB1_TIM_HZ, nvic_enable
#include "stm32f4.h"

#define TICK_HZ 1000000u
#define HEARTBEAT_US 10000u

_Static_assert(RCC_APB1_TIM_HZ % TICK_HZ == 0, "TIM5 clock not whole MHz");

static volatile uint32_t clock_hi;   /* wraps of TIM5->cnt so far */
static volatile uint64_t armed_when; /* timer_arm()'s time */
static volatile uint8_t armed;       /* 1 while armed_when is pending */

void tim5_init(void)
{
	RCC->apb1enr |= RCC_APB1ENR_TIM5EN;
	RCC->apb1rstr |= RCC_APB1RSTR_TIM5RST;
	RCC->apb1rstr &= ~RCC_APB1RSTR_TIM5RST;
	/* Stop the clock while a debugger halts the core: a breakpoint must
	 * not look like a late timer. */
	DBGMCU->apb1_fz |= DBGMCU_APB1_FZ_TIM5;

	TIM5->psc = RCC_APB1_TIM_HZ / TICK_HZ - 1;
	TIM5->arr = 0xffffffffu;
	TIM5->cr1 = TIM_CR1_URS; /* UG below must not count as a wrap */
	TIM5->egr = TIM_EGR_UG;  /* load PSC, clear CNT */
	TIM5->sr = 0;
	TIM5->ccr[1] = HEARTBEAT_US;
	clock_hi = 0;
	armed = 0;
	TIM5->dier = TIM_DIER_UIE | TIM_DIER_CC2IE;
	nvic_enable(IRQ_TIM5, IRQ_PRIO_TIM5);
	TIM5->cr1 |= TIM_CR1_CEN;
}

uint64_t clock_now_us(void)
{
	irqstatus_t f = irq_save();
	uint32_t hi = clock_hi;
	uint32_t lo = TIM5->cnt;
	/* A wrap the ISR has not counted yet (we are in a critical section
	 * or a higher-priority context): count it here, and read CNT again
	 * so lo is certainly from after the wrap. */
	if (TIM5->sr & TIM_SR_UIF) {
		hi++;
		lo = TIM5->cnt;
	}
	irq_restore(f);
	return (uint64_t)hi << 32 | lo;
}

void tim5_delay_us(uint32_t us)
{
	uint64_t end = clock_now_us() + us;
	while (clock_now_us() < end)
		;
}

void timer_arm(uint64_t when_us)
{
	irqstatus_t f = irq_save();
	armed_when = when_us;
	armed = 1;
	TIM5->ccr[0] = (uint32_t)when_us;
	RC_W0_CLEAR(TIM5->sr, TIM_SR_CC1IF);
	TIM5->dier |= TIM_DIER_CC1IE;
	/* The compare fires when CNT becomes equal to CCR1. If CNT had
	 * already reached when_us as CCR1 was written, the match is missed
	 * (until the next wrap), so read the time after the write and force
	 * the event if it is due. */
	if (clock_now_us() >= when_us)
		TIM5->egr = TIM_EGR_CC1G;
	irq_restore(f);
}

void timer_disarm(void)
{
	irqstatus_t f = irq_save();
	armed = 0;
	TIM5->dier &= ~TIM_DIER_CC1IE;
	RC_W0_CLEAR(TIM5->sr, TIM_SR_CC1IF);
	irq_restore(f);
}

void tim5_isr(void)
{
	uint32_t sr = TIM5->sr;
	if (sr & TIM_SR_UIF) {
		/* Clear first, then count: clock_now_us() in this ISR then
		 * sees either the pending flag or the new clock_hi. */
		RC_W0_CLEAR(TIM5->sr, TIM_SR_UIF);
		clock_hi = clock_hi + 1;
	}
	if (sr & TIM_SR_CC2IF) {
		RC_W0_CLEAR(TIM5->sr, TIM_SR_CC2IF);
		TIM5->ccr[1] += HEARTBEAT_US;
	}
	if ((sr & TIM_SR_CC1IF) && (TIM5->dier & TIM_DIER_CC1IE)) {
		RC_W0_CLEAR(TIM5->sr, TIM_SR_CC1IF);
		/* A match of the low 32 bits only: more than one wrap ahead,
		 * keep waiting for the right wrap. */
		if (armed && clock_now_us() >= armed_when) {
			armed = 0;
			TIM5->dier &= ~TIM_DIER_CC1IE;
			fw_timer_isr(); /* may call timer_arm() again */
		}
	}
}
