/* bounds.c - soft limits and the light/camera collision rule */
#include "bounds.h"

#include <math.h>

#include "config.h"   // config_axis
#include "fwconfig.h" // FW_COLLISION_MAX_ITER
#include "ogm_err.h"  // OGM_ERR_*
#include "stepper.h"  // stepper_position

#define DEG2RAD 0.017453292519943295f
/* "never closer than its start": closer by up to this much (deg) is
 * still accepted, 1 mdeg, the unit of collision_mdeg */
#define BOUNDS_ESCAPE_TOL 0.001f

static float angle_between(float tc, float ti, float pi)
{
	/* unit vectors c = (sin tc, 0, cos tc) and l = (sin ti cos pi,
	 * sin ti sin pi, cos ti); camera at phi 0. The angle is
	 * atan2(|c x l|, c . l), not acos(c . l): acosf of a dot product
	 * near 1 is off by up to 0.03 deg near 0 deg (float rounding of
	 * the dot product), enough to make a move out of the zone look like
	 * one that comes closer. atan2 is accurate to float rounding at
	 * every angle. */
	float tcr = tc * DEG2RAD, tir = ti * DEG2RAD, pir = pi * DEG2RAD;
	float sc = sinf(tcr), cc = cosf(tcr), si = sinf(tir), ci = cosf(tir);
	float lx = si * cosf(pir), ly = si * sinf(pir);
	float x = -cc * ly, y = cc * lx - sc * ci, z = sc * ly; /* c x l */
	float dot = sc * lx + cc * ci;
	return atan2f(sqrtf(x * x + y * y + z * z), dot) / DEG2RAD;
}

float bounds_light_camera_deg(int32_t cam, int32_t light_el, int32_t light_az)
{
	return angle_between(config_steps_to_deg(OGM_AXIS_CAMERA, cam),
	                     config_steps_to_deg(OGM_AXIS_LIGHT_EL, light_el),
	                     config_steps_to_deg(OGM_AXIS_LIGHT_AZ, light_az));
}

static int check_collision(uint8_t mask, const int32_t to[OGM_NAXES],
                           uint8_t *axis, int32_t *detail)
{
	float limit = (float)config_safety()->collision_mdeg / 1000.0f;
	static const uint8_t ax[3] = {OGM_AXIS_CAMERA, OGM_AXIS_LIGHT_EL,
	                              OGM_AXIS_LIGHT_AZ};
	float from[3], delta[3], most = -1.0f;
	uint8_t most_axis = OGM_AXIS_LIGHT_EL;
	for (int i = 0; i < 3; i++) {
		int32_t p = stepper_position(ax[i]);
		int32_t q = (mask & (1u << ax[i])) ? to[ax[i]] : p;
		from[i] = config_steps_to_deg(ax[i], p);
		delta[i] = config_steps_to_deg(ax[i], q) - from[i];
		float ad = fabsf(delta[i]);
		if (ad > most) {
			most = ad;
			most_axis = ax[i];
		}
	}
	/* Speed bound of the angle along s (deg per unit s): the camera
	 * direction moves at |d theta_c|, the light's at most at
	 * |d theta_i| + |sin theta_i| |d phi_i|, and |sin theta_i| on the
	 * path is at most |sin theta_i(0)| + |d theta_i| (in rad; |sin| is
	 * 1-Lipschitz). At the zenith an azimuth turn moves nothing, so it
	 * is one sample, not thousands. */
	float sin_max =
	        fabsf(sinf(from[1] * DEG2RAD)) + fabsf(delta[1]) * DEG2RAD;
	if (sin_max > 1.0f)
		sin_max = 1.0f;
	float lip =
	        fabsf(delta[0]) + fabsf(delta[1]) + fabsf(delta[2]) * sin_max;
	/* A pose already inside the zone (after homing, or a limit changed)
	 * may move, but never closer than it is: the threshold is the
	 * smaller of the limit and the start angle less BOUNDS_ESCAPE_TOL.
	 * The tolerance is far above the float error of angle_between
	 * (firmware.bounds measures < 1e-4 deg against double precision),
	 * so float noise never reads as "closer". */
	float a0 = angle_between(from[0], from[1], from[2]);
	if (a0 < limit)
		limit = a0 - BOUNDS_ESCAPE_TOL;
	/* march from s = 0 to s = 1; s = 1 is always examined */
	float s = 0.0f, minang = 360.0f;
	const float eps = 0.001f; /* 1 mdeg: grazing counts as a hit */
	for (int it = 0; it < FW_COLLISION_MAX_ITER; it++) {
		float a = angle_between(from[0] + s * delta[0],
		                        from[1] + s * delta[1],
		                        from[2] + s * delta[2]);
		if (a < minang)
			minang = a;
		if (a < limit) {
			*axis = most_axis;
			*detail = (int32_t)(a * 1000.0f);
			return OGM_ERR_COLLISION;
		}
		if (s >= 1.0f)
			return OGM_OK;
		float ds = lip > 0.0f ? (a - limit) / lip : 1.0f;
		if (ds < eps / (lip > 1.0f ? lip : 1.0f))
			ds = eps / (lip > 1.0f ? lip : 1.0f);
		s = s + ds > 1.0f ? 1.0f : s + ds;
	}
	/* too many samples: too close for comfort all along, refuse */
	*axis = most_axis;
	*detail = (int32_t)(minang * 1000.0f);
	return OGM_ERR_COLLISION;
}

int bounds_check_move(uint8_t mask, const int32_t target[OGM_NAXES],
                      uint8_t *axis, int32_t *detail)
{
	*axis = 0xff;
	*detail = 0;
	for (uint8_t a = 0; a < OGM_NAXES; a++) {
		if (!(mask & (1u << a)))
			continue;
		const struct ogm_msg_config_axis *c = config_axis(a);
		if (!(c->flags & OGM_AXIS_F_ENABLED)) {
			*axis = a;
			return OGM_ERR_AXIS;
		}
		if (c->flags & OGM_AXIS_F_CONTINUOUS)
			continue;
		if (target[a] < c->min_pos || target[a] > c->max_pos) {
			*axis = a;
			*detail = target[a] < c->min_pos ? c->min_pos
			                                 : c->max_pos;
			return OGM_ERR_SOFT_LIMIT;
		}
	}
	if (!config_safety()->collision_mdeg)
		return OGM_OK;
	if (!(mask & ((1u << OGM_AXIS_CAMERA) | (1u << OGM_AXIS_LIGHT_EL) |
	              (1u << OGM_AXIS_LIGHT_AZ))))
		return OGM_OK; /* stage/polarizer only: the arms stay put */
	return check_collision(mask, target, axis, detail);
}
