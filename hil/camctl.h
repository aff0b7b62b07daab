/* camctl.h - the simulated camera as a device: arming, hardware trigger,
 * exposure timing, readout, frame delivery, and the camera's faults
 *
 * The image itself comes from D2's model (simcam.h: render + sensor); this
 * module decides WHEN a frame is exposed and with which settings, as a
 * machine-vision camera in trigger mode does:
 * - ARM queues an exposure (sim_endpoint.h); each rising edge of the
 *   controller's trigger pin takes the oldest ARM. No ARM: the edge is
 *   ignored (counted).
 * - Pulse mode: the exposure lasts the ARM's exposure_us from the edge.
 *   Level mode: it lasts while the trigger is high.
 * - While exposing, the camera drives its strobe ("exposure active")
 *   output, which the controller reads.
 * - The scene (geometry, polarizers) is taken at exposure start; the
 *   shutter's open fraction is averaged over the exposure exactly.
 * - The frame is ready readout_us after the exposure ended.
 * - The sensor noise is a function of (seed, the ARM's seq) only, not of
 *   how many frames were taken before: the same ARM renders the same
 *   pixels whatever happened earlier (a killed and resumed capture).
 * Faults: drop (exposed, never delivered), late (delivered later), stale
 * (keeps the previous exposure time, as a camera that missed the update).
 */
#ifndef HIL_CAMCTL_H
#define HIL_CAMCTL_H

#include <stdint.h>

#include "common/sim_endpoint.h" // struct sim_endpoint_arm, _frame, _camera_info
#include "simcam.h"              // struct simcam_scene, simcam_optics
#include "sensor.h"              // struct sensor_model

struct sample;

struct camctl_params {
	int max_width, max_height;  /* full sensor; default ROI */
	uint64_t seed;              /* noise seed, with the ARM's seq */
	uint32_t readout_us;        /* exposure end -> frame ready */
	struct sensor_model sensor; /* sensor.h */
	struct simcam_optics optics;
};

/* Camera state the rig supplies. */
struct camctl_ops {
	/* Fill the scene's geometry and polarizers at t_us (exposure start);
	 * exposure_s and shutter_open are set by camctl. */
	void (*scene)(void *ctx, struct simcam_scene *sc, uint64_t t_us);
	/* Integral of the shutter's open fraction up to t_us (microseconds). */
	double (*shutter_integral)(void *ctx, uint64_t t_us);
	/* The strobe output changed. */
	void (*strobe)(void *ctx, int level, uint64_t t_us);
	/* A frame is ready: metadata and width*height*3 pixels. */
	void (*frame)(void *ctx, const struct sim_endpoint_frame *meta,
	              const uint16_t *rgb);
	/* Controller clock at rig time t_us (trigger timestamps). */
	uint64_t (*ctrl_time)(void *ctx, uint64_t t_us);
};

struct camctl_stats {
	uint32_t armed;    /* ARMs accepted */
	uint32_t triggers; /* trigger rising edges */
	uint32_t unarmed;  /* edges with nothing armed */
	uint32_t frames;   /* frames delivered */
	uint32_t dropped;  /* frames lost by the drop fault */
	uint32_t late;     /* frames delayed by the late fault */
	uint32_t stale;    /* frames that kept the old exposure */
	uint32_t render_errors;
};

struct camctl;

/* 512 x 512, 14-bit sensor defaults, rig optics, readout 30 ms. */
void camctl_params_default(struct camctl_params *p);

/* One camera option of `ogm-sim serve` into p, applied after the bit
 * depth's defaults: "gain" (e-/DN), "read-noise" (e-), "dark-current"
 * (e-/s), "black" (DN), "full-well" (e-), "prnu" (fraction), "dsnu" (e-),
 * "gamma" (of the 8-bit response), "colour" ("default" for
 * simcam_optics_colour_default(), "identity", or 9 numbers row by row,
 * comma-separated). OGM_OK, OGM_ERR_INVAL (bad number; the sensor model is
 * checked as a whole by camctl_new), OGM_ERR_NOT_FOUND (no such name). */
int camctl_option(struct camctl_params *p, const char *name, const char *value);

/* NULL on bad parameters or out of memory. */
struct camctl *camctl_new(const struct camctl_params *p,
                          const struct camctl_ops *ops, void *ctx);
void camctl_free(struct camctl *c);

/* The sample in front of the camera; camctl does not own it. */
void camctl_set_sample(struct camctl *c, struct sample *s);

/* Queue an exposure. OGM_OK, OGM_ERR_INVAL (mode, size, exposure 0),
 * OGM_ERR_BUSY (queue full). */
int camctl_arm(struct camctl *c, const struct sim_endpoint_arm *a);
/* Forget queued ARMs (an exposure in progress still completes). */
void camctl_disarm(struct camctl *c);
/* ARMs queued. */
unsigned camctl_armed(const struct camctl *c);

/* The controller's trigger pin changed at t_us. */
void camctl_trigger(struct camctl *c, int level, uint64_t t_us);
/* The exposure in progress: 1 with the ARM it took, the exposure time the
 * camera applies (pulse mode: the ARM's, or the old one under the stale
 * fault; level mode: 0, the trigger decides) and its start; 0 when the
 * camera is not exposing. For the trigger log (simrig.h). */
int camctl_exposure(const struct camctl *c, struct sim_endpoint_arm *arm,
                    uint32_t *exposure_us, uint64_t *start_us);
/* Next exposure end or frame-ready time, or UINT64_MAX. */
uint64_t camctl_next_event_us(const struct camctl *c);
/* Run exposure ends and deliver ready frames up to t_us. */
void camctl_advance_to(struct camctl *c, uint64_t t_us);

/* Faults: the next n frames are dropped / late by late_us / stale. */
void camctl_fault_drop(struct camctl *c, uint32_t n);
void camctl_fault_late(struct camctl *c, uint32_t n, uint64_t late_us);
void camctl_fault_stale(struct camctl *c, uint32_t n);
/* For a camera that is not this one (gvcam.h) but obeys the same script:
 * 1 and *late_us if the next frame is to come late (the fault counted
 * and used up), else 0. */
int camctl_take_late(struct camctl *c, uint64_t *late_us);
/* Faults only the --gige camera acts on (gvcam.c): a frame that repeats
 * the previous one (its pixels and time stamp, a new frame id), a frame
 * whose GVSP leader names another pixel format. take: 1 if the next frame
 * is to have it (counted and used up), else 0. */
enum camctl_other { CAMCTL_REPEAT, CAMCTL_PIXFMT, CAMCTL_N_OTHER };
void camctl_fault_other(struct camctl *c, enum camctl_other f, uint32_t n);
int camctl_take_other(struct camctl *c, enum camctl_other f);

void camctl_info(const struct camctl *c, struct sim_endpoint_camera_info *i);
void camctl_stats(const struct camctl *c, struct camctl_stats *s);

#endif /* HIL_CAMCTL_H */
