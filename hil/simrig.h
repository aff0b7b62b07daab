/* simrig.h - the whole simulated rig in one process: the real firmware core
 * (sim port), the plant, the camera, fault injection and the trace
 *
 * Transport-free: serve.c puts sockets around it, scenario.c drives it
 * in-process. Bytes to and from the controller pass through here so the
 * link faults apply to them; endpoint requests (sim_endpoint.h) are
 * answered here so the socket server and the in-process scenario runner
 * share one implementation.
 *
 * Virtual time only moves inside simrig_run(). The sim port is global, so
 * there is one simrig per process.
 */
#ifndef HIL_SIMRIG_H
#define HIL_SIMRIG_H

#include <stddef.h>
#include <stdint.h>

#include "camctl.h"              // struct camctl_params
#include "ogm_msg.h"             // struct ogm_msg_config_axis
#include "plant.h"               // struct plant_params
#include "common/sim_endpoint.h" // struct sim_endpoint_plant

struct simrig_opts {
	struct plant_params plant;
	struct camctl_params cam;
	const char *sample; /* initial sample, default "white" */
	uint64_t seed;      /* link-fault randomness and textures */
	const char *vcd;    /* trace file or NULL */
	int realtime;       /* reported in HELLO */
	/* a CSV line per camera trigger (docs/hil.md, "Trigger log"), or
	 * NULL */
	const char *trigger_log;
};

/* A growable byte queue (the sim's output towards the host). */
struct simrig_buf {
	uint8_t *data;
	size_t len, cap;
};

struct simrig;

void simrig_opts_default(struct simrig_opts *o);
/* The firmware configuration that matches the default plant (the host's
 * default rig, host/rig/rig.c), for scenarios and tests. */
void simrig_axis_config(int axis, struct ogm_msg_config_axis *c);
void simrig_safety_config(struct ogm_msg_config_safety *c);

/* Command-line plant options: backlash (steps, all axes) when backlash is
 * 1, else switch bounce "US[:COUNT]" on every axis. OGM_OK or
 * OGM_ERR_INVAL. */
int simrig_plant_option(struct plant_params *p, int backlash, const char *arg);

/* Powers the controller on at rig time 0. OGM_OK and *out, or an error
 * (OGM_ERR_NOT_FOUND sample, OGM_ERR_IO vcd or trigger log, OGM_ERR_INVAL,
 * NOMEM) with a message in err. */
int simrig_new(const struct simrig_opts *o, struct simrig **out, char *err,
               size_t errlen);
void simrig_free(struct simrig *r);

/* Host -> controller bytes (through the rx link faults). */
void simrig_link_write(struct simrig *r, const uint8_t *buf, size_t n);
/* Controller -> host bytes produced so far (after the tx faults); the
 * caller takes them and resets len. */
struct simrig_buf *simrig_link_out(struct simrig *r);
/* Incremented whenever a link-drop fault starts; link_down is 1 while
 * reconnects must be refused. */
unsigned simrig_link_epoch(const struct simrig *r);
int simrig_link_down(const struct simrig *r);

/* Run virtual time up to until_us. If stop_early, return as soon as there
 * are controller bytes in simrig_link_out() or a new FRAME (after running
 * everything due at that instant). until_us beyond SIM_ENDPOINT_TIME_MAX
 * runs to that limit. Returns SIM_ENDPOINT_NOW_* flags. */
uint32_t simrig_run(struct simrig *r, uint64_t until_us, int stop_early);
uint64_t simrig_now_us(const struct simrig *r);
uint64_t simrig_ctrl_us(const struct simrig *r);
/* Next time something happens inside the rig, or UINT64_MAX. */
uint64_t simrig_next_event_us(const struct simrig *r);

/* Answer one endpoint request other than WAIT (sim_endpoint.h): the
 * answer message is appended to out. FRAMEs go to simrig_frames_out(). */
void simrig_request(struct simrig *r, uint32_t type, const uint8_t *payload,
                    size_t len, struct simrig_buf *out);
/* Encoded FRAME messages not yet sent. */
struct simrig_buf *simrig_frames_out(struct simrig *r);
/* Append a NOW for the current time with flags. */
void simrig_now(struct simrig *r, uint32_t flags, struct simrig_buf *out);

/* Load fault-script text (relative times from now). As faultscript_load. */
int simrig_fault(struct simrig *r, const char *text, char *err, size_t errlen);
int simrig_fault_file(struct simrig *r, const char *path, char *err,
                      size_t errlen);
/* The rig's ground truth. */
void simrig_plant(struct simrig *r, struct sim_endpoint_plant *p);
struct plant *simrig_get_plant(struct simrig *r);
struct camctl *simrig_get_camera(struct simrig *r);
/* A frame of the centred width x height view (interleaved RGB, the rig
 * camera's pixels) exposed now for exposure_s with sensor model m, for a
 * camera that is not the trigger-driven camctl (gvcam.h); noise
 * deterministic per (opts seed, frame_seq). OGM_OK or OGM_ERR_INVAL/NOMEM. */
int simrig_render_now(struct simrig *r, const struct sensor_model *m,
                      double exposure_s, uint64_t frame_seq, int width,
                      int height, uint16_t *rgb);
/* The rig camera's sensor model and full size (the options it runs with). */
void simrig_camera_params(const struct simrig *r, struct sensor_model *m,
                          uint32_t *width, uint32_t *height);
/* Flush the trace; OGM_OK or OGM_ERR_IO. */
int simrig_close_trace(struct simrig *r);
/* Close the trigger log (a trigger still high is not written); OGM_OK or
 * OGM_ERR_IO when a line could not be written. */
int simrig_close_trigger_log(struct simrig *r);

/* Byte queue helpers. */
int simrig_buf_put(struct simrig_buf *b, const void *data, size_t n);
void simrig_buf_consume(struct simrig_buf *b, size_t n);
void simrig_buf_free(struct simrig_buf *b);

#endif /* HIL_SIMRIG_H */
