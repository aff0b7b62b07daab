/* sched.c - software timers, sorted list on one hardware compare */
#include "sched.h"

#include "board/clock.h" // clock_now_us
#include "board/irq.h"   // irq_save
#include "board/timer.h" // timer_arm
#include "fwconfig.h"    // FW_SCHED_MAX_LATE_US
#include "ogm_msg.h"     // OGM_FAULT_TIMER_PAST
#include "shutdown.h"    // shutdown_enter

static struct sched_timer *head;
static uint8_t cleared; /* sched_clear() ran during the current dispatch */
static uint8_t in_dispatch;

void sched_init(void)
{
	head = 0;
	cleared = 0;
	in_dispatch = 0;
	timer_disarm();
	/* Registered first (fw_init runs sched_init before the other
	 * modules that register): every timer goes, the dead-man's
	 * included, before the other handlers drive their outputs safe.
	 * Nothing is left to time. */
	shutdown_register(sched_clear);
}

/* Insert sorted; equal times keep insertion order. IRQs disabled. */
static void insert(struct sched_timer *t)
{
	struct sched_timer **pp = &head;
	while (*pp && (*pp)->when <= t->when)
		pp = &(*pp)->next;
	t->next = *pp;
	*pp = t;
	t->queued = 1;
}

static void unlink_timer(struct sched_timer *t)
{
	struct sched_timer **pp = &head;
	while (*pp && *pp != t)
		pp = &(*pp)->next;
	if (*pp)
		*pp = t->next;
	t->next = 0;
	t->queued = 0;
}

static void rearm(void)
{
	if (in_dispatch)
		return; /* dispatch re-arms when it is done */
	if (head)
		timer_arm(head->when);
	else
		timer_disarm();
}

void sched_add(struct sched_timer *t)
{
	irqstatus_t f = irq_save();
	if (t->queued)
		unlink_timer(t);
	uint64_t now = clock_now_us();
	if (t->when + FW_SCHED_MAX_LATE_US < now) {
		irq_restore(f);
		shutdown_enter(OGM_FAULT_TIMER_PAST, 0xff,
		               "timer added in the past");
		return;
	}
	insert(t);
	rearm();
	irq_restore(f);
}

void sched_del(struct sched_timer *t)
{
	irqstatus_t f = irq_save();
	if (t->queued) {
		unlink_timer(t);
		rearm();
	}
	irq_restore(f);
}

void sched_mod(struct sched_timer *t, uint64_t when)
{
	irqstatus_t f = irq_save();
	if (t->queued)
		unlink_timer(t);
	t->when = when;
	irq_restore(f);
	sched_add(t);
}

void sched_clear(void)
{
	irqstatus_t f = irq_save();
	while (head)
		unlink_timer(head);
	cleared = 1;
	rearm();
	irq_restore(f);
}

uint64_t sched_next(void)
{
	irqstatus_t f = irq_save();
	uint64_t w = head ? head->when : UINT64_MAX;
	irq_restore(f);
	return w;
}

void sched_dispatch(void)
{
	irqstatus_t f = irq_save();
	in_dispatch = 1;
	cleared = 0;
	for (;;) {
		uint64_t now = clock_now_us();
		struct sched_timer *t = head;
		if (!t || t->when > now)
			break;
		unlink_timer(t);
		if (now - t->when > FW_SCHED_MAX_LATE_US) {
			in_dispatch = 0;
			irq_restore(f);
			shutdown_enter(OGM_FAULT_TIMER_PAST, 0xff,
			               "timer ran late");
			return;
		}
		uint64_t was = t->when;
		uint8_t r = t->func(t);
		if (cleared) {
			cleared = 0; /* shutdown inside func: drop it too */
			continue;
		}
		if (r == SCHED_RESCHEDULE) {
			if (t->when <= was) {
				/* a timer that does not advance would spin */
				in_dispatch = 0;
				irq_restore(f);
				shutdown_enter(OGM_FAULT_TIMER_PAST, 0xff,
				               "timer rescheduled to the past");
				return;
			}
			insert(t);
		}
	}
	in_dispatch = 0;
	rearm();
	irq_restore(f);
}
