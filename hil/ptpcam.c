/* ptpcam.c - a generic PTP camera on the simulated rig (ptpcam.h)
 *
 * The operations, datasets, properties and exposures; the containers
 * they travel in are the transport's (ptpip.c, ptpusb.c).
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <jpeglib.h>

#include "common/text.h" // ogm_text_fprintf
#include "camctl.h"
#include "common/errmsg.h" // ogm_errmsg_set
#include "dng.h"
#include "ogm_err.h"
#include "ptpcam.h"
#include "simrig.h"

/* PTP operation, response, event, property and format codes used here */
enum {
	OC_GET_DEVICE_INFO = 0x1001,
	OC_OPEN_SESSION = 0x1002,
	OC_CLOSE_SESSION = 0x1003,
	OC_GET_STORAGE_IDS = 0x1004,
	OC_GET_STORAGE_INFO = 0x1005,
	OC_GET_NUM_OBJECTS = 0x1006,
	OC_GET_OBJECT_HANDLES = 0x1007,
	OC_GET_OBJECT_INFO = 0x1008,
	OC_GET_OBJECT = 0x1009,
	OC_DELETE_OBJECT = 0x100B,
	OC_INITIATE_CAPTURE = 0x100E,
	OC_GET_PROP_DESC = 0x1014,
	OC_GET_PROP_VALUE = 0x1015,
	OC_SET_PROP_VALUE = 0x1016,
	RC_OK = 0x2001,
	RC_GENERAL_ERROR = 0x2002,
	RC_SESSION_NOT_OPEN = 0x2003,
	RC_OP_NOT_SUPPORTED = 0x2005,
	RC_INVALID_STORAGE = 0x2008,
	RC_INVALID_HANDLE = 0x2009,
	RC_PROP_NOT_SUPPORTED = 0x200A,
	RC_STORE_FULL = 0x200C,
	RC_DEVICE_BUSY = 0x2019,
	RC_INVALID_PROP_VALUE = 0x201C,
	RC_SESSION_ALREADY_OPEN = 0x201E,
	EC_OBJECT_ADDED = 0x4002,
	EC_CAPTURE_COMPLETE = 0x400D,
	DPC_FNUMBER = 0x5007,
	DPC_EXPOSURE_TIME = 0x500D,
	DPC_EXPOSURE_PROGRAM = 0x500E,
	DPC_EXPOSURE_INDEX = 0x500F,
	OFC_EXIF_JPEG = 0x3801,
	OFC_DNG = 0x3811,
	DT_UINT16 = 0x0004,
	DT_UINT32 = 0x0006,
};

#define STORAGE_ID 0x00010001u
#define SEQ_TAG 0xE0000000u /* ARM seqs of this camera (host's are small) */
#define OBJECTS_MAX 64

/* The speeds, in 1/10000 s: nominal 1/3 stops, 1/2000 s .. 30 s. */
static const uint32_t speeds[] = {
        5,      6,      8,      10,    12,    16,    20,    25,     31,
        40,     50,     62,     80,    100,   125,   167,   200,    250,
        333,    400,    500,    667,   769,   1000,  1250,  1667,   2000,
        2500,   3000,   4000,   5000,  6000,  8000,  10000, 13000,  16000,
        20000,  25000,  32000,  40000, 50000, 60000, 80000, 100000, 130000,
        150000, 200000, 250000, 300000};
static const uint16_t isos[] = {100, 200, 400, 800, 1600};
static const uint16_t fnumbers[] = {280, 400, 560, 800, 1100, 1600};
static const uint16_t programs[] = {1, 2, 3, 4}; /* M, P, A, S */

struct object {
	uint32_t handle; /* 0 = free slot */
	uint16_t format;
	uint8_t *data;
	size_t len;
	uint32_t width, height; /* image size (sites for a DNG) */
	uint64_t t_us;          /* rig time of the exposure's end */
	char name[16];
};

