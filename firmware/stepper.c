/* stepper.c - step pulses from the timer interrupt */
#include "stepper.h"

#include <string.h>

#include "board/gpio.h" // gpio_write
#include "board/irq.h"  // irq_save
#include "fwconfig.h"   // FW_STEP_PULSE_US
#include "ogm_msg.h"    // OGM_NAXES
#include "profile.h"    // profile_step_time
#include "sched.h"      // sched_add
#include "shutdown.h"   // shutdown_register

struct stepper {
	struct sched_timer timer; /* first member: container from timer */
	const struct profile *plan;
	int32_t pos;      /* steps issued, signed */
	uint32_t k;       /* steps issued in this move */
	uint64_t last_us; /* time of this axis's last step */
	uint32_t min_iv;  /* us between steps, at least */
	uint8_t axis;
	int8_t dir;          /* +1 / -1 */
	uint8_t active;      /* issuing steps */
	uint8_t high;        /* STEP is high, next event lowers it */
	uint8_t stop_switch; /* stop on the home switch */
	uint8_t hit;         /* stopped on the switch */
};

static struct stepper steppers[OGM_NAXES];
static uint64_t last_step_us;

/* Next step time of s, or 0 when its move is complete. */
static uint64_t next_step(struct stepper *s)
{
	const struct profile *p = s->plan;
	if (s->k >= p->count[s->axis])
		return 0;
	uint64_t t = p->start_us + profile_step_time(p, s->axis, s->k + 1);
	if (s->k && t < s->last_us + s->min_iv)
		t = s->last_us + s->min_iv;
	if (t <= s->last_us + FW_STEP_PULSE_US)
		t = s->last_us + FW_STEP_PULSE_US + 1;
	return t;
}

static uint8_t step_event(struct sched_timer *t)
{
	struct stepper *s = (struct stepper *)t;
	if (s->high) {
		gpio_write(BOARD_PIN_STEP(s->axis), 0);
		s->high = 0;
		uint64_t when = next_step(s);
		if (!when) {
			s->active = 0;
			return SCHED_DONE;
		}
		t->when = when;
		return SCHED_RESCHEDULE;
	}
	gpio_write(BOARD_PIN_STEP(s->axis), 1);
	s->high = 1;
	s->k++;
	s->pos += s->dir;
	s->last_us = t->when;
	if (t->when > last_step_us)
		last_step_us = t->when;
	if (s->stop_switch && gpio_read(BOARD_PIN_HOME(s->axis))) {
		s->hit = 1;
		s->stop_switch = 0;
		s->k = s->plan->count[s->axis]; /* no further step */
	}
	t->when += FW_STEP_PULSE_US;
	return SCHED_RESCHEDULE;
}

static void stepper_shutdown(void)
{
	/* sched_clear(), the first handler, already dropped the timers:
	 * drive the pins safe */
	for (uint8_t a = 0; a < OGM_NAXES; a++) {
		steppers[a].active = 0;
		steppers[a].high = 0;
		gpio_write(BOARD_PIN_STEP(a), 0);
	}
	gpio_write(BOARD_PIN_ENABLE, 0);
}

void stepper_init(void)
{
	memset(steppers, 0, sizeof(steppers));
	for (uint8_t a = 0; a < OGM_NAXES; a++) {
		steppers[a].axis = a;
		steppers[a].dir = 1;
		steppers[a].timer.func = step_event;
		gpio_write(BOARD_PIN_STEP(a), 0);
	}
	last_step_us = 0;
	gpio_write(BOARD_PIN_ENABLE, 0);
	shutdown_register(stepper_shutdown);
}

int32_t stepper_position(uint8_t axis)
{
	irqstatus_t f = irq_save();
	int32_t p = steppers[axis].pos;
	irq_restore(f);
	return p;
}

void stepper_set_position(uint8_t axis, int32_t pos)
{
	irqstatus_t f = irq_save();
	steppers[axis].pos = pos;
	irq_restore(f);
}

void stepper_start(uint8_t axis, const struct profile *plan, int dir,
                   int stop_on_switch, uint32_t min_iv_us)
{
	struct stepper *s = &steppers[axis];
	sched_del(&s->timer);
	s->plan = plan;
	s->k = 0;
	s->dir = dir < 0 ? -1 : 1;
	s->high = 0;
	s->hit = 0;
	s->stop_switch = stop_on_switch ? 1 : 0;
	s->min_iv = min_iv_us;
	/* dir settles long before the first step: start_us is at least
	 * FW_MOVE_LEAD_US (> FW_DIR_SETUP_US) ahead */
	gpio_write(BOARD_PIN_DIR(axis), s->dir > 0);
	gpio_write(BOARD_PIN_ENABLE, 1);
	s->last_us = 0;
	uint64_t when = next_step(s);
	if (!when) {
		s->active = 0;
		return;
	}
	s->active = 1;
	s->timer.when = when;
	sched_add(&s->timer);
}

void stepper_replan(uint8_t axis)
{
	struct stepper *s = &steppers[axis];
	if (!s->active || s->high)
		return; /* the pulse's end computes the next step itself */
	uint64_t when = next_step(s);
	if (!when) {
		sched_del(&s->timer);
		s->active = 0;
		return;
	}
	sched_mod(&s->timer, when);
}

uint8_t stepper_active_mask(void)
{
	irqstatus_t f = irq_save();
	uint8_t m = 0;
	for (uint8_t a = 0; a < OGM_NAXES; a++)
		if (steppers[a].active)
			m |= (uint8_t)(1u << a);
	irq_restore(f);
	return m;
}

int stepper_hit_switch(uint8_t axis)
{
	return steppers[axis].hit;
}

uint64_t stepper_last_step_us(void)
{
	irqstatus_t f = irq_save();
	uint64_t t = last_step_us;
	irq_restore(f);
	return t;
}

void stepper_enable(int on)
{
	gpio_write(BOARD_PIN_ENABLE, on ? 1 : 0);
}
