/* sim_endpoint.h - the simulator endpoint protocol (ogm-sim <-> host)
 *
 * `ogm-sim serve --socket PATH` listens on a Unix stream socket for one
 * client at a time (the host: host/link/simlink.c, shared by the clock client
 * host/link/clock.c and the camera client host/camera/camera_sim.c). The controller's
 * own wire protocol does NOT pass here: it goes over the separate link
 * socket (`--link PATH`) byte for byte as over USB.
 *
 * Every message is a header plus a payload, all integers little-endian,
 * no padding (byte offsets below are the wire layout; the structs are the
 * decoded form, not the wire form):
 *
 *   offset 0  u32 type    SIM_ENDPOINT_* below
 *   offset 4  u32 len     payload bytes that follow (may be 0)
 *
 * Conversation rules (docs/hil.md, "Simulator endpoint"):
 * - Every request from the host gets exactly one answer, in request order.
 *   WAIT is answered by NOW; CAMERA_INFO_GET by CAMERA_INFO; PLANT_GET by
 *   PLANT; HELLO by HELLO; every other request by OK or ERROR.
 * - FRAME is the only unsolicited message. The sim sends it only while a
 *   WAIT is pending, and always BEFORE the NOW that ends that WAIT.
 * - CLOCK: virtual time advances only while the host has a WAIT pending.
 *   On WAIT{until_us} the sim first reads every byte the host already wrote
 *   to the link socket and gives it to the firmware at the current virtual
 *   time, then runs the firmware, plant and camera forward. It answers
 *   NOW{now_us} when virtual time reaches until_us, or earlier as soon as
 *   something is ready for the host: controller bytes (written to the link
 *   socket before NOW is sent) or a FRAME (sent before NOW). until_us <= now
 *   is answered at once (after the link bytes were processed). A request
 *   other than WAIT that arrives while a WAIT is pending ends that WAIT
 *   first (NOW is sent, then the request is answered), so answers stay in
 *   order. In --realtime mode virtual time is the wall clock and WAIT is a
 *   sleep that ends early on the same conditions.
 * - now_us is the sim's virtual time in microseconds since the sim started;
 *   it never goes backwards, not even across a controller reset. The
 *   controller's own clock (trigger timestamps, status.time_us) restarts at
 *   0 on every controller reset; NOW carries it too.
 * - A malformed message (unknown type, wrong length, len above
 *   SIM_ENDPOINT_PAYLOAD_MAX) is answered by ERROR; after a header with an
 *   impossible length the sim closes the connection, since it cannot find
 *   the next header. The sim accepts a new client after a disconnect; state
 *   (firmware, plant, sample, armed camera) survives the reconnect, and the
 *   virtual clock stands still while nobody is connected (unless realtime).
 *
 * Header-only, freestanding (stdint/string only), so host and sim share the
 * encoders without a library dependency between host/ and hil/.
 */
#ifndef SIM_ENDPOINT_H
#define SIM_ENDPOINT_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "ogm_err.h" /* OGM_OK, OGM_ERR_FRAME */

/* Bumped on any incompatible change of this file. */
#define SIM_ENDPOINT_VERSION 1

#define SIM_ENDPOINT_HEADER 8           /* u32 type + u32 len */
#define SIM_ENDPOINT_PAYLOAD_MAX 1024   /* every message except FRAME */
#define SIM_ENDPOINT_NAME_MAX 63        /* sample / camera / peer name chars */
#define SIM_ENDPOINT_TEXT_MAX 255       /* FAULT line, ERROR text chars */
#define SIM_ENDPOINT_FRAME_DIM_MAX 4096 /* max frame width and height */
#define SIM_ENDPOINT_FRAME_META 48      /* FRAME bytes before the pixels */
/* Virtual time never passes this (2^53 us, 285 years). The simulator uses
 * UINT64_MAX as "never" for events not pending, and adds delays to times;
 * bounding the time domain far below it keeps both exact (and exact as a
 * double, which fault scripts use). A WAIT beyond it is refused with
 * OGM_ERR_RANGE. */
#define SIM_ENDPOINT_TIME_MAX (UINT64_C(1) << 53)
#define SIM_ENDPOINT_FRAME_MAX                                                 \
	(SIM_ENDPOINT_FRAME_META + (size_t)SIM_ENDPOINT_FRAME_DIM_MAX *        \
	                                   SIM_ENDPOINT_FRAME_DIM_MAX * 3 * 2)
#define SIM_ENDPOINT_ARM_QUEUE 4 /* ARMs the camera holds at most */
#define SIM_ENDPOINT_NAXES 5     /* = OGM_NAXES */