struct ptpcam {
	struct simrig *rig;
	struct camctl *cam;
	struct ptpcam_opts o;
	uint32_t width, height; /* frame size, superpixels */
	struct ptpcam_wire w;   /* the transport */
	int session;
	uint32_t exposure, program; /* property values */
	uint16_t iso, fnumber;
	uint32_t next_handle, next_seq;
	int armed;            /* our ARM is queued in camctl */
	uint32_t arm_seq;     /* its seq */
	int sw_pending;       /* a software release is exposing */
	unsigned captures;    /* InitiateCaptures accepted */
	unsigned frames_made; /* objects made (either release) */
	struct object obj[OBJECTS_MAX];
};

/* ---- little-endian buffers ---- */

static void put8(struct simrig_buf *b, uint8_t v)
{
	simrig_buf_put(b, &v, 1);
}

void ptpcam_put16(struct simrig_buf *b, uint32_t v)
{
	uint8_t x[2] = {(uint8_t)v, (uint8_t)(v >> 8)};
	simrig_buf_put(b, x, 2);
}

void ptpcam_put32(struct simrig_buf *b, uint32_t v)
{
	uint8_t x[4] = {(uint8_t)v, (uint8_t)(v >> 8), (uint8_t)(v >> 16),
	                (uint8_t)(v >> 24)};
	simrig_buf_put(b, x, 4);
}

static void put64(struct simrig_buf *b, uint64_t v)
{
	ptpcam_put32(b, (uint32_t)v);
	ptpcam_put32(b, (uint32_t)(v >> 32));
}

/* A PTP string: u8 count of UTF-16 units including the NUL, then them. */
static void put_str(struct simrig_buf *b, const char *s)
{
	size_t n = strlen(s);
	put8(b, (uint8_t)(n ? n + 1 : 0));
	for (size_t i = 0; n && i <= n; i++)
		ptpcam_put16(b, (uint8_t)s[i]);
}

static void put_arr16(struct simrig_buf *b, const uint16_t *v, size_t n)
{
	ptpcam_put32(b, (uint32_t)n);
	for (size_t i = 0; i < n; i++)
		ptpcam_put16(b, v[i]);
}

uint32_t ptpcam_get16(const uint8_t *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8;
}

uint32_t ptpcam_get32(const uint8_t *p)
{
	return ptpcam_get16(p) | ptpcam_get16(p + 2) << 16;
}

/* ---- to the transport ---- */

static void response(struct ptpcam *p, uint16_t code, uint32_t tid,
                     const uint32_t *params, int np)
{
	p->w.response(p->w.ctx, code, tid, params, np);
}

static void data_in(struct ptpcam *p, uint16_t code, uint32_t tid,
                    const uint8_t *d, size_t n)
{
	p->w.data(p->w.ctx, code, tid, d, n);
}

static void event(struct ptpcam *p, uint16_t code, uint32_t param)
{
	p->w.event(p->w.ctx, code, param);
}

/* ---- datasets ---- */

static void device_info(struct ptpcam *p, struct simrig_buf *b)
{
	static const uint16_t ops[] = {
	        OC_GET_DEVICE_INFO,    OC_OPEN_SESSION,     OC_CLOSE_SESSION,
	        OC_GET_STORAGE_IDS,    OC_GET_STORAGE_INFO, OC_GET_NUM_OBJECTS,
	        OC_GET_OBJECT_HANDLES, OC_GET_OBJECT_INFO,  OC_GET_OBJECT,
	        OC_DELETE_OBJECT,      OC_INITIATE_CAPTURE, OC_GET_PROP_DESC,
	        OC_GET_PROP_VALUE,     OC_SET_PROP_VALUE};
	static const uint16_t evs[] = {EC_OBJECT_ADDED, EC_CAPTURE_COMPLETE};
	static const uint16_t props[] = {DPC_FNUMBER, DPC_EXPOSURE_TIME,
	                                 DPC_EXPOSURE_PROGRAM,
	                                 DPC_EXPOSURE_INDEX};
	uint16_t fmt = p->o.jpeg_only ? OFC_EXIF_JPEG : OFC_DNG;

	ptpcam_put16(b, 100); /* PTP 1.00 */
	ptpcam_put32(b, 0);   /* no vendor extension: the generic path */
	ptpcam_put16(b, 0);
	put_str(b, "");
	ptpcam_put16(b, 0); /* functional mode: standard */
	put_arr16(b, ops, sizeof(ops) / sizeof(ops[0]));
	put_arr16(b, evs, sizeof(evs) / sizeof(evs[0]));
	put_arr16(b, props, sizeof(props) / sizeof(props[0]));
	put_arr16(b, &fmt, 1); /* capture formats */
	put_arr16(b, &fmt, 1); /* image formats */
	put_str(b, "OGM");
	put_str(b, p->o.jpeg_only ? "ogm-sim PTP camera (JPEG)"
	                          : "ogm-sim PTP camera");
	put_str(b, "1.0");
	put_str(b, "SIMPTP0001");
}

