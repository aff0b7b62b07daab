/* expose.c - one frame, its retakes, and getting the rig back after a fault
 *
 * A frame that is lost, late, of the wrong size or the wrong exposure is
 * retaken (up to RETAKES_MAX times); a controller fault or link loss is
 * repaired by expose_recover(), after which the caller redoes the whole
 * direction.
 */
#include <math.h>

#include "acquire/internal.h"
#include "link/rigmove.h" // rigmove_home_all
#include "link/clock.h"
#include "link/ctrl.h"
#include "link/session.h"
#include "ogm_err.h"

#define RETAKES_MAX 3            /* per exposure, for dropped or wrong frames */
#define RECONNECT_US 30000000ull /* rig time a link may stay down */

/* The camera sequence number of an exposure is a function of what it is
 * (pass, direction or dark frame index, exposure index; the metering shot
 * is index PLAN_MAX_EXPOSURES) and of the retake, never of how the run
 * went: a resumed capture asks for the same frames as an uninterrupted
 * one, and a simulator that seeds its noise by sequence number renders
 * them identically. */
uint32_t expose_slot(int pass, size_t dir, unsigned exp)
{
	return ((uint32_t)pass * (uint32_t)PLAN_MAX_DIRECTIONS +
	        (uint32_t)dir) *
	               (PLAN_MAX_EXPOSURES + 1) +
	       exp;
}

/* The HDR merge needs linear sensor data (hdr.h). A camera that delivers
 * processed codes (RGB24/YUYV, the sim's 8-bit mode) would be merged as if
 * linear and give wrong radiance without a word: without a response curve
 * in the profile it is refused; with one, 8-bit frames are merged through
 * it (bracket.c). */
static int check_linear(struct cap *c, struct camera_frame *fr)
{
	if (fr->encoding == CAMERA_ENC_LINEAR && !c->has_response)
		return OGM_OK;
	if (fr->encoding != CAMERA_ENC_LINEAR && c->has_response &&
	    fr->bit_depth == 8)
		return OGM_OK;
	if (c->has_response)
		cap_fail(c, OGM_ERR_NOT_SUPPORTED,
		         "camera %s delivers %s %u-bit data, but the camera "
		         "profile is an 8-bit camera's response curve",
		         c->p->camera,
		         fr->encoding == CAMERA_ENC_LINEAR ? "linear"
		                                           : "non-linear",
		         fr->bit_depth);
	else
		cap_fail(
		        c, OGM_ERR_NOT_SUPPORTED,
		        "camera %s delivers non-linear %u-bit codes, but the "
		        "capture's HDR merge needs linear raw data: choose a "
		        "raw format, or give the plan a camera.profile with "
		        "the camera's response curve (ogm calibrate --profile)",
		        c->p->camera, fr->bit_depth);
	camera_frame_clear(fr);
	return OGM_ERR_NOT_SUPPORTED;
}

static int retakes_exhausted(struct cap *c, uint32_t exp_us)
{
	return cap_fail(c, OGM_ERR_DROPPED,
	                "camera: %d frames in a row lost or wrong at %.4g s",
	                RETAKES_MAX + 1, exp_us / 1e6);
}

/* A camera without a trigger input (generic V4L2, libcamera): the host
 * sets the exposure and captures; the controller only has to hold the
 * axes still (the move was waited for) and the shutter where it is. */
static int expose_software(struct cap *c, uint32_t exp_us,
                           struct camera_frame *fr)
{
	for (int take = 0; take <= RETAKES_MAX; take++) {
		uint32_t actual = exp_us;
		int err = camera_set_exposure(c->cam, exp_us, &actual);
		if (err)
			return cap_fail(c, err, "camera: exposure %u us: %s",
			                exp_us, camera_errmsg(c->cam));
		/* Keep the dead-man quiet while the camera works. */
		err = ctrl_service(c->s->ctrl);
		if (err)
			return err;
		uint64_t t0 = clock_now_us(c->s->clk);
		err = camera_capture(c->cam, fr);
		/* The rig must have stood still for the exposure. A network
		 * camera on the simulator delivers in real time while the
		 * sim's virtual clock stands still: hold the rig (link kept
		 * alive) for the rest, so rig time and dead-man see it. */
		if (!err && clock_now_us(c->s->clk) < t0 + fr->exposure_us)
			err = ctrl_idle(c->s->ctrl, t0 + fr->exposure_us);
		if (err == OGM_ERR_INTERRUPTED)
			return err;
		if (err) {
			log_warn("frame (%.4g s) %s: retaking", exp_us / 1e6,
			         camera_errmsg(c->cam));
			c->st->retakes++;
			continue;
		}
		if (check_linear(c, fr))
			return OGM_ERR_NOT_SUPPORTED;
		if (fr->width != c->p->roi_w || fr->height != c->p->roi_h ||
		    fr->channels != 3) {
			log_warn("frame is %ux%ux%u, not %ux%ux3: retaking",
			         fr->width, fr->height, fr->channels,
			         c->p->roi_w, c->p->roi_h);
			camera_frame_clear(fr);
			c->st->retakes++;
			continue;
		}
		c->st->frames++;
		c->st->exposure_s += fr->exposure_us / 1e6;
		return OGM_OK;
	}
	return retakes_exhausted(c, exp_us);
}