/* Message types. H = host -> sim request, S = sim -> host. */
enum sim_endpoint_type {
	/* session */
	SIM_ENDPOINT_HELLO = 0x01, /* H,S: version handshake (optional) */
	SIM_ENDPOINT_OK = 0x02,    /* S: request done */
	SIM_ENDPOINT_ERROR = 0x03, /* S: request refused, with reason */
	/* CLOCK */
	SIM_ENDPOINT_WAIT = 0x10, /* H: run virtual time up to until_us */
	SIM_ENDPOINT_NOW = 0x11,  /* S: the WAIT ended at now_us */
	/* CAMERA */
	SIM_ENDPOINT_ARM = 0x20,             /* H: expose on the next trigger */
	SIM_ENDPOINT_FRAME = 0x21,           /* S: a frame (unsolicited) */
	SIM_ENDPOINT_CAMERA_INFO_GET = 0x22, /* H: empty payload */
	SIM_ENDPOINT_CAMERA_INFO = 0x23,     /* S: sensor model */
	SIM_ENDPOINT_DISARM = 0x24,          /* H: forget queued ARMs */
	/* CONTROL (the operator's manual steps, and test hooks) */
	SIM_ENDPOINT_SET_SAMPLE = 0x30,   /* H: payload = sample name */
	SIM_ENDPOINT_SET_ANALYZER = 0x31, /* H: camera polarizer in/out+angle */
	SIM_ENDPOINT_FAULT = 0x32,     /* H: payload = one fault-script line */
	SIM_ENDPOINT_PLANT_GET = 0x33, /* H: empty payload */
	SIM_ENDPOINT_PLANT = 0x34,     /* S: the simulated rig's true state */
};

/* NOW.flags: why the WAIT ended (any combination). */
#define SIM_ENDPOINT_NOW_TIME (1u << 0)    /* until_us reached */
#define SIM_ENDPOINT_NOW_LINK (1u << 1)    /* controller bytes on the link */
#define SIM_ENDPOINT_NOW_FRAME (1u << 2)   /* FRAME(s) sent before this NOW */
#define SIM_ENDPOINT_NOW_REQUEST (1u << 3) /* ended by the host's request */
#define SIM_ENDPOINT_NOW_RESET (1u << 4) /* controller reset: power, watchdog */
#define SIM_ENDPOINT_NOW_LINK_DOWN (1u << 5) /* link socket was dropped */

/* ARM.mode = the controller's trigger mode (ogm_msg.h OGM_TRIG_*). */
#define SIM_ENDPOINT_TRIG_PULSE 0 /* camera times exposure_us from the edge */
#define SIM_ENDPOINT_TRIG_LEVEL 1 /* exposure = trigger high time (bulb) */

/* CAMERA_INFO.response */
#define SIM_ENDPOINT_RESPONSE_LINEAR 0 /* DN linear in electrons */
#define SIM_ENDPOINT_RESPONSE_8BIT 1   /* 8-bit non-linear (gamma-like) */

/*
 * HELLO, 8 + name bytes. Host sends its version; sim answers with its own.
 * A version mismatch is answered by ERROR{OGM_ERR_VERSION} instead.
 *   0 u32 version   SIM_ENDPOINT_VERSION
 *   4 u32 flags     sim -> host: bit 0 = realtime mode; host -> sim: 0
 *   8 ...  name     peer name, 0..SIM_ENDPOINT_NAME_MAX bytes, no NUL
 */
struct sim_endpoint_hello {
	uint32_t version;
	uint32_t flags;
	char name[SIM_ENDPOINT_NAME_MAX + 1]; /* NUL-terminated */
};
#define SIM_ENDPOINT_HELLO_REALTIME (1u << 0)

/*
 * OK, 4 bytes:     0 u32 request   type of the request answered
 * ERROR, 8 + text: 0 u32 request   type of the request answered
 *                  4 i32 err       negative enum ogm_err
 *                  8 ... text      0..SIM_ENDPOINT_TEXT_MAX bytes, no NUL
 */
struct sim_endpoint_error {
	uint32_t request;
	int32_t err;
	char text[SIM_ENDPOINT_TEXT_MAX + 1]; /* NUL-terminated */
};

/* WAIT, 8 bytes: 0 u64 until_us (sim virtual time, <= SIM_ENDPOINT_TIME_MAX;
 * beyond it the decoder returns OGM_ERR_RANGE and the sim answers ERROR) */
/*
 * NOW, 20 bytes:
 *   0  u64 now_us   sim virtual time (monotonic, us since sim start)
 *   8  u64 ctrl_us  the controller's clock at now_us (restarts on reset)
 *   16 u32 flags    SIM_ENDPOINT_NOW_*
 */
