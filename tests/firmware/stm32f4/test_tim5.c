/* test_tim5.c - the STM32F4 port's clock and step timer (tim5.c) against
 * the register model: the 64-bit extension of the 32-bit counter across
 * wraps (including a wrap whose interrupt has not run yet), timer_arm()'s
 * compare programming, the forced event for a time already past, a match
 * of the low 32 bits one wrap early, disarming, and the watchdog heartbeat
 * on compare 2. The test sets TIM5's counter and flags as the hardware
 * would and calls the interrupt handler itself.
 */
#include <stdint.h>

#include "board/clock.h"
#include "board/irq.h"
#include "board/timer.h"
#include "check.h"
#include "fw.h"
#include "internal.h"
#include "regmodel.h"
#include "stm32f4.h"

/* What tim5.c calls outside itself. */
static int irq_depth;
irqstatus_t irq_save(void)
{
	return (irqstatus_t)irq_depth++;
}

void irq_restore(irqstatus_t flag)
{
	irq_depth = (int)flag;
}

static unsigned nvic_irq;
void nvic_enable(unsigned irq, uint8_t prio)
{
	nvic_irq = irq;
	(void)prio;
}

static int fired;
static uint64_t fired_at, rearm_to;
void fw_timer_isr(void)
{
	fired++;
	fired_at = clock_now_us();
	if (rearm_to)
		timer_arm(rearm_to);
}

/* The hardware's side: counter value and pending flags, then the ISR. */
static void hw(uint32_t cnt, uint32_t sr)
{
	TIM5->cnt = cnt;
	TIM5->sr |= sr;
}

static void test_init(void)
{
	model_reset();
	tim5_init();
	CHECK_EQ(TIM5->psc, 96 - 1); /* 96 MHz APB1 timer clock -> 1 MHz */
	CHECK_EQ(TIM5->arr, 0xffffffffu);
	CHECK_EQ(TIM5->cr1, TIM_CR1_URS | TIM_CR1_CEN);
	CHECK_EQ(TIM5->dier, TIM_DIER_UIE | TIM_DIER_CC2IE);
	CHECK_EQ(TIM5->ccr[1], 10000);
	CHECK(RCC->apb1enr & RCC_APB1ENR_TIM5EN);
	CHECK(DBGMCU->apb1_fz & DBGMCU_APB1_FZ_TIM5);
	CHECK_EQ(nvic_irq, IRQ_TIM5);
	CHECK_EQ(irq_depth, 0);
}

static void test_clock(void)
{
	model_reset();
	tim5_init();
	hw(1234, 0);
	CHECK_EQ(clock_now_us(), 1234);
	/* A wrap whose interrupt is still pending counts already... */
	hw(7, TIM_SR_UIF);
	CHECK_EQ(clock_now_us(), (1ull << 32) + 7);
	/* ...and once the ISR has run, exactly once. */
	tim5_isr();
	CHECK_EQ(TIM5->sr & TIM_SR_UIF, 0);
	CHECK_EQ(clock_now_us(), (1ull << 32) + 7);
	hw(0xfffffff0u, 0);
	CHECK_EQ(clock_now_us(), (1ull << 32) + 0xfffffff0u);
	hw(3, TIM_SR_UIF);
	tim5_isr();
	CHECK_EQ(clock_now_us(), (2ull << 32) + 3);
	CHECK_EQ(irq_depth, 0);
}

static void test_arm(void)
{
	model_reset();
	tim5_init();
	fired = 0;
	rearm_to = 0;
	hw(1000, 0);

	timer_arm(1500);
	CHECK_EQ(TIM5->ccr[0], 1500);
	CHECK(TIM5->dier & TIM_DIER_CC1IE);
	CHECK_EQ(TIM5->egr & TIM_EGR_CC1G, 0); /* in the future: no force */
	hw(1499, TIM_SR_CC2IF);                /* only the heartbeat */
	tim5_isr();
	CHECK_EQ(fired, 0);
	CHECK_EQ(TIM5->ccr[1], 20000); /* heartbeat moved on by 10 ms */
	hw(1500, TIM_SR_CC1IF);
	tim5_isr();
	CHECK_EQ(fired, 1);
	CHECK_EQ(fired_at, 1500);
	CHECK_EQ(TIM5->dier & TIM_DIER_CC1IE, 0); /* one-shot */
	hw(1600, TIM_SR_CC1IF); /* a stale flag after firing: ignored */
	tim5_isr();
	CHECK_EQ(fired, 1);

	/* Already past when armed: the compare event is forced. */
	TIM5->egr = 0;
	hw(2000, 0);
	timer_arm(1990);
	CHECK(TIM5->egr & TIM_EGR_CC1G);
	hw(2001, TIM_SR_CC1IF); /* what CC1G does */
	tim5_isr();
	CHECK_EQ(fired, 2);

	/* Exactly now counts as past too (the match may be missed). */
	TIM5->egr = 0;
	timer_arm(2001);
	CHECK(TIM5->egr & TIM_EGR_CC1G);
	timer_disarm();
	CHECK_EQ(TIM5->dier & TIM_DIER_CC1IE, 0);
	hw(2002, TIM_SR_CC1IF);
	tim5_isr();
	CHECK_EQ(fired, 2);

	/* More than a wrap ahead: the low 32 bits match early and must
	 * wait for the right wrap. */
	TIM5->egr = 0;
	uint64_t when = (1ull << 32) + 500;
	timer_arm(when);
	CHECK_EQ(TIM5->ccr[0], 500);
	CHECK_EQ(TIM5->egr & TIM_EGR_CC1G, 0);
	hw(500, TIM_SR_CC1IF); /* 2^32 us too early */
	tim5_isr();
	CHECK_EQ(fired, 2);
	CHECK(TIM5->dier & TIM_DIER_CC1IE); /* still armed */
	hw(0, TIM_SR_UIF);
	tim5_isr();
	hw(500, TIM_SR_CC1IF);
	rearm_to = when + 20; /* re-arming from inside fw_timer_isr */
	tim5_isr();
	CHECK_EQ(fired, 3);
	CHECK_EQ(fired_at, when);
	CHECK_EQ(TIM5->ccr[0], 520);
	CHECK(TIM5->dier & TIM_DIER_CC1IE);
	rearm_to = 0;
	hw(520, TIM_SR_CC1IF);
	tim5_isr();
	CHECK_EQ(fired, 4);
	CHECK_EQ(fired_at, when + 20);
	CHECK_EQ(irq_depth, 0);
}

int main(void)
{
	test_init();
	test_clock();
	test_arm();
	return check_report();
}