static size_t n_objects(const struct ptpcam *p)
{
	size_t n = 0;
	for (size_t i = 0; i < OBJECTS_MAX; i++)
		n += p->obj[i].handle != 0;
	return n;
}

static void storage_info(struct ptpcam *p, struct simrig_buf *b)
{
	uint64_t cap = 1ull << 32;
	uint64_t used = 0;

	for (size_t i = 0; i < OBJECTS_MAX; i++)
		used += p->obj[i].handle ? p->obj[i].len : 0;
	ptpcam_put16(b, 4); /* removable RAM (a memory card) */
	ptpcam_put16(b, 2); /* generic hierarchical */
	ptpcam_put16(b, 0); /* read-write */
	put64(b, cap);
	put64(b, cap - used);
	ptpcam_put32(b, (uint32_t)(OBJECTS_MAX - n_objects(p)));
	put_str(b, "SD");
	put_str(b, "OGM-SIM");
}

static struct object *find_object(struct ptpcam *p, uint32_t h)
{
	for (size_t i = 0; h && i < OBJECTS_MAX; i++)
		if (p->obj[i].handle == h)
			return &p->obj[i];
	return NULL;
}

static void object_info(const struct object *o, struct simrig_buf *b)
{
	char date[32];
	time_t t = (time_t)(946684800 + o->t_us / 1000000); /* 2000-01-01 + */
	struct tm tm;

	gmtime_r(&t, &tm);
	strftime(date, sizeof(date), "%Y%m%dT%H%M%S", &tm);
	ptpcam_put32(b, STORAGE_ID);
	ptpcam_put16(b, o->format);
	ptpcam_put16(b, 0); /* no protection */
	ptpcam_put32(b, (uint32_t)o->len);
	ptpcam_put16(b, 0); /* no thumbnail */
	ptpcam_put32(b, 0);
	ptpcam_put32(b, 0);
	ptpcam_put32(b, 0);
	ptpcam_put32(b, o->width);
	ptpcam_put32(b, o->height);
	ptpcam_put32(b, o->format == OFC_DNG ? 16 : 24);
	ptpcam_put32(b, 0); /* parent: the root */
	ptpcam_put16(b, 0); /* no association */
	ptpcam_put32(b, 0);
	ptpcam_put32(b, 0);
	put_str(b, o->name);
	put_str(b, date);
	put_str(b, date);
	put_str(b, "");
}

/* DevicePropDesc of an enumerated property. */
static void prop_desc(struct simrig_buf *b, uint16_t code, uint16_t type,
                      uint32_t def, uint32_t cur, const void *vals, size_t n)
{
	ptpcam_put16(b, code);
	ptpcam_put16(b, type);
	put8(b, 1); /* GetSet: settable */
	if (type == DT_UINT32) {
		ptpcam_put32(b, def);
		ptpcam_put32(b, cur);
	} else {
		ptpcam_put16(b, def);
		ptpcam_put16(b, cur);
	}
	put8(b, 2); /* form: enumeration */
	ptpcam_put16(b, (uint32_t)n);
	for (size_t i = 0; i < n; i++) {
		if (type == DT_UINT32)
			ptpcam_put32(b, ((const uint32_t *)vals)[i]);
		else
			ptpcam_put16(b, ((const uint16_t *)vals)[i]);
	}
}