struct sim_endpoint_now {
	uint64_t now_us;
	uint64_t ctrl_us;
	uint32_t flags;
};

/*
 * ARM, 20 bytes:
 *   0  u32 seq          host's frame id, echoed in FRAME; with the sim's
 *                       seed it alone seeds the frame's sensor noise, so
 *                       the same seq and scene give the same pixels
 *   4  u32 exposure_us  requested exposure
 *   8  u32 mode         SIM_ENDPOINT_TRIG_*
 *   12 u32 width        ROI, centred on the sensor; 0 = full sensor
 *   16 u32 height
 * Answered by OK, or ERROR: OGM_ERR_INVAL (mode, size > max, exposure 0),
 * OGM_ERR_BUSY (SIM_ENDPOINT_ARM_QUEUE ARMs pending). Each rising edge of
 * the controller's trigger pin consumes the oldest ARM; a trigger with no
 * ARM pending exposes nothing.
 */
struct sim_endpoint_arm {
	uint32_t seq;
	uint32_t exposure_us;
	uint32_t mode;
	uint32_t width;
	uint32_t height;
};

/*
 * FRAME, SIM_ENDPOINT_FRAME_META + width*height*channels*2 bytes:
 *   0  u32 seq            the ARM's seq
 *   4  u32 exposure_us    exposure actually used (may differ: fault model)
 *   8  u64 trig_start_us  trigger asserted, controller clock
 *   16 u64 trig_end_us    trigger released, controller clock
 *   24 u32 width
 *   28 u32 height
 *   32 u32 channels       3 (R, G, B interleaved)
 *   36 u32 bit_depth      ADC bits: 8, 12, 14 or 16
 *   40 u32 frame_no       sim's frame counter (gaps = frames dropped)
 *   44 u32 reserved       0
 *   48 u16 pixels[height][width][channels]  raw DN incl. black level,
 *                                            top row first
 */
struct sim_endpoint_frame {
	uint32_t seq;
	uint32_t exposure_us;
	uint64_t trig_start_us;
	uint64_t trig_end_us;
	uint32_t width;
	uint32_t height;
	uint32_t channels;
	uint32_t bit_depth;
	uint32_t frame_no;
	const uint8_t
	        *pixels; /* decode: points into the caller's buffer, LE u16 */
};

/*
 * CAMERA_INFO, 112 bytes: the sensor model, for noise-optimal HDR weights.
 *   0  char name[64]          NUL-padded
 *   64 f32 gain_e_per_dn      electrons per DN
 *   68 f32 read_noise_e       read noise, electrons RMS
 *   72 f32 full_well_e        full-well capacity, electrons
 *   76 f32 dark_current_e_s   dark current, electrons per second
 *   80 u32 black_level_dn     offset added to every pixel
 *   84 u32 bit_depth          ADC bits
 *   88 u32 max_width          full sensor size
 *   92 u32 max_height
 *   96 u32 response           SIM_ENDPOINT_RESPONSE_*
 *   100 u32 readout_us        trigger release -> FRAME available
 *   104 u32 min_exposure_us
 *   108 u32 max_exposure_us
 * f32 = IEEE-754 binary32, little-endian.
 */
struct sim_endpoint_camera_info {
	char name[SIM_ENDPOINT_NAME_MAX + 1];
	float gain_e_per_dn;
	float read_noise_e;
	float full_well_e;
	float dark_current_e_s;
	uint32_t black_level_dn;
	uint32_t bit_depth;
	uint32_t max_width;
	uint32_t max_height;
	uint32_t response;
	uint32_t readout_us;
	uint32_t min_exposure_us;
	uint32_t max_exposure_us;
};
#define SIM_ENDPOINT_CAMERA_INFO_LEN 112

/*
 * SET_SAMPLE, 1..SIM_ENDPOINT_NAME_MAX bytes: the sample's name, no NUL
 *   ("white", "silk-red", ...; docs/hil.md lists them). OK, or ERROR
 *   OGM_ERR_NOT_FOUND for an unknown name.
 * SET_ANALYZER, 8 bytes: 0 u32 in (0 out, 1 in)  4 i32 angle_mdeg.
 * FAULT, 1..SIM_ENDPOINT_TEXT_MAX bytes: one line of the fault-script
 *   language (docs/hil.md "Fault injection"), e.g. "at +0 link drop 2s".
 *   OK, or ERROR OGM_ERR_PARSE with the parser's message as text.
 */
struct sim_endpoint_analyzer {
	uint32_t in;
	int32_t angle_mdeg;
};