/* After the trigger: its trigger_done, then the frame of sequence seq.
 * OGM_ERR_TIMEOUT when the frame never came. The frame gets the trigger
 * times the controller reported where the camera knows none. */
static int collect(struct cap *c, uint32_t seq, uint32_t exp_us,
                   struct camera_frame *fr)
{
	struct ogm_msg done = {0};
	uint64_t until;
	int err, have_done;

	/* trigger_done comes exp_us after the trigger fired. It is an event,
	 * not retransmitted: if it is lost, the frame (which carries the
	 * trigger times too) still settles the matter. */
	until = clock_now_us(c->s->clk) + exp_us + 2000000ull;
	do {
		err = ctrl_wait_event(c->s->ctrl, OGM_MSG_ID_trigger_done,
		                      &done, until);
	} while (!err && done.u.trigger_done.token != seq);
	if (err == OGM_ERR_TIMEOUT)
		log_debug("no trigger_done for exposure %u", seq);
	else if (err)
		return err;
	have_done = !err;
	/* The frame: older ones (late deliveries) are thrown away. */
	until = clock_now_us(c->s->clk) +
	        (uint64_t)camera_frame_timeout_us(c->cam, 0);
	for (;;) {
		int64_t left = (int64_t)(until - clock_now_us(c->s->clk));
		err = camera_wait_frame(c->cam, left > 0 ? left : 0, fr);
		if (err || fr->seq == seq)
			break;
		log_debug("late frame %u discarded", fr->seq);
		camera_frame_clear(fr);
	}
	if (!err && have_done && fr->trigger_start_us < 0) {
		fr->trigger_start_us = (int64_t)done.u.trigger_done.start_us;
		fr->trigger_end_us = (int64_t)done.u.trigger_done.end_us;
	}
	return err;
}

/* In level mode the controller times the exposure: where the camera
 * reports none, the controller's trigger times are the report (a value
 * from the device, checked like one), not the exposure that was asked. */
static void level_exposure(struct cap *c, struct camera_frame *fr)
{
	if (fr->exposure_reported || !c->p->trigger_level ||
	    fr->trigger_start_us < 0 ||
	    fr->trigger_end_us <= fr->trigger_start_us ||
	    fr->trigger_end_us - fr->trigger_start_us > UINT32_MAX)
		return;
	fr->exposure_us = (uint32_t)(fr->trigger_end_us - fr->trigger_start_us);
	fr->exposure_reported = 1;
}

/* A frame that came: 1 if it is to be retaken (said why), else OGM_OK. */
static int wrong_frame(struct cap *c, struct camera_frame *fr, uint32_t seq,
                       uint32_t exp_us)
{
	if (fr->width != c->p->roi_w || fr->height != c->p->roi_h ||
	    fr->channels != 3) {
		log_warn("frame %u is %ux%ux%u, not %ux%ux3: retaking", seq,
		         fr->width, fr->height, fr->channels, c->p->roi_w,
		         c->p->roi_h);
	} else if (fr->exposure_reported &&
	           fabs((double)fr->exposure_us - exp_us) >
	                   fmax(2.0, exp_us * 0.01)) {
		log_warn("frame %u exposed %u us instead of %u: retaking", seq,
		         fr->exposure_us, exp_us);
	} else {
		return OGM_OK;
	}
	camera_frame_clear(fr);
	c->st->retakes++;
	return 1;
}

/* One triggered exposure; frames that are lost, late or wrong are
 * retaken. OGM_ERR_DROPPED after RETAKES_MAX; controller errors as is. */
int expose_frame(struct cap *c, uint32_t exp_us, int dark, uint32_t slot,
                 struct camera_frame *fr)
{
	uint8_t mode = c->p->trigger_level ? OGM_TRIG_LEVEL : OGM_TRIG_PULSE;

	if (!c->ci.has_hw_trigger || c->p->trigger_software)
		return expose_software(c, exp_us, fr);

