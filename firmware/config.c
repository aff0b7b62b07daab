/* config.c - axis and safety configuration, validated */
#include "config.h"

#include <string.h>

#include "fwconfig.h" // FW_DEFAULT_*
#include "ogm_err.h"  // OGM_ERR_RANGE

static struct ogm_msg_config_axis axes[OGM_NAXES];
static struct ogm_msg_config_safety safety;

void config_init(void)
{
	memset(axes, 0, sizeof(axes));
	for (uint8_t a = 0; a < OGM_NAXES; a++)
		axes[a].axis = a;
	safety.collision_mdeg = FW_DEFAULT_COLLISION_MDEG;
	safety.deadman_ms = FW_DEFAULT_DEADMAN_MS;
	safety.settle_us = FW_DEFAULT_SETTLE_US;
	safety.shutter_timeout_ms = FW_DEFAULT_SHUTTER_TIMEOUT_MS;
}

const struct ogm_msg_config_axis *config_axis(uint8_t axis)
{
	return &axes[axis < OGM_NAXES ? axis : 0];
}

static int bad(int err, int32_t value, int32_t *detail)
{
	*detail = value;
	return err;
}

int config_set_axis(const struct ogm_msg_config_axis *c, int32_t *detail,
                    int *changed)
{
	*detail = 0;
	*changed = 0;
	if (c->axis >= OGM_NAXES)
		return bad(OGM_ERR_AXIS, c->axis, detail);
	if (c->flags & ~(OGM_AXIS_F_ENABLED | OGM_AXIS_F_CONTINUOUS))
		return bad(OGM_ERR_INVAL, c->flags, detail);
	if (c->flags & OGM_AXIS_F_ENABLED) {
		if (c->steps_per_rev == 0 ||
		    c->steps_per_rev > FW_MAX_MOVE_STEPS)
			return bad(OGM_ERR_RANGE, (int32_t)c->steps_per_rev,
			           detail);
		if (!(c->flags & OGM_AXIS_F_CONTINUOUS) &&
		    c->min_pos >= c->max_pos)
			return bad(OGM_ERR_RANGE, c->min_pos, detail);
		if (c->max_speed == 0 || c->max_speed > FW_MAX_STEP_RATE)
			return bad(OGM_ERR_RANGE, (int32_t)c->max_speed,
			           detail);
		if (c->max_accel == 0 || c->max_accel > 100u * 1000 * 1000)
			return bad(OGM_ERR_RANGE, (int32_t)c->max_accel,
			           detail);
		if (c->home_dir < -1 || c->home_dir > 1)
			return bad(OGM_ERR_RANGE, c->home_dir, detail);
		if (c->home_dir) {
			if (c->home_fast == 0 || c->home_fast > c->max_speed)
				return bad(OGM_ERR_RANGE, (int32_t)c->home_fast,
				           detail);
			if (c->home_slow == 0 || c->home_slow > c->home_fast)
				return bad(OGM_ERR_RANGE, (int32_t)c->home_slow,
				           detail);
			if (c->home_travel == 0 ||
			    c->home_travel > FW_MAX_MOVE_STEPS)
				return bad(OGM_ERR_RANGE,
				           (int32_t)c->home_travel, detail);
			if (c->home_backoff == 0 ||
			    c->home_backoff > c->home_travel)
				return bad(OGM_ERR_RANGE,
				           (int32_t)c->home_backoff, detail);
		}
	}
	struct ogm_msg_config_axis n = *c;
	*changed = memcmp(&n, &axes[c->axis], sizeof(n)) != 0;
	axes[c->axis] = n;
	return OGM_OK;
}

const struct ogm_msg_config_safety *config_safety(void)
{
	return &safety;
}

int config_set_safety(const struct ogm_msg_config_safety *s, int32_t *detail)
{
	*detail = 0;
	if (s->collision_mdeg > 180000)
		return bad(OGM_ERR_RANGE, (int32_t)s->collision_mdeg, detail);
	if (s->deadman_ms > 3600u * 1000)
		return bad(OGM_ERR_RANGE, (int32_t)s->deadman_ms, detail);
	if (s->settle_us > 60u * 1000 * 1000)
		return bad(OGM_ERR_RANGE, (int32_t)s->settle_us, detail);
	if (s->shutter_timeout_ms == 0 || s->shutter_timeout_ms > 60000)
		return bad(OGM_ERR_RANGE, (int32_t)s->shutter_timeout_ms,
		           detail);
	safety = *s;
	return OGM_OK;
}

float config_steps_to_deg(uint8_t axis, int32_t pos)
{
	const struct ogm_msg_config_axis *c = config_axis(axis);
	if (!c->steps_per_rev)
		return 0.0f;
	return (float)pos * 360.0f / (float)c->steps_per_rev;
}

int32_t config_mdeg_to_steps(uint8_t axis, int32_t mdeg)
{
	const struct ogm_msg_config_axis *c = config_axis(axis);
	/* 64-bit: steps_per_rev (< 2^24) times mdeg (< 2^31) */
	int64_t num = (int64_t)mdeg * (int64_t)c->steps_per_rev;
	int64_t q = (num >= 0 ? num + 180000 : num - 180000) / 360000;
	return (int32_t)q;
}