/*
 * PLANT, 124 bytes: what the simulated rig really does (ground truth for
 * tests; a real rig has no such thing).
 *   0   i32 pos[5]          axis positions the motors really reached (steps)
 *   20  i32 lost[5]         steps lost by stalls so far, signed
 *   40  u32 step_edges[5]   step pulses seen from the controller (mod 2^32)
 *   60  u32 switches        bit per axis: home switch closed (as driven)
 *   64  u32 shutter_open_ppm  shutter open fraction, parts per million
 *   68  i32 polarizer_mdeg  light polarizer angle
 *   72  u32 analyzer_in     camera analyzer state
 *   76  i32 analyzer_mdeg
 *   80  u32 estop           e-stop input asserted
 *   84  u32 resets          controller resets so far (power loss, watchdog)
 *   88  u32 frames          frames sent
 *   92  u32 frames_dropped  frames lost by fault injection
 *   96  u64 now_us          sim virtual time
 *   104 u64 link_rx_bytes   host -> controller bytes delivered
 *   112 u64 link_tx_bytes   controller -> host bytes written
 *   120 u32 faults_active   fault-script entries not yet finished
 */
struct sim_endpoint_plant {
	int32_t pos[SIM_ENDPOINT_NAXES];
	int32_t lost[SIM_ENDPOINT_NAXES];
	uint32_t step_edges[SIM_ENDPOINT_NAXES];
	uint32_t switches;
	uint32_t shutter_open_ppm;
	int32_t polarizer_mdeg;
	uint32_t analyzer_in;
	int32_t analyzer_mdeg;
	uint32_t estop;
	uint32_t resets;
	uint32_t frames;
	uint32_t frames_dropped;
	uint64_t now_us;
	uint64_t link_rx_bytes;
	uint64_t link_tx_bytes;
	uint32_t faults_active;
};
#define SIM_ENDPOINT_PLANT_LEN 124

/* ---- little-endian helpers ------------------------------------------- */

static inline void sim_endpoint_put_u32(uint8_t *p, uint32_t v)
{
	p[0] = (uint8_t)v;
	p[1] = (uint8_t)(v >> 8);
	p[2] = (uint8_t)(v >> 16);
	p[3] = (uint8_t)(v >> 24);
}

static inline void sim_endpoint_put_u64(uint8_t *p, uint64_t v)
{
	sim_endpoint_put_u32(p, (uint32_t)v);
	sim_endpoint_put_u32(p + 4, (uint32_t)(v >> 32));
}

static inline uint32_t sim_endpoint_get_u32(const uint8_t *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
	       (uint32_t)p[3] << 24;
}

static inline uint64_t sim_endpoint_get_u64(const uint8_t *p)
{
	return (uint64_t)sim_endpoint_get_u32(p) |
	       (uint64_t)sim_endpoint_get_u32(p + 4) << 32;
}

static inline void sim_endpoint_put_f32(uint8_t *p, float f)
{
	uint32_t v;
	memcpy(&v, &f, 4);
	sim_endpoint_put_u32(p, v);
}

static inline float sim_endpoint_get_f32(const uint8_t *p)
{
	uint32_t v = sim_endpoint_get_u32(p);
	float f;
	memcpy(&f, &v, 4);
	return f;
}

/* strnlen without needing POSIX: chars of s before a NUL, at most max. */
static inline size_t sim_endpoint_strlen(const char *s, size_t max)
{
	size_t n = 0;
	while (n < max && s[n]) /* never reads past the NUL */
		n++;
	return n;
}

/* Write the 8-byte header. */
static inline void sim_endpoint_put_header(uint8_t *p, uint32_t type,
                                           uint32_t len)
{
	sim_endpoint_put_u32(p, type);
	sim_endpoint_put_u32(p + 4, len);
}

/* Largest payload a message of this type may carry; the reader checks a
 * header against it before reading the payload and closes the connection
 * when it is exceeded. A payload within it but of the wrong length for its
 * type is answered by ERROR OGM_ERR_FRAME (the decoders check it). */
static inline size_t sim_endpoint_payload_max(uint32_t type)
{
	return type == SIM_ENDPOINT_FRAME ? SIM_ENDPOINT_FRAME_MAX
	                                  : SIM_ENDPOINT_PAYLOAD_MAX;
}

/* Copy a length-delimited string (no NUL on the wire) into dst[max+1].
 * Returns OGM_OK or OGM_ERR_FRAME (too long, or contains a NUL). */
static inline int sim_endpoint_get_str(char *dst, size_t max, const uint8_t *p,
                                       size_t n)
{
	if (n > max || memchr(p, 0, n))
		return OGM_ERR_FRAME;
	memcpy(dst, p, n);
	dst[n] = 0;
	return OGM_OK;
}

