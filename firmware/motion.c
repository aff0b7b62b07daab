/* motion.c - profile planning, step times, the active move */
#include "motion.h"

#include <math.h>
#include <string.h>

#include "board/clock.h" // clock_now_us
#include "board/irq.h"   // irq_save
#include "fwconfig.h"    // FW_MAX_MOVE_STEPS
#include "ogm_err.h"     // OGM_ERR_RANGE
#include "stepper.h"     // stepper_start

int motion_plan(struct motion_plan *p, const uint32_t n[OGM_NAXES],
                const uint32_t vmax[OGM_NAXES], const uint32_t amax[OGM_NAXES])
{
	memset(p, 0, sizeof(*p));
	/* Planned once per move, so double (software on the M4F) is
	 * affordable: in float a 100 s cruise would be off by 8 us. */
	double vs = 0.0, as = 0.0; /* limits of ds/dt, 1/s and 1/s^2 */
	int any = 0;
	for (uint8_t i = 0; i < OGM_NAXES; i++) {
		if (!n[i])
			continue;
		if (n[i] > FW_MAX_MOVE_STEPS)
			return OGM_ERR_RANGE;
		if (!vmax[i] || !amax[i])
			return OGM_ERR_INVAL;
		double v = (double)vmax[i] / n[i];
		double a = (double)amax[i] / n[i];
		if (!any || v < vs)
			vs = v;
		if (!any || a < as)
			as = a;
		any = 1;
	}
	if (!any)
		return OGM_OK;
	double ta = vs / as, tc;
	if (vs * ta >= 1.0) { /* never reaches vs: triangle */
		ta = sqrt(1.0 / as);
		tc = 0.0;
	} else {
		tc = 1.0 / vs - ta;
	}
	double ta_us = ceil(ta * 1e6), tc_us = ceil(tc * 1e6);
	if (ta_us < 1.0)
		ta_us = 1.0;
	if (2.0 * ta_us + tc_us > (double)FW_MAX_MOVE_US)
		return OGM_ERR_RANGE;
	p->ta0 = (uint32_t)ta_us;
	p->tc0 = (uint32_t)tc_us;
	p->t1 = p->ta0;
	p->t2 = p->ta0 + p->tc0;
	p->t3 = p->t2 + p->ta0;
	for (uint8_t i = 0; i < OGM_NAXES; i++) {
		p->n[i] = p->count[i] = n[i];
		if (!n[i])
			continue;
		double tot = (double)p->ta0 + p->tc0;
		p->c[i] = (float)(2.0 * p->ta0 * tot / n[i]);
		p->x1[i] = (float)(0.5 * n[i] * p->ta0 / tot);
		p->x2[i] = (float)n[i] - p->x1[i];
		p->xend[i] = (float)n[i];
	}
	return OGM_OK;
}

static uint32_t round_us(float t)
{
	return t <= 0.0f ? 0u : (uint32_t)(t + 0.5f);
}

uint32_t motion_step_time(const struct motion_plan *p, uint8_t axis, uint32_t k)
{
	float fk = (float)k;
	if (fk <= p->x1[axis])
		return round_us(sqrtf(fk * p->c[axis]));
	if (fk <= p->x2[axis]) {
		/* cruise: t = ta/2 + k (ta + tc) / n, exact */
		uint64_t n = p->n[axis];
		uint64_t num = n * p->ta0 + 2ull * k * (p->ta0 + p->tc0);
		return (uint32_t)((num + n) / (2 * n));
	}
	float left = p->xend[axis] - fk;
	uint32_t back = left > 0.0f ? round_us(sqrtf(left * p->c[axis])) : 0;
	return back < p->t3 ? p->t3 - back : 0;
}

void motion_plan_stop(struct motion_plan *p, uint32_t ts)
{
	if (ts >= p->t2)
		return;
	if (ts < p->t1) {
		/* still accelerating: mirror the accel phase done so far */
		p->t1 = p->t2 = ts;
		p->t3 = 2 * ts;
		for (uint8_t i = 0; i < OGM_NAXES; i++) {
			if (!p->n[i])
				continue;
			float x = (float)ts * (float)ts / p->c[i];
			p->x1[i] = p->x2[i] = x;
			p->xend[i] = 2.0f * x;
		}
	} else {
		/* cruising: cut the cruise short, keep the planned decel */
		p->t2 = ts;
		p->t3 = ts + p->ta0;
		float tot = (float)p->ta0 + (float)p->tc0;
		for (uint8_t i = 0; i < OGM_NAXES; i++) {
			if (!p->n[i])
				continue;
			p->x2[i] = p->x1[i] +
			           (float)p->n[i] * (float)(ts - p->t1) / tot;
			p->xend[i] = p->x2[i] + p->x1[i];
		}
	}
	for (uint8_t i = 0; i < OGM_NAXES; i++) {
		if (!p->n[i])
			continue;
		/* 1e-3: a float just below an integer still counts it */
		uint32_t c = (uint32_t)(p->xend[i] + 1e-3f);
		if (c < p->count[i])
			p->count[i] = c;
	}
}

static struct motion_plan plan;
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
	struct motion_plan np;
	int err = motion_plan(&np, n, vmax, amax);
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
		motion_plan_stop(&plan, ts);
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