	for (int take = 0; take <= RETAKES_MAX; take++) {
		struct camera_arming arm = {
		        .seq = slot * (RETAKES_MAX + 1) + (uint32_t)take + 1,
		        .exposure_us = exp_us,
		        .mode = c->p->trigger_level ? CAMERA_TRIGGER_LEVEL
		                                    : CAMERA_TRIGGER_PULSE};
		int err;
		if (*c->stop)
			return OGM_ERR_INTERRUPTED;
		err = camera_arm(c->cam, &arm);
		if (err)
			return cap_fail(c, err, "camera: cannot arm: %s",
			                camera_errmsg(c->cam));
		err = ctrl_trigger(c->s->ctrl, arm.seq, mode, exp_us, dark);
		/* A lost result (noisy link) is no refusal: trigger_done or
		 * the frame will tell. */
		if (err && err != OGM_ERR_TIMEOUT && err != OGM_ERR_DROPPED)
			return err;
		err = collect(c, arm.seq, exp_us, fr);
		if (err == OGM_ERR_INTERRUPTED)
			return err;
		if (err) {
			log_warn("frame %u (%.4g s) %s: retaking", arm.seq,
			         exp_us / 1e6,
			         err == OGM_ERR_TIMEOUT ? "never came"
			                                : ogm_strerror(err));
			c->st->retakes++;
			continue;
		}
		if (check_linear(c, fr))
			return OGM_ERR_NOT_SUPPORTED;
		level_exposure(c, fr);
		if (wrong_frame(c, fr, arm.seq, exp_us))
			continue;
		c->st->frames++;
		c->st->exposure_s += fr->exposure_us / 1e6;
		return OGM_OK;
	}
	return retakes_exhausted(c, exp_us);
}

int expose_polarizer_mdeg(const struct cap *c, int pass)
{
	double a = c->p->analyzer_deg;

	if (pass == PLAN_PASS_CROSSED || pass == PLAN_PASS_WHITE_CROSSED)
		a += c->p->crossed_deg;
	else
		a += c->p->parallel_deg;
	return (int)lround(a * 1000);
}

/* Polarizer and shutter for the pass (also after a recovery). */
int expose_prepare(struct cap *c, int pass)
{
	int err = ctrl_polarizer(c->s->ctrl, expose_polarizer_mdeg(c, pass));

	if (err)
		return cap_fail(c, err, "polarizer: %s",
		                ctrl_errmsg(c->s->ctrl));
	err = ctrl_shutter(c->s->ctrl, pass != PLAN_PASS_DARK);
	if (err)
		cap_fail(c, err, "shutter: %s", ctrl_errmsg(c->s->ctrl));
	return err;
}

/* A controller fault: cleared when the rig can go on by itself. */
static int recover_fault(struct cap *c, int err, int *reset)
{
	const struct ogm_msg *f = ctrl_last_fault(c->s->ctrl);
	int r = f->id ? f->u.fault.reason : OGM_FAULT_NONE;

	if (r != OGM_FAULT_DEADMAN && r != OGM_FAULT_WATCHDOG &&
	    r != OGM_FAULT_LIMIT && r != OGM_FAULT_TIMER_PAST)
		return cap_fail(c, err,
		                "controller fault '%s' needs the operator: "
		                "stopping",
		                ogm_fault_name(r));
	cap_warn_why(c);
	log_warn("controller fault '%s': clearing it, homing again and "
	         "redoing the direction",
	         ogm_fault_name(r));
	return ctrl_prepare(c->s->ctrl, reset);
}

/* After a fault: get the rig back to a known state, or say why not. */
int expose_recover(struct cap *c, int err, int pass)
{
	int reset = 0;

	switch (err) {
	case OGM_ERR_INTERRUPTED:
		return err;
	case OGM_ERR_FAULT:
		err = recover_fault(c, err, &reset);
		break;
	case OGM_ERR_DISCONNECTED:
	case OGM_ERR_TIMEOUT:
		cap_warn_why(c);
		log_warn("controller link problem (%s): reconnecting and "
		         "redoing the direction",
		         ogm_strerror(err));
		err = ctrl_reconnect(c->s->ctrl, RECONNECT_US, &reset);
		c->st->reconnects++;
		break;
	case OGM_ERR_NOT_HOMED:
	case OGM_ERR_STATE:
	case OGM_ERR_SHUTTER:
	case OGM_ERR_NOT_SETTLED:
	case OGM_ERR_BUSY:
	case OGM_ERR_DROPPED:
		/* The controller is not where we left it: a reset (shutter
		 * closed, homing lost) shows up like this. Look and repair;
		 * a shutter that really fails shows in expose_prepare. */
		cap_warn_why(c);
		log_warn("controller refused (%s): checking it and redoing "
		         "the direction",
		         ogm_strerror(err));
		err = ctrl_prepare(c->s->ctrl, &reset);
		break;
	default:
		return err;
	}
	if (err && !c->why[0])
		cap_fail(c, err, "%s", ctrl_errmsg(c->s->ctrl));
	if (err)
		return err;
	if (reset) {
		log_warn("the controller lost its homing (reset or fault): "
		         "homing again");
		err = rigmove_home_all(c->s, c->why, sizeof c->why);
		c->st->rehomes++;
		if (err)
			return err;
	}
	return expose_prepare(c, pass);
}