/* ---- encoders: write header + payload into buf, return total bytes ---- */
/* buf must hold SIM_ENDPOINT_HEADER + SIM_ENDPOINT_PAYLOAD_MAX bytes
 * (FRAME: SIM_ENDPOINT_HEADER + SIM_ENDPOINT_FRAME_META, pixels follow). */

static inline size_t sim_endpoint_enc_hello(uint8_t *buf,
                                            const struct sim_endpoint_hello *m)
{
	size_t n = sim_endpoint_strlen(m->name, SIM_ENDPOINT_NAME_MAX);
	sim_endpoint_put_header(buf, SIM_ENDPOINT_HELLO, (uint32_t)(8 + n));
	sim_endpoint_put_u32(buf + 8, m->version);
	sim_endpoint_put_u32(buf + 12, m->flags);
	memcpy(buf + 16, m->name, n);
	return SIM_ENDPOINT_HEADER + 8 + n;
}

static inline size_t sim_endpoint_enc_ok(uint8_t *buf, uint32_t request)
{
	sim_endpoint_put_header(buf, SIM_ENDPOINT_OK, 4);
	sim_endpoint_put_u32(buf + 8, request);
	return SIM_ENDPOINT_HEADER + 4;
}

static inline size_t sim_endpoint_enc_error(uint8_t *buf, uint32_t request,
                                            int32_t err, const char *text)
{
	size_t n = text ? sim_endpoint_strlen(text, SIM_ENDPOINT_TEXT_MAX) : 0;
	sim_endpoint_put_header(buf, SIM_ENDPOINT_ERROR, (uint32_t)(8 + n));
	sim_endpoint_put_u32(buf + 8, request);
	sim_endpoint_put_u32(buf + 12, (uint32_t)err);
	if (n)
		memcpy(buf + 16, text, n);
	return SIM_ENDPOINT_HEADER + 8 + n;
}

static inline size_t sim_endpoint_enc_wait(uint8_t *buf, uint64_t until_us)
{
	sim_endpoint_put_header(buf, SIM_ENDPOINT_WAIT, 8);
	sim_endpoint_put_u64(buf + 8, until_us);
	return SIM_ENDPOINT_HEADER + 8;
}

static inline size_t sim_endpoint_enc_now(uint8_t *buf,
                                          const struct sim_endpoint_now *m)
{
	sim_endpoint_put_header(buf, SIM_ENDPOINT_NOW, 20);
	sim_endpoint_put_u64(buf + 8, m->now_us);
	sim_endpoint_put_u64(buf + 16, m->ctrl_us);
	sim_endpoint_put_u32(buf + 24, m->flags);
	return SIM_ENDPOINT_HEADER + 20;
}

static inline size_t sim_endpoint_enc_arm(uint8_t *buf,
                                          const struct sim_endpoint_arm *m)
{
	sim_endpoint_put_header(buf, SIM_ENDPOINT_ARM, 20);
	sim_endpoint_put_u32(buf + 8, m->seq);
	sim_endpoint_put_u32(buf + 12, m->exposure_us);
	sim_endpoint_put_u32(buf + 16, m->mode);
	sim_endpoint_put_u32(buf + 20, m->width);
	sim_endpoint_put_u32(buf + 24, m->height);
	return SIM_ENDPOINT_HEADER + 20;
}

/* Header and metadata only; the caller sends width*height*channels LE u16
 * pixels right after. Returns SIM_ENDPOINT_HEADER + SIM_ENDPOINT_FRAME_META. */
static inline size_t
sim_endpoint_enc_frame_meta(uint8_t *buf, const struct sim_endpoint_frame *m)
{
	size_t px = (size_t)m->width * m->height * m->channels * 2;
	sim_endpoint_put_header(buf, SIM_ENDPOINT_FRAME,
	                        (uint32_t)(SIM_ENDPOINT_FRAME_META + px));
	uint8_t *p = buf + SIM_ENDPOINT_HEADER;
	sim_endpoint_put_u32(p + 0, m->seq);
	sim_endpoint_put_u32(p + 4, m->exposure_us);
	sim_endpoint_put_u64(p + 8, m->trig_start_us);
	sim_endpoint_put_u64(p + 16, m->trig_end_us);
	sim_endpoint_put_u32(p + 24, m->width);
	sim_endpoint_put_u32(p + 28, m->height);
	sim_endpoint_put_u32(p + 32, m->channels);
	sim_endpoint_put_u32(p + 36, m->bit_depth);
	sim_endpoint_put_u32(p + 40, m->frame_no);
	sim_endpoint_put_u32(p + 44, 0);
	return SIM_ENDPOINT_HEADER + SIM_ENDPOINT_FRAME_META;
}