/* Fill b with the property's desc (desc = 1) or value; 0 or an RC. */
static uint16_t property(struct ptpcam *p, uint32_t code, int desc,
                         struct simrig_buf *b)
{
#define N_(a) (sizeof(a) / sizeof(a[0]))
	switch (code) {
	case DPC_EXPOSURE_TIME:
		if (desc)
			prop_desc(b, DPC_EXPOSURE_TIME, DT_UINT32, 200,
			          p->exposure, speeds, N_(speeds));
		else
			ptpcam_put32(b, p->exposure);
		return 0;
	case DPC_EXPOSURE_INDEX:
		if (desc)
			prop_desc(b, DPC_EXPOSURE_INDEX, DT_UINT16, 100, p->iso,
			          isos, N_(isos));
		else
			ptpcam_put16(b, p->iso);
		return 0;
	case DPC_FNUMBER:
		if (desc)
			prop_desc(b, DPC_FNUMBER, DT_UINT16, 800, p->fnumber,
			          fnumbers, N_(fnumbers));
		else
			ptpcam_put16(b, p->fnumber);
		return 0;
	case DPC_EXPOSURE_PROGRAM:
		if (desc)
			prop_desc(b, DPC_EXPOSURE_PROGRAM, DT_UINT16, 1,
			          p->program, programs, N_(programs));
		else
			ptpcam_put16(b, p->program);
		return 0;
	default:
		return RC_PROP_NOT_SUPPORTED;
	}
}

static int in_list32(const uint32_t *v, size_t n, uint32_t x)
{
	for (size_t i = 0; i < n; i++)
		if (v[i] == x)
			return 1;
	return 0;
}

static int in_list16(const uint16_t *v, size_t n, uint32_t x)
{
	for (size_t i = 0; i < n; i++)
		if (v[i] == x)
			return 1;
	return 0;
}

static void rearm(struct ptpcam *p);

static uint16_t set_property(struct ptpcam *p, uint32_t code, const uint8_t *d,
                             size_t n)
{
	uint32_t v = n >= 4   ? ptpcam_get32(d)
	             : n >= 2 ? ptpcam_get16(d)
	                      : 0xffffffffu;

	switch (code) {
	case DPC_EXPOSURE_TIME:
		if (n != 4 || !in_list32(speeds, N_(speeds), v))
			return RC_INVALID_PROP_VALUE;
		if (v != p->exposure) {
			p->exposure = v;
			rearm(p); /* the queued ARM had the old speed */
		}
		return RC_OK;
	case DPC_EXPOSURE_INDEX:
		if (n != 2 || !in_list16(isos, N_(isos), v))
			return RC_INVALID_PROP_VALUE;
		p->iso = (uint16_t)v;
		return RC_OK;
	case DPC_FNUMBER:
		if (n != 2 || !in_list16(fnumbers, N_(fnumbers), v))
			return RC_INVALID_PROP_VALUE;
		p->fnumber = (uint16_t)v;
		return RC_OK;
	case DPC_EXPOSURE_PROGRAM:
		if (n != 2 || !in_list16(programs, N_(programs), v))
			return RC_INVALID_PROP_VALUE;
		p->program = v;
		return RC_OK;
	default:
		return RC_PROP_NOT_SUPPORTED;
	}
#undef N_
}

/* ---- exposures ---- */

/* Keep exactly one ARM of ours queued at the current speed while a
 * session is open, so the trigger pin (external release) finds it. */
static void rearm(struct ptpcam *p)
{
	struct sim_endpoint_arm a = {0};

	if (p->armed) {
		camctl_disarm(p->cam);
		p->armed = 0;
	}
	if (!p->session)
		return;
	a.seq = SEQ_TAG | (p->next_seq++ & 0x0fffffffu);
	a.exposure_us = p->exposure * 100u;
	a.mode = SIM_ENDPOINT_TRIG_PULSE;
	a.width = p->width;
	a.height = p->height;
	if (camctl_arm(p->cam, &a) == OGM_OK) {
		p->armed = 1;
		p->arm_seq = a.seq;
	}
}

void ptpcam_host_left(struct ptpcam *p)
{
	p->session = 0;
	p->sw_pending = 0;
	rearm(p); /* disarms */
}

