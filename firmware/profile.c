/* profile.c - trapezoid planning, step times, stopping along the path */
#include "profile.h"

#include <math.h>
#include <string.h>

#include "fwconfig.h" // FW_MAX_MOVE_STEPS
#include "ogm_err.h"  // OGM_ERR_RANGE

int profile_plan(struct profile *p, const uint32_t n[OGM_NAXES],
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

uint32_t profile_step_time(const struct profile *p, uint8_t axis, uint32_t k)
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

void profile_stop(struct profile *p, uint32_t ts)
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