static inline size_t sim_endpoint_enc_empty(uint8_t *buf, uint32_t type)
{
	sim_endpoint_put_header(buf, type, 0);
	return SIM_ENDPOINT_HEADER;
}

static inline size_t
sim_endpoint_enc_camera_info(uint8_t *buf,
                             const struct sim_endpoint_camera_info *m)
{
	uint8_t *p = buf + SIM_ENDPOINT_HEADER;
	size_t n = sim_endpoint_strlen(m->name, SIM_ENDPOINT_NAME_MAX);
	sim_endpoint_put_header(buf, SIM_ENDPOINT_CAMERA_INFO,
	                        SIM_ENDPOINT_CAMERA_INFO_LEN);
	memset(p, 0, 64);
	memcpy(p, m->name, n);
	sim_endpoint_put_f32(p + 64, m->gain_e_per_dn);
	sim_endpoint_put_f32(p + 68, m->read_noise_e);
	sim_endpoint_put_f32(p + 72, m->full_well_e);
	sim_endpoint_put_f32(p + 76, m->dark_current_e_s);
	sim_endpoint_put_u32(p + 80, m->black_level_dn);
	sim_endpoint_put_u32(p + 84, m->bit_depth);
	sim_endpoint_put_u32(p + 88, m->max_width);
	sim_endpoint_put_u32(p + 92, m->max_height);
	sim_endpoint_put_u32(p + 96, m->response);
	sim_endpoint_put_u32(p + 100, m->readout_us);
	sim_endpoint_put_u32(p + 104, m->min_exposure_us);
	sim_endpoint_put_u32(p + 108, m->max_exposure_us);
	return SIM_ENDPOINT_HEADER + SIM_ENDPOINT_CAMERA_INFO_LEN;
}

/* SET_SAMPLE and FAULT: the payload is the text. */
static inline size_t sim_endpoint_enc_text(uint8_t *buf, uint32_t type,
                                           const char *text)
{
	size_t max = type == SIM_ENDPOINT_SET_SAMPLE ? SIM_ENDPOINT_NAME_MAX
	                                             : SIM_ENDPOINT_TEXT_MAX;
	size_t n = sim_endpoint_strlen(text, max);
	sim_endpoint_put_header(buf, type, (uint32_t)n);
	memcpy(buf + SIM_ENDPOINT_HEADER, text, n);
	return SIM_ENDPOINT_HEADER + n;
}

static inline size_t
sim_endpoint_enc_analyzer(uint8_t *buf, const struct sim_endpoint_analyzer *m)
{
	sim_endpoint_put_header(buf, SIM_ENDPOINT_SET_ANALYZER, 8);
	sim_endpoint_put_u32(buf + 8, m->in);
	sim_endpoint_put_u32(buf + 12, (uint32_t)m->angle_mdeg);
	return SIM_ENDPOINT_HEADER + 8;
}

static inline size_t sim_endpoint_enc_plant(uint8_t *buf,
                                            const struct sim_endpoint_plant *m)
{
	uint8_t *p = buf + SIM_ENDPOINT_HEADER;
	sim_endpoint_put_header(buf, SIM_ENDPOINT_PLANT,
	                        SIM_ENDPOINT_PLANT_LEN);
	for (int i = 0; i < SIM_ENDPOINT_NAXES; i++) {
		sim_endpoint_put_u32(p + 4 * i, (uint32_t)m->pos[i]);
		sim_endpoint_put_u32(p + 20 + 4 * i, (uint32_t)m->lost[i]);
		sim_endpoint_put_u32(p + 40 + 4 * i, m->step_edges[i]);
	}
	sim_endpoint_put_u32(p + 60, m->switches);
	sim_endpoint_put_u32(p + 64, m->shutter_open_ppm);
	sim_endpoint_put_u32(p + 68, (uint32_t)m->polarizer_mdeg);
	sim_endpoint_put_u32(p + 72, m->analyzer_in);
	sim_endpoint_put_u32(p + 76, (uint32_t)m->analyzer_mdeg);
	sim_endpoint_put_u32(p + 80, m->estop);
	sim_endpoint_put_u32(p + 84, m->resets);
	sim_endpoint_put_u32(p + 88, m->frames);
	sim_endpoint_put_u32(p + 92, m->frames_dropped);
	sim_endpoint_put_u64(p + 96, m->now_us);
	sim_endpoint_put_u64(p + 104, m->link_rx_bytes);
	sim_endpoint_put_u64(p + 112, m->link_tx_bytes);
	sim_endpoint_put_u32(p + 120, m->faults_active);
	return SIM_ENDPOINT_HEADER + SIM_ENDPOINT_PLANT_LEN;
}