/* InitiateCapture: release the shutter now, on the rig's clock. */
static uint16_t initiate_capture(struct ptpcam *p)
{
	uint64_t now = simrig_now_us(p->rig);
	struct sim_endpoint_arm cur;
	uint32_t e;
	uint64_t start;

	if (p->o.busy) {
		p->o.busy--;
		return RC_DEVICE_BUSY;
	}
	if (n_objects(p) == OBJECTS_MAX)
		return RC_STORE_FULL;
	if (p->sw_pending || camctl_exposure(p->cam, &cur, &e, &start))
		return RC_DEVICE_BUSY;
	p->captures++;
	if (!p->armed || !camctl_armed(p->cam))
		rearm(p);
	if (!p->armed)
		return RC_GENERAL_ERROR;
	/* a release button: the same edge the remote-release cable gives */
	camctl_trigger(p->cam, 1, now);
	camctl_trigger(p->cam, 0, now);
	p->armed = 0; /* taken by the exposure */
	p->sw_pending = 1;
	return RC_OK;
}

/* ---- frames to files ---- */

/* 8-bit codes through the camera's gamma-2.2 picture style, as JPEG. */
static int encode_jpeg(const struct sim_endpoint_frame *f, double black,
                       double white, uint8_t **out, size_t *len)
{
	struct jpeg_compress_struct cj;
	struct jpeg_error_mgr jerr;
	unsigned long n = 0;
	uint8_t *row = malloc((size_t)f->width * 3);

	if (!row)
		return OGM_ERR_NOMEM;
	*out = NULL;
	cj.err = jpeg_std_error(&jerr);
	jpeg_create_compress(&cj);
	jpeg_mem_dest(&cj, out, &n);
	cj.image_width = f->width;
	cj.image_height = f->height;
	cj.input_components = 3;
	cj.in_color_space = JCS_RGB;
	jpeg_set_defaults(&cj);
	jpeg_set_quality(&cj, 95, TRUE);
	jpeg_start_compress(&cj, TRUE);
	for (uint32_t y = 0; y < f->height; y++) {
		for (uint32_t i = 0; i < f->width * 3; i++) {
			double x = (sim_endpoint_frame_px(
			                    f, (size_t)y * f->width * 3 + i) -
			            black) /
			           (white - black);
			x = x < 0 ? 0 : x > 1 ? 1 : x;
			row[i] = (uint8_t)lround(255 * pow(x, 1 / 2.2));
		}
		JSAMPROW r = row;
		jpeg_write_scanlines(&cj, &r, 1);
	}
	jpeg_finish_compress(&cj);
	jpeg_destroy_compress(&cj);
	free(row);
	*len = n;
	return OGM_OK;
}

/* RGB superpixels -> RGGB sites, the green in both of a cell's greens. */
static int encode_dng(const struct sim_endpoint_frame *f, double black,
                      uint32_t white, uint8_t **out, size_t *len)
{
	uint32_t w = 2 * f->width, h = 2 * f->height;
	uint16_t *cfa = malloc((size_t)w * h * sizeof(uint16_t));
	struct dng_image im = {.width = w,
	                       .height = h,
	                       .cfa = cfa,
	                       .order = 0,
	                       .bits = f->bit_depth,
	                       .white_level = white,
	                       .black = {black, black, black, black},
	                       .model = "ogm-sim PTP camera",
	                       .exposure_s = f->exposure_us / 1e6};
	char msg[128];
	int err;

	if (!cfa)
		return OGM_ERR_NOMEM;
	for (uint32_t y = 0; y < f->height; y++)
		for (uint32_t x = 0; x < f->width; x++) {
			size_t s = ((size_t)y * f->width + x) * 3;
			uint16_t *c0 = cfa + (size_t)(2 * y) * w + 2 * x;
			c0[0] = sim_endpoint_frame_px(f, s);
			c0[1] = c0[w] = sim_endpoint_frame_px(f, s + 1);
			c0[w + 1] = sim_endpoint_frame_px(f, s + 2);
		}
	err = dng_encode(&im, out, len, msg, sizeof(msg));
	free(cfa);
	return err;
}

/* The drop fault: the cable is pulled (the transport's way), the
 * exposure lost with it. */
