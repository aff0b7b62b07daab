/* test_bounds.c - the collision march of bounds.c against brute force: for
 * random light/camera moves, the march refuses every path whose densely
 * sampled (double precision) minimum angle breaks the limit, and accepts
 * every path that clears it by a margin. Also: the float angle against
 * double precision, near 0 deg too, and the escape rule from poses where
 * light and camera point the same way (both arms at the zenith). */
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

/* Check a move of the light/camera axes from (cam, el, az) steps. */
static int move(int32_t cam, int32_t el, int32_t az, uint8_t mask, int32_t tcam,
                int32_t tel, int32_t taz, int32_t *detail)
{
	stepper_set_position(OGM_AXIS_CAMERA, cam);
	stepper_set_position(OGM_AXIS_LIGHT_EL, el);
	stepper_set_position(OGM_AXIS_LIGHT_AZ, az);
	int32_t target[OGM_NAXES] = {tcam, 0, tel, taz, 0};
	uint8_t axis;
	return bounds_check_move(mask, target, &axis, detail);
}

/* The float angle of bounds.c against double precision, also for
 * directions a few steps apart: its error must stay far below the 1 mdeg
 * tolerance of the escape rule. */
static void test_accuracy(void)
{
	unsigned long long seed = 11;
	double worst = 0.0;
	for (int k = 0; k < 20000; k++) {
		int32_t c = (int32_t)(check_rand(&seed) % 18000) - 9000;
		int32_t e = (int32_t)(check_rand(&seed) % 18000) - 9000;
		int32_t z = (int32_t)(check_rand(&seed) % 72000) - 36000;
		if (k & 1) { /* near-coincident: a few steps apart */
			e = c + (int32_t)(check_rand(&seed) % 21) - 10;
			z = (int32_t)(check_rand(&seed) % 21) - 10;
		}
		double want = angle(c / 100.0, e / 100.0, z / 100.0);
		double got = bounds_light_camera_deg(c, e, z);
		worst = fmax(worst, fabs(got - want));
	}
	printf("float angle vs double: max error %.2e deg\n", worst);
	CHECK(worst < 1e-4);
}

/* Both arms at the zenith, or pointing the same way elsewhere: angle 0,
 * inside the 5 deg zone. Every way out is accepted; deeper in is not. */
static void test_escape(void)
{
	int32_t d;
	CHECK_EQ(move(0, 0, 0, 0x04, 0, 3000, 0, &d), OGM_OK); /* light 30 */
	CHECK_EQ(move(0, 0, 0, 0x01, 3000, 0, 0, &d), OGM_OK); /* camera */
	CHECK_EQ(move(0, 0, 0, 0x0c, 0, 3000, 9000, &d), OGM_OK);
	/* an azimuth turn at the zenith moves nothing: not closer */
	CHECK_EQ(move(0, 0, 0, 0x08, 0, 0, 18000, &d), OGM_OK);
	/* the same way at other elevations up to 9 deg: each arm out */
	int bad = 0;
	for (int32_t e = 1; e <= 900; e += 7) {
		bad += move(e, e, 0, 0x04, e, 3000, 0, &d) != OGM_OK;
		bad += move(e, e, 0, 0x01, 3000, e, 0, &d) != OGM_OK;
		bad += move(e, e, 0, 0x04, e, e + 1, 0, &d) != OGM_OK;
		bad += move(e, e, 0, 0x0c, e, 3000, -9000, &d) != OGM_OK;
	}
	CHECK_EQ(bad, 0);
	/* the same way at 0.5 deg (the fwtest homed elevation) */
	CHECK_EQ(move(50, 50, 0, 0x04, 50, 3000, 0, &d), OGM_OK);
	CHECK_EQ(move(50, 50, 0, 0x01, 3000, 50, 0, &d), OGM_OK);
	CHECK_EQ(move(50, 50, 0, 0x08, 50, 50, 9000, &d), OGM_OK);
	CHECK_EQ(move(50, 50, 0, 0x04, 50, 51, 0, &d), OGM_OK); /* 1 step */
	/* from 1 deg apart: closer (0.5 deg) refused just under 1 deg,
	 * across the camera refused, farther accepted */
	CHECK_EQ(move(0, 100, 0, 0x04, 0, 50, 0, &d), OGM_ERR_COLLISION);
	CHECK(d >= 997 && d <= 999);
	CHECK_EQ(move(0, 100, 0, 0x04, 0, -100, 0, &d), OGM_ERR_COLLISION);
	CHECK(d >= 997 && d <= 999);
	CHECK_EQ(move(0, 100, 0, 0x04, 0, 101, 0, &d), OGM_OK);
	/* through the camera from the zenith pose: light at 0.5 deg, az 180,
	 * the camera swings from 0.5 deg at az 0 over to 1 deg: passes 0 */
	CHECK_EQ(move(50, 50, 18000, 0x01, -100, 50, 18000, &d),
	         OGM_ERR_COLLISION);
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
	test_accuracy();
	test_escape();
	return check_report();
}