/* ---- decoders: payload p[0..n) (after the header) -> struct ---------- */
/* Each returns OGM_OK, or OGM_ERR_FRAME when n does not fit the type. */

static inline int sim_endpoint_dec_hello(struct sim_endpoint_hello *m,
                                         const uint8_t *p, size_t n)
{
	if (n < 8)
		return OGM_ERR_FRAME;
	m->version = sim_endpoint_get_u32(p);
	m->flags = sim_endpoint_get_u32(p + 4);
	return sim_endpoint_get_str(m->name, SIM_ENDPOINT_NAME_MAX, p + 8,
	                            n - 8);
}

static inline int sim_endpoint_dec_ok(uint32_t *request, const uint8_t *p,
                                      size_t n)
{
	if (n != 4)
		return OGM_ERR_FRAME;
	*request = sim_endpoint_get_u32(p);
	return OGM_OK;
}

static inline int sim_endpoint_dec_error(struct sim_endpoint_error *m,
                                         const uint8_t *p, size_t n)
{
	if (n < 8)
		return OGM_ERR_FRAME;
	m->request = sim_endpoint_get_u32(p);
	m->err = (int32_t)sim_endpoint_get_u32(p + 4);
	return sim_endpoint_get_str(m->text, SIM_ENDPOINT_TEXT_MAX, p + 8,
	                            n - 8);
}

static inline int sim_endpoint_dec_wait(uint64_t *until_us, const uint8_t *p,
                                        size_t n)
{
	if (n != 8)
		return OGM_ERR_FRAME;
	*until_us = sim_endpoint_get_u64(p);
	return *until_us > SIM_ENDPOINT_TIME_MAX ? OGM_ERR_RANGE : OGM_OK;
}

static inline int sim_endpoint_dec_now(struct sim_endpoint_now *m,
                                       const uint8_t *p, size_t n)
{
	if (n != 20)
		return OGM_ERR_FRAME;
	m->now_us = sim_endpoint_get_u64(p);
	m->ctrl_us = sim_endpoint_get_u64(p + 8);
	m->flags = sim_endpoint_get_u32(p + 16);
	return OGM_OK;
}

static inline int sim_endpoint_dec_arm(struct sim_endpoint_arm *m,
                                       const uint8_t *p, size_t n)
{
	if (n != 20)
		return OGM_ERR_FRAME;
	m->seq = sim_endpoint_get_u32(p);
	m->exposure_us = sim_endpoint_get_u32(p + 4);
	m->mode = sim_endpoint_get_u32(p + 8);
	m->width = sim_endpoint_get_u32(p + 12);
	m->height = sim_endpoint_get_u32(p + 16);
	return OGM_OK;
}

/* Checks that n is exactly the metadata plus the pixels it announces. */
static inline int sim_endpoint_dec_frame(struct sim_endpoint_frame *m,
                                         const uint8_t *p, size_t n)
{
	if (n < SIM_ENDPOINT_FRAME_META)
		return OGM_ERR_FRAME;
	m->seq = sim_endpoint_get_u32(p);
	m->exposure_us = sim_endpoint_get_u32(p + 4);
	m->trig_start_us = sim_endpoint_get_u64(p + 8);
	m->trig_end_us = sim_endpoint_get_u64(p + 16);
	m->width = sim_endpoint_get_u32(p + 24);
	m->height = sim_endpoint_get_u32(p + 28);
	m->channels = sim_endpoint_get_u32(p + 32);
	m->bit_depth = sim_endpoint_get_u32(p + 36);
	m->frame_no = sim_endpoint_get_u32(p + 40);
	m->pixels = p + SIM_ENDPOINT_FRAME_META;
	if (m->width == 0 || m->height == 0 ||
	    m->width > SIM_ENDPOINT_FRAME_DIM_MAX ||
	    m->height > SIM_ENDPOINT_FRAME_DIM_MAX || m->channels != 3 ||
	    n != SIM_ENDPOINT_FRAME_META +
	                    (size_t)m->width * m->height * m->channels * 2)
		return OGM_ERR_FRAME;
	return OGM_OK;
}

/* Pixel i (0-based, channel-interleaved) of a decoded frame. */
static inline uint16_t sim_endpoint_frame_px(const struct sim_endpoint_frame *m,
                                             size_t i)
{
	return (uint16_t)(m->pixels[2 * i] | m->pixels[2 * i + 1] << 8);
}