static void unplug(struct ptpcam *p)
{
	fprintf(stderr,
	        "ogm-sim: ptp camera: unplugged at exposure %u (fault)\n",
	        p->frames_made);
	p->w.unplug(p->w.ctx);
}

static void add_object(struct ptpcam *p, const struct sim_endpoint_frame *f)
{
	struct sim_endpoint_camera_info ci;
	struct object *o = NULL;
	double white;
	int err;

	if (p->o.drop_at && p->frames_made + 1 == p->o.drop_at) {
		p->frames_made++;
		unplug(p); /* the exposure is lost with the cable */
		return;
	}
	for (size_t i = 0; i < OBJECTS_MAX && !o; i++)
		if (!p->obj[i].handle)
			o = &p->obj[i];
	if (!o) {
		ogm_text_fprintf(
		        stderr, "ogm-sim: ptp camera: card full, frame lost\n");
		return;
	}
	camctl_info(p->cam, &ci);
	/* the full well clips before the ADC: that is the white level */
	white = floor(ci.full_well_e / ci.gain_e_per_dn + ci.black_level_dn);
	if (white > (double)((1u << f->bit_depth) - 1))
		white = (double)((1u << f->bit_depth) - 1);
	o->format = p->o.jpeg_only ? OFC_EXIF_JPEG : OFC_DNG;
	err = p->o.jpeg_only ? encode_jpeg(f, ci.black_level_dn, white,
	                                   &o->data, &o->len)
	                     : encode_dng(f, ci.black_level_dn, (uint32_t)white,
	                                  &o->data, &o->len);
	if (err) {
		ogm_text_fprintf(stderr,
		                 "ogm-sim: ptp camera: encoding failed: %s\n",
		                 ogm_strerror(err));
		return;
	}
	o->handle = ++p->next_handle;
	o->width = p->o.jpeg_only ? f->width : 2 * f->width;
	o->height = p->o.jpeg_only ? f->height : 2 * f->height;
	o->t_us = simrig_now_us(p->rig);
	snprintf(o->name, sizeof(o->name), "OGM_%04u.%s", o->handle % 10000,
	         p->o.jpeg_only ? "JPG" : "DNG");
	p->frames_made++;
	if (p->o.corrupt_at && p->frames_made == p->o.corrupt_at)
		o->len /= 3; /* a transfer cut short on the card */
	event(p, EC_OBJECT_ADDED, o->handle);
	event(p, EC_CAPTURE_COMPLETE, 0);
}

void ptpcam_take_frames(struct ptpcam *p, struct simrig_buf *frames)
{
	size_t off = 0;

	while (off + SIM_ENDPOINT_HEADER <= frames->len) {
		const uint8_t *m = frames->data + off;
		uint32_t type = sim_endpoint_get_u32(m);
		size_t n = SIM_ENDPOINT_HEADER + sim_endpoint_get_u32(m + 4);
		struct sim_endpoint_frame f;

		if (off + n > frames->len)
			break;
		if (type != SIM_ENDPOINT_FRAME ||
		    sim_endpoint_dec_frame(&f, m + SIM_ENDPOINT_HEADER,
		                           n - SIM_ENDPOINT_HEADER) ||
		    (f.seq & 0xf0000000u) != SEQ_TAG) {
			off += n;
			continue;
		}
		if (p->session)
			add_object(p, &f);
		memmove(frames->data + off, frames->data + off + n,
		        frames->len - off - n);
		frames->len -= n;
		p->sw_pending = 0;
		p->armed = 0;
		rearm(p);
	}
	ptpcam_flush(p);
}

/* ---- operations ---- */

static void get_object_handles(struct ptpcam *p, uint32_t tid,
                               const uint32_t *par)
{
	struct simrig_buf b = {0};
	uint32_t n = 0;

	if (par[0] != 0xffffffffu && par[0] != STORAGE_ID) {
		response(p, RC_INVALID_STORAGE, tid, NULL, 0);
		return;
	}
	ptpcam_put32(&b, 0);
	for (size_t i = 0; i < OBJECTS_MAX; i++)
		if (p->obj[i].handle &&
		    (!par[1] || par[1] == p->obj[i].format)) {
			ptpcam_put32(&b, p->obj[i].handle);
			n++;
		}
	b.data[0] = (uint8_t)n; /* count (OBJECTS_MAX < 256) */
	data_in(p, OC_GET_OBJECT_HANDLES, tid, b.data, b.len);
	response(p, RC_OK, tid, NULL, 0);
	simrig_buf_free(&b);
}

