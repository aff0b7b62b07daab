/* motion.c - the active move: plan, start, stop along the path, done */
#include "motion.h"

#include <string.h>

#include "board/clock.h" // clock_now_us
#include "board/irq.h"   // irq_save
#include "fwconfig.h"    // FW_MAX_MOVE_STEPS
#include "ogm_err.h"     // OGM_ERR_RANGE
#include "profile.h"     // profile_plan
#include "stepper.h"     // stepper_start

static struct profile plan;
static uint8_t active_mask; /* axes of the current/last move */
static uint8_t running;
static uint8_t done;
static uint64_t last_step_us;

void motion_init(void)
{
	memset(&plan, 0, sizeof(plan));
	active_mask = 0;
	running = 0;
	done = 0;
	last_step_us = 0;
}

int motion_start(uint8_t mask, const int32_t target[OGM_NAXES],
                 const uint32_t vmax[OGM_NAXES], const uint32_t amax[OGM_NAXES],
                 uint8_t switch_mask)
{
	if (running)
		return OGM_ERR_BUSY;
	uint32_t n[OGM_NAXES];
	int8_t dir[OGM_NAXES];
	for (uint8_t i = 0; i < OGM_NAXES; i++) {
		int64_t d = (mask & (1u << i))
		                    ? (int64_t)target[i] - stepper_position(i)
		                    : 0;
		dir[i] = d < 0 ? -1 : 1;
		uint64_t ad = (uint64_t)(d < 0 ? -d : d);
		if (ad > FW_MAX_MOVE_STEPS)
			return OGM_ERR_RANGE;
		n[i] = (uint32_t)ad;
	}
	struct profile np;
	int err = profile_plan(&np, n, vmax, amax);
	if (err)
		return err;
	np.start_us = clock_now_us() + FW_MOVE_LEAD_US;
	irqstatus_t f = irq_save();
	plan = np;
	active_mask = mask;
	done = 0;
	running = 0;
	for (uint8_t i = 0; i < OGM_NAXES; i++) {
		if (!n[i])
			continue;
		running = 1;
		stepper_start(i, &plan, dir[i], (switch_mask >> i) & 1,
		              (uint32_t)(1000000u / vmax[i]));
	}
	if (!running) {
		done = 1; /* nothing to do: finished at once */
		last_step_us = clock_now_us();
	}
	irq_restore(f);
	return OGM_OK;
}

void motion_stop(void)
{
	irqstatus_t f = irq_save();
	if (running) {
		uint64_t now = clock_now_us();
		uint32_t ts = now > plan.start_us
		                      ? (uint32_t)(now - plan.start_us)
		                      : 0;
		profile_stop(&plan, ts);
		for (uint8_t i = 0; i < OGM_NAXES; i++)
			if (plan.n[i])
				stepper_replan(i);
	}
	irq_restore(f);
}

int motion_active(void)
{
	irqstatus_t f = irq_save();
	if (running && !stepper_active_mask()) {
		running = 0;
		done = 1;
		last_step_us = stepper_last_step_us();
	}
	int r = running;
	irq_restore(f);
	return r;
}

int motion_take_done(void)
{
	motion_active(); /* notices the end */
	irqstatus_t f = irq_save();
	int r = done;
	done = 0;
	irq_restore(f);
	return r;
}

uint8_t motion_mask(void)
{
	return active_mask;
}

uint64_t motion_last_step_us(void)
{
	return last_step_us;
}
