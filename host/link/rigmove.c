/* rigmove.c - homing and checked moves over a session (rigmove.h) */
#include "link/rigmove.h"

#include "common/errmsg.h" // ogm_errmsg_set
#include "link/clock.h"    // clock_now_us
#include "link/ctrl.h"
#include "link/session.h"
#include "rig/rig.h" // rig_check_limit, rig_check_path
#include "util/log.h"
#include "ogm_err.h"

int rigmove_home_all(struct session *s, char *msg, size_t len)
{
	uint8_t mask = 0;
	int32_t pos[OGM_NAXES] = {0};
	int err;

	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	for (int i = 0; i < OGM_NAXES; i++)
		if (s->rig.axis[i].enabled)
			mask |= (uint8_t)(1u << i);
	log_info("homing axes (mask 0x%02x)", mask);
	for (int attempt = 0;; attempt++) {
		err = ctrl_home(s->ctrl, mask);
		if ((err != OGM_ERR_BUSY && err != OGM_ERR_STATE) ||
		    attempt == 2)
			break;
		/* A run killed while homing or moving leaves the controller
		 * at it (it only stops on its dead-man): stop it, then home
		 * from where it stands. */
		log_warn("controller busy (%s), as after a killed run: "
		         "stopping the axes and homing again",
		         ogm_strerror(err));
		ctrl_stop(s->ctrl, mask);
		ctrl_idle(s->ctrl, clock_now_us(s->clk) + 1000000);
	}
	if (err)
		return ogm_errmsg_set(msg, len, err, "homing failed: %s",
		                      ctrl_errmsg(s->ctrl));
	/* Park: camera at its measuring position, the rest at home_deg. */
	for (int i = 0; i < OGM_NAXES; i++)
		pos[i] = rig_deg_to_steps(&s->rig, i, s->rig.axis[i].home_deg);
	pos[OGM_AXIS_CAMERA] = rig_deg_to_steps(&s->rig, OGM_AXIS_CAMERA,
	                                        s->rig.camera_theta_deg);
	err = ctrl_move(s->ctrl, mask, pos, NULL);
	if (!err)
		err = ctrl_wait_move(s->ctrl, NULL);
	if (err)
		ogm_errmsg_set(msg, len, err,
		               "moving to the park position failed: %s",
		               ctrl_errmsg(s->ctrl));
	return err;
}

/* Explain a refusal from the result's axis/detail. */
static int refusal(const struct session *s, const struct ogm_msg_result *res,
                   int err, char *msg, size_t len)
{
	if (res->axis < OGM_NAXES)
		return ogm_errmsg_set(
		        msg, len, err,
		        "controller refused the move: %s (axis %s, limit "
		        "%d steps = %.3f deg)",
		        ogm_strerror(err), s->rig.axis[res->axis].name,
		        (int)res->detail,
		        rig_steps_to_deg(&s->rig, res->axis, res->detail));
	if (err == OGM_ERR_TIMEOUT || err == OGM_ERR_DISCONNECTED ||
	    err == OGM_ERR_INTERRUPTED)
		return ogm_errmsg_set(msg, len, err,
		                      "the move was not sent: %s",
		                      ctrl_errmsg(s->ctrl));
	return ogm_errmsg_set(msg, len, err, "controller refused the move: %s",
	                      ogm_strerror(err));
}

/* The limits of every axis in mask; to[] holds the targets. */
static int check_limits(const struct session *s, uint8_t mask,
                        const double to[OGM_NAXES], char *msg, size_t len)
{
	for (int i = 0; i < OGM_NAXES; i++) {
		int err;

		if (!(mask & (1u << i)))
			continue;
		err = rig_check_limit(&s->rig, i, to[i]);
		if (err == OGM_ERR_AXIS)
			return ogm_errmsg_set(
			        msg, len, err,
			        "axis %s is not enabled in the rig "
			        "configuration",
			        s->rig.axis[i].name);
		if (err)
			return ogm_errmsg_set(
			        msg, len, err,
			        "%s = %.3f deg is outside its limits %.3f.."
			        "%.3f deg: not sent",
			        s->rig.axis[i].name, to[i],
			        s->rig.axis[i].min_deg, s->rig.axis[i].max_deg);
	}
	return OGM_OK;
}

int rigmove_axes(struct session *s, uint8_t mask, const double deg[OGM_NAXES],
                 int wait, char *msg, size_t len)
{
	struct ogm_msg_status st;
	struct ogm_msg_result res = {0};
	int32_t pos[OGM_NAXES];
	double cur[OGM_NAXES], to[OGM_NAXES], closest;
	int err;

	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	err = ctrl_status(s->ctrl, &st);
	if (err)
		return ogm_errmsg_set(msg, len, err, "%s",
		                      ctrl_errmsg(s->ctrl));
	for (int i = 0; i < OGM_NAXES; i++) {
		cur[i] = rig_steps_to_deg(&s->rig, i, st.pos[i]);
		to[i] = mask & (1u << i) ? deg[i] : cur[i];
		pos[i] = rig_deg_to_steps(&s->rig, i, to[i]);
	}
	err = check_limits(s, mask, to, msg, len);
	if (err)
		return err;
	err = rig_check_path(&s->rig, cur[OGM_AXIS_LIGHT_EL],
	                     cur[OGM_AXIS_LIGHT_AZ], cur[OGM_AXIS_CAMERA],
	                     to[OGM_AXIS_LIGHT_EL], to[OGM_AXIS_LIGHT_AZ],
	                     to[OGM_AXIS_CAMERA], &closest);
	if (err)
		return ogm_errmsg_set(msg, len, err,
		                      "the light would pass %.2f deg from the "
		                      "camera (minimum %.2f deg): not sent",
		                      closest, s->rig.collision_deg);
	err = ctrl_move(s->ctrl, mask, pos, &res);
	if (err)
		return refusal(s, &res, err, msg, len);
	if (wait)
		err = ctrl_wait_move(s->ctrl, NULL);
	if (err)
		ogm_errmsg_set(msg, len, err, "%s", ctrl_errmsg(s->ctrl));
	return err;
}