static void delete_object(struct ptpcam *p, uint32_t tid, uint32_t h)
{
	struct object *o = find_object(p, h);

	if (h == 0xffffffffu) { /* all */
		for (size_t i = 0; i < OBJECTS_MAX; i++) {
			free(p->obj[i].data);
			memset(&p->obj[i], 0, sizeof(p->obj[i]));
		}
	} else if (!o) {
		response(p, RC_INVALID_HANDLE, tid, NULL, 0);
		return;
	} else {
		free(o->data);
		memset(o, 0, sizeof(*o));
	}
	response(p, RC_OK, tid, NULL, 0);
}

/* Operations that answer with a dataset (data-in phase). */
static int dataset_op(struct ptpcam *p, uint16_t code, uint32_t tid,
                      const uint32_t *par)
{
	struct simrig_buf b = {0};
	struct object *o;
	uint16_t rc = RC_OK;

	switch (code) {
	case OC_GET_DEVICE_INFO:
		device_info(p, &b);
		break;
	case OC_GET_STORAGE_IDS:
		ptpcam_put32(&b, 1);
		ptpcam_put32(&b, STORAGE_ID);
		break;
	case OC_GET_STORAGE_INFO:
		if (par[0] != STORAGE_ID)
			rc = RC_INVALID_STORAGE;
		else
			storage_info(p, &b);
		break;
	case OC_GET_OBJECT_INFO:
	case OC_GET_OBJECT:
		o = find_object(p, par[0]);
		if (!o)
			rc = RC_INVALID_HANDLE;
		else if (code == OC_GET_OBJECT_INFO)
			object_info(o, &b);
		else
			simrig_buf_put(&b, o->data, o->len);
		break;
	case OC_GET_PROP_DESC:
	case OC_GET_PROP_VALUE:
		rc = property(p, par[0], code == OC_GET_PROP_DESC, &b);
		if (!rc)
			rc = RC_OK;
		break;
	default:
		simrig_buf_free(&b);
		return 0;
	}
	if (rc == RC_OK)
		data_in(p, code, tid, b.data, b.len);
	response(p, rc, tid, NULL, 0);
	simrig_buf_free(&b);
	return 1;
}

void ptpcam_command(struct ptpcam *p, uint16_t code, uint32_t tid,
                    const uint32_t par[5])
{
	uint16_t rc;

	if (code != OC_GET_DEVICE_INFO && code != OC_OPEN_SESSION &&
	    !p->session) {
		response(p, RC_SESSION_NOT_OPEN, tid, NULL, 0);
		return;
	}
	if (dataset_op(p, code, tid, par))
		return;
	switch (code) {
	case OC_OPEN_SESSION:
		rc = p->session ? RC_SESSION_ALREADY_OPEN : RC_OK;
		p->session = 1;
		rearm(p);
		response(p, rc, tid, NULL, 0);
		return;
	case OC_CLOSE_SESSION:
		p->session = 0;
		rearm(p);
		response(p, RC_OK, tid, NULL, 0);
		return;
	case OC_GET_NUM_OBJECTS: {
		uint32_t n = (uint32_t)n_objects(p);
		response(p, RC_OK, tid, &n, 1);
		return;
	}
	case OC_GET_OBJECT_HANDLES:
		get_object_handles(p, tid, par);
		return;
	case OC_DELETE_OBJECT:
		delete_object(p, tid, par[0]);
		return;
	case OC_INITIATE_CAPTURE:
		rc = initiate_capture(p);
		response(p, rc, tid, NULL, 0);
		return;
	default:
		response(p, RC_OP_NOT_SUPPORTED, tid, NULL, 0);
	}
}

int ptpcam_has_data_out(uint16_t code)
{
	return code == OC_SET_PROP_VALUE;
}

