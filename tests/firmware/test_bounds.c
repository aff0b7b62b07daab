/* test_bounds.c - the collision march of bounds.c against brute force: for
 * random light/camera moves, the march refuses every path whose densely
 * sampled (double precision) minimum angle breaks the limit, and accepts
 * every path that clears it by a margin */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "bounds.h"
#include "check.h"
#include "config.h"
#include "ogm_err.h"
#include "sim_port.h"
#include "stepper.h"

#define SPR 36000 /* 100 steps per degree */

static double angle(double tc, double ti, double pi)
{
	const double r = M_PI / 180.0;
	double d = sin(tc * r) * sin(ti * r) * cos(pi * r) +
	           cos(tc * r) * cos(ti * r);
	return acos(fmax(-1.0, fmin(1.0, d))) / r;
}

int main(void)
{
	sim_init();
	for (uint8_t a = 0; a < OGM_NAXES; a++) {
		struct ogm_msg_config_axis c;
		memset(&c, 0, sizeof(c));
		c.axis = a;
		c.flags = OGM_AXIS_F_ENABLED;
		c.steps_per_rev = SPR;
		c.min_pos = -SPR;
		c.max_pos = SPR;
		c.max_speed = 1000;
		c.max_accel = 1000;
		int32_t detail;
		int changed;
		CHECK_EQ(config_set_axis(&c, &detail, &changed), OGM_OK);
	}
	struct ogm_msg_config_safety s = {5000, 0, 0, 1000};
	int32_t detail;
	CHECK_EQ(config_set_safety(&s, &detail), OGM_OK);

	unsigned long long seed = 7;
	int refused = 0, accepted = 0, skipped = 0;
	for (int trial = 0; trial < 600; trial++) {
		int32_t from[3], to[3];
		for (int i = 0; i < 3; i++) {
			int32_t span = i == 2 ? 36000 : 9000; /* az +-180 */
			from[i] = (int32_t)(check_rand(&seed) % (2 * span)) -
			          (i == 2 ? span : 0);
			to[i] = (int32_t)(check_rand(&seed) % (2 * span)) -
			        (i == 2 ? span : 0);
			if (i < 2) {
				from[i] /= 2;
				to[i] /= 2; /* elevations 0..90 deg */
			}
		}
		double a0 = angle(from[0] / 100.0, from[1] / 100.0,
		                  from[2] / 100.0);
		if (a0 < 5.0) {
			skipped++; /* starts inside: the escape rule applies */
			continue;
		}
		double minang = 360.0;
		for (int k = 0; k <= 20000; k++) {
			double t = k / 20000.0;
			double v[3];
			for (int i = 0; i < 3; i++)
				v[i] = (from[i] + t * (to[i] - from[i])) /
				       100.0;
			minang = fmin(minang, angle(v[0], v[1], v[2]));
		}
		stepper_set_position(OGM_AXIS_CAMERA, from[0]);
		stepper_set_position(OGM_AXIS_LIGHT_EL, from[1]);
		stepper_set_position(OGM_AXIS_LIGHT_AZ, from[2]);
		int32_t target[OGM_NAXES] = {to[0], 0, to[1], to[2], 0};
		uint8_t axis;
		int err = bounds_check_move(0x0d, target, &axis, &detail);
		if (minang < 4.99) {
			CHECK_EQ(err, OGM_ERR_COLLISION);
			refused++;
		} else if (minang > 5.01) {
			if (err != OGM_OK)
				fprintf(stderr, "refused a path at %.3f deg\n",
				        minang);
			CHECK_EQ(err, OGM_OK);
			accepted++;
		}
	}
	printf("collision march vs brute force: %d refused, %d accepted, %d "
	       "started inside\n",
	       refused, accepted, skipped);
	CHECK(refused > 30);
	CHECK(accepted > 300);
	return check_report();
}