static inline int
sim_endpoint_dec_camera_info(struct sim_endpoint_camera_info *m,
                             const uint8_t *p, size_t n)
{
	if (n != SIM_ENDPOINT_CAMERA_INFO_LEN || !memchr(p, 0, 64))
		return OGM_ERR_FRAME;
	memcpy(m->name, p, SIM_ENDPOINT_NAME_MAX);
	m->name[SIM_ENDPOINT_NAME_MAX] = 0;
	m->gain_e_per_dn = sim_endpoint_get_f32(p + 64);
	m->read_noise_e = sim_endpoint_get_f32(p + 68);
	m->full_well_e = sim_endpoint_get_f32(p + 72);
	m->dark_current_e_s = sim_endpoint_get_f32(p + 76);
	m->black_level_dn = sim_endpoint_get_u32(p + 80);
	m->bit_depth = sim_endpoint_get_u32(p + 84);
	m->max_width = sim_endpoint_get_u32(p + 88);
	m->max_height = sim_endpoint_get_u32(p + 92);
	m->response = sim_endpoint_get_u32(p + 96);
	m->readout_us = sim_endpoint_get_u32(p + 100);
	m->min_exposure_us = sim_endpoint_get_u32(p + 104);
	m->max_exposure_us = sim_endpoint_get_u32(p + 108);
	return OGM_OK;
}

static inline int sim_endpoint_dec_analyzer(struct sim_endpoint_analyzer *m,
                                            const uint8_t *p, size_t n)
{
	if (n != 8)
		return OGM_ERR_FRAME;
	m->in = sim_endpoint_get_u32(p);
	m->angle_mdeg = (int32_t)sim_endpoint_get_u32(p + 4);
	return OGM_OK;
}

static inline int sim_endpoint_dec_plant(struct sim_endpoint_plant *m,
                                         const uint8_t *p, size_t n)
{
	if (n != SIM_ENDPOINT_PLANT_LEN)
		return OGM_ERR_FRAME;
	for (int i = 0; i < SIM_ENDPOINT_NAXES; i++) {
		m->pos[i] = (int32_t)sim_endpoint_get_u32(p + 4 * i);
		m->lost[i] = (int32_t)sim_endpoint_get_u32(p + 20 + 4 * i);
		m->step_edges[i] = sim_endpoint_get_u32(p + 40 + 4 * i);
	}
	m->switches = sim_endpoint_get_u32(p + 60);
	m->shutter_open_ppm = sim_endpoint_get_u32(p + 64);
	m->polarizer_mdeg = (int32_t)sim_endpoint_get_u32(p + 68);
	m->analyzer_in = sim_endpoint_get_u32(p + 72);
	m->analyzer_mdeg = (int32_t)sim_endpoint_get_u32(p + 76);
	m->estop = sim_endpoint_get_u32(p + 80);
	m->resets = sim_endpoint_get_u32(p + 84);
	m->frames = sim_endpoint_get_u32(p + 88);
	m->frames_dropped = sim_endpoint_get_u32(p + 92);
	m->now_us = sim_endpoint_get_u64(p + 96);
	m->link_rx_bytes = sim_endpoint_get_u64(p + 104);
	m->link_tx_bytes = sim_endpoint_get_u64(p + 112);
	m->faults_active = sim_endpoint_get_u32(p + 120);
	return OGM_OK;
}

/* Name of a message type ("WAIT"), for logs; "?" when unknown. */
static inline const char *sim_endpoint_type_name(uint32_t type)
{
	switch (type) {
	case SIM_ENDPOINT_HELLO:
		return "HELLO";
	case SIM_ENDPOINT_OK:
		return "OK";
	case SIM_ENDPOINT_ERROR:
		return "ERROR";
	case SIM_ENDPOINT_WAIT:
		return "WAIT";
	case SIM_ENDPOINT_NOW:
		return "NOW";
	case SIM_ENDPOINT_ARM:
		return "ARM";
	case SIM_ENDPOINT_FRAME:
		return "FRAME";
	case SIM_ENDPOINT_CAMERA_INFO_GET:
		return "CAMERA_INFO_GET";
	case SIM_ENDPOINT_CAMERA_INFO:
		return "CAMERA_INFO";
	case SIM_ENDPOINT_DISARM:
		return "DISARM";
	case SIM_ENDPOINT_SET_SAMPLE:
		return "SET_SAMPLE";
	case SIM_ENDPOINT_SET_ANALYZER:
		return "SET_ANALYZER";
	case SIM_ENDPOINT_FAULT:
		return "FAULT";
	case SIM_ENDPOINT_PLANT_GET:
		return "PLANT_GET";
	case SIM_ENDPOINT_PLANT:
		return "PLANT";
	default:
		return "?";
	}
}

#endif /* SIM_ENDPOINT_H */