void ptpcam_data_out(struct ptpcam *p, uint16_t code, uint32_t tid, uint32_t p1,
                     const uint8_t *d, size_t n)
{
	uint16_t rc;

	if (!p->session)
		rc = RC_SESSION_NOT_OPEN;
	else if (code == OC_SET_PROP_VALUE)
		rc = set_property(p, p1, d, n);
	else
		rc = RC_OP_NOT_SUPPORTED;
	response(p, rc, tid, NULL, 0);
}

/* ---- the transport ---- */

int ptpcam_pollfds(struct ptpcam *p, struct pollfd *fds, int max)
{
	return p->w.pollfds(p->w.ctx, fds, max);
}

void ptpcam_handle(struct ptpcam *p, const struct pollfd *fds, int n)
{
	p->w.handle(p->w.ctx, fds, n);
}

void ptpcam_flush(struct ptpcam *p)
{
	p->w.flush(p->w.ctx);
}

int ptpcam_exposing(const struct ptpcam *p, uint64_t *until_us)
{
	if (!p->sw_pending)
		return 0;
	*until_us = camctl_next_event_us(p->cam);
	return *until_us != UINT64_MAX;
}

int ptpcam_fault_option(struct ptpcam_opts *o, const char *arg)
{
	const char *colon = strchr(arg, ':');
	char *end;
	unsigned long n;

	if (!colon)
		return OGM_ERR_INVAL;
	errno = 0;
	n = strtoul(colon + 1, &end, 10);
	if (*end || errno || n < 1 || n > 1000000)
		return OGM_ERR_INVAL;
	if (!strncmp(arg, "busy:", 5))
		o->busy = (unsigned)n;
	else if (!strncmp(arg, "drop:", 5))
		o->drop_at = (unsigned)n;
	else if (!strncmp(arg, "corrupt:", 8))
		o->corrupt_at = (unsigned)n;
	else
		return OGM_ERR_INVAL;
	return OGM_OK;
}

int ptpcam_new(struct simrig *rig, const struct ptpcam_opts *o,
               struct ptpcam **out, char *err, size_t len)
{
	struct sim_endpoint_camera_info ci;
	struct ptpcam *p;

	if (!rig || !o || o->port < 1 || o->port > 65535)
		return ogm_errmsg_set(err, len, OGM_ERR_INVAL,
		                      "ptp camera: port 1..65535");
	p = calloc(1, sizeof(*p));
	if (!p)
		return ogm_errmsg_set(err, len, OGM_ERR_NOMEM,
		                      "ptp camera: out of memory");
	p->rig = rig;
	p->cam = simrig_get_camera(rig);
	p->o = *o;
	camctl_info(p->cam, &ci);
	p->width = o->width ? o->width : ci.max_width;
	p->height = o->height ? o->height : ci.max_height;
	/* dcraw's heritage: LibRaw takes no image under 22 sites a side */
	if (p->width < 11 || p->height < 11) {
		uint32_t w = p->width, h = p->height;
		free(p);
		return ogm_errmsg_set(
		        err, len, OGM_ERR_INVAL,
		        "ptp camera: frame %ux%u: at least 11x11 "
		        "superpixels (RAW decoders refuse smaller "
		        "images)",
		        w, h);
	}
	if (p->width > ci.max_width || p->height > ci.max_height) {
		free(p);
		return ogm_errmsg_set(err, len, OGM_ERR_INVAL,
		                      "ptp camera: frame %ux%u larger than "
		                      "the %ux%u sensor",
		                      o->width, o->height, ci.max_width,
		                      ci.max_height);
	}
	p->exposure = 200; /* 1/50 s */
	p->iso = 100;
	p->fnumber = 800;
	p->program = 1; /* manual */
	*out = p;
	return OGM_OK;
}

void ptpcam_attach(struct ptpcam *p, const struct ptpcam_wire *w)
{
	p->w = *w;
}

void ptpcam_free(struct ptpcam *p)
{
	if (!p)
		return;
	if (p->w.free)
		p->w.free(p->w.ctx); /* the host leaves with the transport */
	ptpcam_host_left(p);
	for (size_t i = 0; i < OBJECTS_MAX; i++)
		free(p->obj[i].data);
	free(p);
}
