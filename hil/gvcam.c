/* gvcam.c - the rig camera as a GigE Vision camera (see gvcam.h)
 *
 * The GenICam XML is generated here from a table of registers; the
 * register addresses the Aravis device itself acts on (width, height,
 * pixel format, exposure, gain, trigger mode/source/software, offsets,
 * acquisition) are those of its public arvfakecamera.h. TriggerSource
 * Software must be the value 1 there: that is the only source on which
 * the Aravis device sends frames.
 */
#include <arv.h> // types and register addresses only: the code is dlopen'ed
#include <dlfcn.h>
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <time.h>
#include <unistd.h>

#include "camctl.h"
#include "gvcam.h"
#include "ogm_err.h"
#include "sensor.h"
#include "simrig.h"

/* Registers of ours beyond the Aravis device's. */
#define REG_EXPOSURE_MODE 0x400
#define REG_EXPOSURE_AUTO 0x404
#define REG_BLACK_LEVEL 0x408
#define REG_TEMPERATURE 0x40c /* centi-degrees Celsius */
#define REG_TRIGGER_SELECTOR 0x410

#define PF_MONO8 0x01080001u
#define PF_MONO12P 0x010c0047u
#define PF_MONO16 0x01100007u
#define PF_BAYER_RG12P 0x010c0059u
#define PF_BAYER_RG16 0x0110002fu

/* The Aravis functions used, resolved from libaravis-0.8.so.0. */
struct arv_api {
	void *dl;
	ArvGvFakeCamera *(*gv_new_full)(const char *, const char *,
	                                const char *);
	ArvFakeCamera *(*get_fake)(ArvGvFakeCamera *);
	gboolean (*is_running)(ArvGvFakeCamera *);
	void (*set_fill)(ArvFakeCamera *, ArvFakeCameraFillPattern, void *);
	void (*set_trigger_frequency)(ArvFakeCamera *, double);
	gboolean (*write_reg)(ArvFakeCamera *, guint32, guint32);
	gboolean (*read_reg)(ArvFakeCamera *, guint32, guint32 *);
	gboolean (*write_mem)(ArvFakeCamera *, guint32, guint32, const void *);
	const void *(*get_data)(ArvBuffer *, size_t *);
	guint64 (*get_timestamp)(ArvBuffer *);
	void (*set_timestamp)(ArvBuffer *, guint64);
	void (*unref)(gpointer);
};

/* One frame to render, posted by Aravis' thread. */
struct gv_job {
	uint32_t width, height, x, y; /* device pixels */
	uint32_t pixfmt, exposure_us, black;
	double gain_db;
	uint64_t frame_seq;
	uint64_t late_us;    /* the fault script's "camera late" */
	uint64_t stamp_ns;   /* the device's time stamp of this frame */
	int repeated;        /* "camera repeat": the previous frame again */
	int pixfmt_fault;    /* "camera pixfmt": the next leader's format */
	uint32_t vx, vy, vw; /* rendered view: origin (superpixels), width */
	uint8_t *dst;
	size_t dst_len;
	int state; /* 0 idle, 1 posted, 2 done */
	int err;
};

struct gvcam {
	struct arv_api a;
	struct simrig *rig;
	ArvGvFakeCamera *gv;
	ArvFakeCamera *fake;
	int efd;
	uint32_t rw, rh; /* rig camera size = superpixels */
	uint64_t frames;
	struct sensor_model base;
	uint16_t *rgb[2]; /* two renders: the two greens of a Bayer cell */
	uint8_t *prev;    /* the last frame sent, for "camera repeat" */
	size_t prev_len;
	uint64_t prev_stamp_ns;
	uint32_t restore_pixfmt; /* after a "camera pixfmt" frame, 0 none */
	pthread_mutex_t mu;
	pthread_cond_t cv;
	struct gv_job job;
};

/* ---- the GenICam description ------------------------------------------ */

struct xml {
	char *s;
	size_t len, cap;
	int fail;
};

static void put(struct xml *x, const char *fmt, ...)
        __attribute__((format(printf, 2, 3)));

static void put(struct xml *x, const char *fmt, ...)
{
	va_list ap;
	int n;

	if (x->fail)
		return;
	for (;;) {
		va_start(ap, fmt);
		n = vsnprintf(x->s + x->len, x->cap - x->len, fmt, ap);
		va_end(ap);
		if (n >= 0 && (size_t)n < x->cap - x->len)
			break;
		char *b = realloc(x->s, x->cap * 2 + (size_t)n + 64);
		if (!b || n < 0) {
			x->fail = 1;
			return;
		}
		x->s = b;
		x->cap = x->cap * 2 + (size_t)n + 64;
	}
	x->len += (size_t)n;
}

static void intreg(struct xml *x, const char *name, unsigned addr,
                   const char *access)
{
	put(x,
	    "<IntReg Name=\"%sReg\"><Address>0x%x</Address><Length>4</Length>"
	    "<AccessMode>%s</AccessMode><pPort>Device</pPort><Sign>Unsigned"
	    "</Sign><Endianess>BigEndian</Endianess></IntReg>\n",
	    name, addr, access);
}

static void integer(struct xml *x, const char *name, unsigned addr,
                    const char *access, long min, long max, long inc)
{
	put(x,
	    "<Integer Name=\"%s\" NameSpace=\"Standard\"><pValue>%sReg"
	    "</pValue><Min>%ld</Min><Max>%ld</Max><Inc>%ld</Inc></Integer>\n",
	    name, name, min, max, inc);
	intreg(x, name, addr, access);
}

/* entries: "Name=value" strings, NULL-terminated. */
static void enumeration(struct xml *x, const char *name, unsigned addr,
                        const char *const *entries)
{
	put(x, "<Enumeration Name=\"%s\" NameSpace=\"Standard\">\n", name);
	for (; *entries; entries++) {
		const char *eq = strchr(*entries, '=');
		put(x,
		    "<EnumEntry Name=\"%.*s\" NameSpace=\"Standard\"><Value>%s"
		    "</Value></EnumEntry>\n",
		    (int)(eq - *entries), *entries, eq + 1);
	}
	put(x, "<pValue>%sReg</pValue></Enumeration>\n", name);
	intreg(x, name, addr, "RW");
}

/* A float feature over an integer register: value = reg / scale. */
static void scaled(struct xml *x, const char *name, unsigned addr,
                   const char *access, double min, double max, double scale,
                   const char *unit)
{
	put(x,
	    "<Float Name=\"%s\" NameSpace=\"Standard\"><pValue>%sConv"
	    "</pValue><Min>%g</Min><Max>%g</Max><Unit>%s</Unit></Float>\n"
	    "<Converter Name=\"%sConv\"><FormulaTo>FROM*%g</FormulaTo>"
	    "<FormulaFrom>TO/%g</FormulaFrom><pValue>%sReg</pValue>"
	    "</Converter>\n",
	    name, name, min, max, unit, name, scale, scale, name);
	intreg(x, name, addr, access);
}

static void command(struct xml *x, const char *name, unsigned addr, int value)
{
	put(x,
	    "<Command Name=\"%s\" NameSpace=\"Standard\"><pValue>%sReg"
	    "</pValue><CommandValue>%d</CommandValue></Command>\n",
	    name, name, value);
	intreg(x, name, addr, "WO");
}

static void strreg(struct xml *x, const char *name, unsigned addr, unsigned len)
{
	put(x,
	    "<StringReg Name=\"%s\" NameSpace=\"Standard\"><Address>0x%x"
	    "</Address><Length>%u</Length><AccessMode>RO</AccessMode><pPort>"
	    "Device</pPort></StringReg>\n",
	    name, addr, len);
}

static void category(struct xml *x, const char *name, const char *features)
{
	char f[512], *save = NULL;

	snprintf(f, sizeof f, "%s", features);
	put(x, "<Category Name=\"%s\" NameSpace=\"Standard\">", name);
	for (char *t = strtok_r(f, " ", &save); t;
	     t = strtok_r(NULL, " ", &save))
		put(x, "<pFeature>%s</pFeature>", t);
	put(x, "</Category>\n");
}

static void image_nodes(struct xml *x, uint32_t sw, uint32_t sh)
{
	static const char *const pf[] = {
	        "BayerRG16=17825839", "BayerRG12p=17563737", "Mono16=17825799",
	        "Mono12p=17563719",   "Mono8=17301505",      NULL};
	integer(x, "SensorWidth", ARV_FAKE_CAMERA_REGISTER_SENSOR_WIDTH, "RO",
	        sw, sw, 1);
	integer(x, "SensorHeight", ARV_FAKE_CAMERA_REGISTER_SENSOR_HEIGHT, "RO",
	        sh, sh, 1);
	/* even sizes and offsets: whole Bayer cells, whole 12p pairs */
	integer(x, "Width", ARV_FAKE_CAMERA_REGISTER_WIDTH, "RW", 2, sw, 2);
	integer(x, "Height", ARV_FAKE_CAMERA_REGISTER_HEIGHT, "RW", 2, sh, 2);
	integer(x, "OffsetX", ARV_FAKE_CAMERA_REGISTER_X_OFFSET, "RW", 0,
	        sw - 2, 2);
	integer(x, "OffsetY", ARV_FAKE_CAMERA_REGISTER_Y_OFFSET, "RW", 0,
	        sh - 2, 2);
	enumeration(x, "PixelFormat", ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT,
	            pf);
	put(x, "<IntSwissKnife Name=\"PayloadSize\" NameSpace=\"Standard\">"
	       "<pVariable Name=\"W\">Width</pVariable><pVariable Name=\"H\">"
	       "Height</pVariable><pVariable Name=\"PF\">PixelFormat"
	       "</pVariable><Formula>W * H * ((PF&gt;&gt;16)&amp;0xFF) / 8"
	       "</Formula></IntSwissKnife>\n"
	       "<Integer Name=\"TLParamsLocked\"><Value>0</Value><Min>0</Min>"
	       "<Max>1</Max></Integer>\n");
}

static void acquisition_nodes(struct xml *x)
{
	static const char *const
	        amode[] = {"Continuous=1", "SingleFrame=2", NULL},
	        *const sel[] = {"FrameStart=0", NULL},
	        *const onoff[] = {"Off=0", "On=1", NULL},
	        *const src[] = {"Line0=0", "Software=1", "Line1=2", NULL},
	        *const act[] = {"RisingEdge=0", "FallingEdge=1", "LevelHigh=2",
	                        "LevelLow=3", NULL},
	        *const emode[] = {"Timed=1", "TriggerWidth=2", NULL},
	        *const autos[] = {"Off=0", "Continuous=2", NULL};
	enumeration(x, "AcquisitionMode",
	            ARV_FAKE_CAMERA_REGISTER_ACQUISITION_MODE, amode);
	command(x, "AcquisitionStart", ARV_FAKE_CAMERA_REGISTER_ACQUISITION, 1);
	put(x, "<Command Name=\"AcquisitionStop\" NameSpace=\"Standard\">"
	       "<pValue>AcquisitionStartReg</pValue><CommandValue>0"
	       "</CommandValue></Command>\n");
	enumeration(x, "TriggerSelector", REG_TRIGGER_SELECTOR, sel);
	enumeration(x, "TriggerMode", ARV_FAKE_CAMERA_REGISTER_TRIGGER_MODE,
	            onoff);
	enumeration(x, "TriggerSource", ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOURCE,
	            src);
	enumeration(x, "TriggerActivation",
	            ARV_FAKE_CAMERA_REGISTER_TRIGGER_ACTIVATION, act);
	command(x, "TriggerSoftware", ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOFTWARE,
	        1);
	enumeration(x, "ExposureMode", REG_EXPOSURE_MODE, emode);
	enumeration(x, "ExposureAuto", REG_EXPOSURE_AUTO, autos);
	scaled(x, "ExposureTime", ARV_FAKE_CAMERA_REGISTER_EXPOSURE_TIME_US,
	       "RW", 10, 60e6, 1, "us");
	scaled(x, "Gain", ARV_FAKE_CAMERA_REGISTER_GAIN_RAW, "RW", 0, 24, 10,
	       "dB");
	enumeration(x, "GainAuto", ARV_FAKE_CAMERA_REGISTER_GAIN_MODE, autos);
	integer(x, "BlackLevel", REG_BLACK_LEVEL, "RW", 0, 4095, 1);
	scaled(x, "DeviceTemperature", REG_TEMPERATURE, "RO", -40, 120, 100,
	       "C");
}

static char *make_xml(uint32_t sw, uint32_t sh)
{
	struct xml x = {malloc(4096), 0, 4096, 0};

	if (!x.s)
		return NULL;
	put(&x, "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
	        "<RegisterDescription ModelName=\"ogmsim\" VendorName=\"OGM\" "
	        "StandardNameSpace=\"None\" SchemaMajorVersion=\"1\" "
	        "SchemaMinorVersion=\"0\" SchemaSubMinorVersion=\"1\" "
	        "MajorVersion=\"1\" MinorVersion=\"0\" SubMinorVersion=\"0\" "
	        "ProductGuid=\"0\" VersionGuid=\"0\" "
	        "xmlns=\"http://www.genicam.org/GenApi/Version_1_0\">\n");
	category(&x, "Root",
	         "DeviceControl ImageFormatControl AcquisitionControl "
	         "AnalogControl TransportLayerControl");
	category(&x, "DeviceControl",
	         "DeviceVendorName DeviceModelName DeviceSerialNumber "
	         "DeviceVersion DeviceTemperature");
	category(&x, "ImageFormatControl",
	         "SensorWidth SensorHeight Width Height OffsetX OffsetY "
	         "PixelFormat");
	category(&x, "AcquisitionControl",
	         "AcquisitionMode AcquisitionStart AcquisitionStop "
	         "TriggerSelector TriggerMode TriggerSource TriggerActivation "
	         "TriggerSoftware ExposureMode ExposureAuto ExposureTime");
	category(&x, "AnalogControl", "Gain GainAuto BlackLevel");
	category(&x, "TransportLayerControl", "PayloadSize");
	strreg(&x, "DeviceVendorName", 0x48, 32);
	strreg(&x, "DeviceModelName", 0x68, 32);
	strreg(&x, "DeviceVersion", 0x88, 32);
	strreg(&x, "DeviceSerialNumber", 0xd8, 16);
	image_nodes(&x, sw, sh);
	acquisition_nodes(&x);
	put(&x, "<Port Name=\"Device\" NameSpace=\"Standard\"></Port>\n"
	        "</RegisterDescription>\n");
	if (x.fail) {
		free(x.s);
		return NULL;
	}
	return x.s;
}

/* ---- frames ------------------------------------------------------------ */

static uint32_t reg(struct gvcam *g, uint32_t addr)
{
	guint32 v = 0;
	g->a.read_reg(g->fake, addr, &v);
	return v;
}

/* Aravis' thread: hand the frame to the rig's thread and wait for it. */
static void fill(ArvBuffer *buffer, void *data, guint32 exposure_us,
                 guint32 gain, ArvPixelFormat pixfmt)
{
	struct gvcam *g = data;
	size_t len = 0;
	uint8_t *dst = (uint8_t *)g->a.get_data(buffer, &len);
	uint64_t one = 1;
	struct timespec until;
	struct gv_job *j = &g->job;

	clock_gettime(CLOCK_REALTIME, &until);
	until.tv_sec += 10;
	pthread_mutex_lock(&g->mu);
	j->width = reg(g, ARV_FAKE_CAMERA_REGISTER_WIDTH);
	j->height = reg(g, ARV_FAKE_CAMERA_REGISTER_HEIGHT);
	j->x = reg(g, ARV_FAKE_CAMERA_REGISTER_X_OFFSET);
	j->y = reg(g, ARV_FAKE_CAMERA_REGISTER_Y_OFFSET);
	j->black = reg(g, REG_BLACK_LEVEL);
	/* auto exposure: the camera picks its own (a fixed 20 ms here) */
	j->exposure_us = reg(g, REG_EXPOSURE_AUTO) ? 20000 : exposure_us;
	j->gain_db = gain / 10.0;
	j->pixfmt = pixfmt;
	/* This frame's leader already took the wrong format: the register
	 * says the right one again for whoever reads it. */
	if (g->restore_pixfmt) {
		g->a.write_reg(g->fake, ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT,
		               g->restore_pixfmt);
		g->restore_pixfmt = 0;
	}
	j->stamp_ns = g->a.get_timestamp(buffer);
	j->repeated = j->pixfmt_fault = 0;
	j->dst = dst;
	j->dst_len = len;
	j->frame_seq = g->frames++;
	j->late_us = 0;
	j->state = 1;
	if (write(g->efd, &one, sizeof one) != sizeof one)
		j->state = 0;
	while (j->state == 1 &&
	       pthread_cond_timedwait(&g->cv, &g->mu, &until) == 0)
		;
	j->state = 0;
	uint64_t late_us = j->late_us;
	if (j->repeated) /* an earlier exposure's frame: its time stamp */
		g->a.set_timestamp(buffer, j->stamp_ns);
	if (j->pixfmt_fault) {
		/* The device puts the register's format into the next leader
		 * (read before this fill): another format than the one set. */
		g->restore_pixfmt = pixfmt;
		g->a.write_reg(g->fake, ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT,
		               pixfmt == PF_MONO8 ? PF_MONO16 : PF_MONO8);
	}
	pthread_mutex_unlock(&g->mu);
	/* Late in real time, on Aravis' thread: the frame leaves after the
	 * host's wait for it may have ended (the rig's loop runs on). */
	if (late_us) {
		struct timespec d = {.tv_sec = (time_t)(late_us / 1000000),
		                     .tv_nsec =
		                             (long)(late_us % 1000000) * 1000};
		while (nanosleep(&d, &d) && errno == EINTR)
			;
	}
}

static uint16_t clamp_dn(uint32_t v, unsigned bits)
{
	uint32_t max = (1u << bits) - 1;
	return (uint16_t)(v > max ? max : v);
}

/* Sample (x, y) of the device frame from the two renders. */
static uint16_t sample(const struct gvcam *g, const struct gv_job *j,
                       uint32_t x, uint32_t y, int bayer)
{
	uint32_t dx = j->x + x, dy = j->y + y;
	size_t px = (size_t)(dy / 2 - j->vy) * j->vw + (dx / 2 - j->vx);

	if (!bayer)
		/* a monochrome sensor of the same size: the green channel of
		 * its superpixel, alternating the two renders */
		return g->rgb[(dx ^ dy) & 1][px * 3 + 1];
	switch ((dy & 1) * 2 + (dx & 1)) { /* RGGB */
	case 0:
		return g->rgb[0][px * 3];
	case 1:
		return g->rgb[0][px * 3 + 1];
	case 2:
		return g->rgb[1][px * 3 + 1];
	default:
		return g->rgb[0][px * 3 + 2];
	}
}

static size_t frame_bytes(const struct gv_job *j)
{
	int p12 = j->pixfmt == PF_MONO12P || j->pixfmt == PF_BAYER_RG12P;
	size_t n = (size_t)j->width * j->height;

	return p12 ? n * 3 / 2 : j->pixfmt == PF_MONO8 ? n : n * 2;
}

static void pack(struct gvcam *g, const struct gv_job *j, unsigned bits)
{
	int bayer = j->pixfmt == PF_BAYER_RG16 || j->pixfmt == PF_BAYER_RG12P;
	int p12 = j->pixfmt == PF_MONO12P || j->pixfmt == PF_BAYER_RG12P;
	size_t need = frame_bytes(j);
	/* A buffer the Aravis device fills reports no size before it is
	 * filled (0): it was allocated at PayloadSize, which is need. */
	if (!j->dst || (j->dst_len && j->dst_len < need))
		return;
	for (uint32_t y = 0; y < j->height; y++)
		for (uint32_t x = 0; x < j->width; x++) {
			size_t i = (size_t)y * j->width + x;
			uint16_t v = clamp_dn(sample(g, j, x, y, bayer), bits);
			if (j->pixfmt == PF_MONO8) {
				j->dst[i] = (uint8_t)v;
			} else if (!p12) {
				j->dst[2 * i] = (uint8_t)v;
				j->dst[2 * i + 1] = (uint8_t)(v >> 8);
			} else if (i % 2 == 0) {
				uint8_t *d = j->dst + i / 2 * 3;
				d[0] = (uint8_t)v;
				d[1] = (uint8_t)((d[1] & 0xf0) | (v >> 8));
			} else {
				uint8_t *d = j->dst + i / 2 * 3;
				d[1] = (uint8_t)((d[1] & 0x0f) | (v & 0x0f)
				                                         << 4);
				d[2] = (uint8_t)(v >> 4);
			}
		}
}

/* The fault script's camera faults, on the frame just packed; the last
 * frame kept for "camera repeat". */
static void faults(struct gvcam *g, struct gv_job *j)
{
	struct camctl *c = simrig_get_camera(g->rig);
	size_t need = frame_bytes(j);

	camctl_take_late(c, &j->late_us);
	j->pixfmt_fault = camctl_take_other(c, CAMCTL_PIXFMT);
	if (!j->dst || (j->dst_len && j->dst_len < need))
		return; /* pack did not fill it either */
	if (g->prev && g->prev_len == need &&
	    camctl_take_other(c, CAMCTL_REPEAT)) {
		memcpy(j->dst, g->prev, need);
		j->stamp_ns = g->prev_stamp_ns;
		j->repeated = 1;
		return;
	}
	if (g->prev_len != need) {
		uint8_t *p = realloc(g->prev, need);
		if (!p)
			return;
		g->prev = p;
		g->prev_len = need;
	}
	memcpy(g->prev, j->dst, need);
	g->prev_stamp_ns = j->stamp_ns;
}

static int render(struct gvcam *g, struct gv_job *j)
{
	struct sensor_model m;
	double mult = pow(10, j->gain_db / 20);
	int bits = 16, e;

	if (j->x + j->width > 2 * g->rw || j->y + j->height > 2 * g->rh)
		return OGM_ERR_RANGE;
	/* The rig's sensor (full well, read noise, dark current) behind an
	 * ADC of the format's depth; BlackLevel in its DN. */
	if (j->pixfmt != PF_MONO16 && j->pixfmt != PF_BAYER_RG16)
		bits = 12;
	sensor_model_default(&m, bits);
	m.full_well_e = g->base.full_well_e;
	m.read_noise_e = g->base.read_noise_e;
	m.dark_e_per_s = g->base.dark_e_per_s;
	m.gain_e_per_dn = m.full_well_e / ((1 << bits) * 0.97) / mult;
	m.response_8bit = j->pixfmt == PF_MONO8;
	m.black_level_dn = j->black < (1u << bits) / 2 ? j->black : 0;
	/* A centred ROI of whole cells is rendered at its size (what the
	 * sim camera does), anything else cut from the full view. */
	if (j->x % 2 == 0 && j->y % 2 == 0 && j->width % 2 == 0 &&
	    j->height % 2 == 0 && j->x / 2 == g->rw - (j->x + j->width) / 2 &&
	    j->y / 2 == g->rh - (j->y + j->height) / 2) {
		j->vx = j->x / 2;
		j->vy = j->y / 2;
		j->vw = j->width / 2;
	} else {
		j->vx = j->vy = 0;
		j->vw = g->rw;
	}
	int vh = j->vw == g->rw ? (int)g->rh : (int)(j->height / 2);
	e = simrig_render_now(g->rig, &m, j->exposure_us / 1e6,
	                      j->frame_seq * 2, (int)j->vw, vh, g->rgb[0]);
	if (!e)
		e = simrig_render_now(g->rig, &m, j->exposure_us / 1e6,
		                      j->frame_seq * 2 + 1, (int)j->vw, vh,
		                      g->rgb[1]);
	if (!e)
		pack(g, j, (unsigned)sensor_output_bits(&m));
	if (!e)
		faults(g, j);
	return e;
}

void gvcam_serve(struct gvcam *g)
{
	uint64_t v;

	if (read(g->efd, &v, sizeof v) != sizeof v)
		return;
	pthread_mutex_lock(&g->mu);
	if (g->job.state == 1) {
		g->job.err = render(g, &g->job);
		g->job.state = 2;
		pthread_cond_broadcast(&g->cv);
	}
	pthread_mutex_unlock(&g->mu);
}

int gvcam_fd(const struct gvcam *g)
{
	return g->efd;
}

/* ---- life -------------------------------------------------------------- */

static int load(struct arv_api *a, char *err, size_t errlen)
{
	a->dl = dlopen("libaravis-0.8.so.0", RTLD_NOW | RTLD_LOCAL);
	if (!a->dl) {
		snprintf(err, errlen,
		         "the GigE camera needs Aravis 0.8 "
		         "(libaravis-0.8-0): %s",
		         dlerror());
		return OGM_ERR_NOT_SUPPORTED;
	}
#define SYM(field, name)                                                       \
	if (!(*(void **)&a->field = dlsym(a->dl, name))) {                     \
		snprintf(err, errlen, "Aravis lacks %s", name);                \
		return OGM_ERR_NOT_SUPPORTED;                                  \
	}
	SYM(gv_new_full, "arv_gv_fake_camera_new_full");
	SYM(get_fake, "arv_gv_fake_camera_get_fake_camera");
	SYM(is_running, "arv_gv_fake_camera_is_running");
	SYM(set_fill, "arv_fake_camera_set_fill_pattern");
	SYM(set_trigger_frequency, "arv_fake_camera_set_trigger_frequency");
	SYM(write_reg, "arv_fake_camera_write_register");
	SYM(read_reg, "arv_fake_camera_read_register");
	SYM(write_mem, "arv_fake_camera_write_memory");
	SYM(get_data, "arv_buffer_get_data");
	SYM(get_timestamp, "arv_buffer_get_timestamp");
	SYM(set_timestamp, "arv_buffer_set_timestamp");
	SYM(unref, "g_object_unref");
#undef SYM
	return OGM_OK;
}

/* Bootstrap strings and registers the Aravis device set to its own. */
static void identity(struct gvcam *g, const char *serial)
{
	char s[32];

	memset(s, 0, sizeof s);
	snprintf(s, sizeof s, "OGM");
	g->a.write_mem(g->fake, 0x48, 32, s);
	memset(s, 0, sizeof s);
	snprintf(s, sizeof s, "ogm-sim GV camera");
	g->a.write_mem(g->fake, 0x68, 32, s);
	memset(s, 0, sizeof s);
	snprintf(s, 16, "%s", serial);
	g->a.write_mem(g->fake, 0xd8, 16, s);
	g->a.write_reg(g->fake, ARV_FAKE_CAMERA_REGISTER_SENSOR_WIDTH,
	               2 * g->rw);
	g->a.write_reg(g->fake, ARV_FAKE_CAMERA_REGISTER_SENSOR_HEIGHT,
	               2 * g->rh);
	g->a.write_reg(g->fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, 2 * g->rw);
	g->a.write_reg(g->fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, 2 * g->rh);
	g->a.write_reg(g->fake, ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT,
	               PF_BAYER_RG16);
	g->a.write_reg(g->fake, ARV_FAKE_CAMERA_REGISTER_GAIN_RAW, 0);
	g->a.write_reg(g->fake, ARV_FAKE_CAMERA_REGISTER_GAIN_MODE, 2);
	g->a.write_reg(g->fake, REG_EXPOSURE_AUTO, 2); /* as shipped: on */
	g->a.write_reg(g->fake, REG_EXPOSURE_MODE, 1);
	g->a.write_reg(g->fake, REG_BLACK_LEVEL, 1024);
	g->a.write_reg(g->fake, REG_TEMPERATURE, 3150);
	/* poll for software triggers every millisecond */
	g->a.set_trigger_frequency(g->fake, 1000);
}

static int start(struct gvcam *g, const char *iface, const char *serial,
                 char *err, size_t errlen)
{
	char path[] = "/tmp/ogm-gvcam-XXXXXX";
	char *xml = make_xml(2 * g->rw, 2 * g->rh);
	int fd = xml ? mkstemp(path) : -1;
	size_t n = xml ? strlen(xml) : 0;
	int ok = fd >= 0 && write(fd, xml, n) == (ssize_t)n;

	free(xml);
	if (fd >= 0)
		close(fd);
	if (ok)
		g->gv = g->a.gv_new_full(iface, serial, path);
	if (fd >= 0)
		unlink(path); /* read once, by the constructor */
	if (!g->gv || !g->a.is_running(g->gv)) {
		snprintf(err, errlen,
		         "GigE Vision camera on %s did not start (GVCP port "
		         "3956 taken by another camera?)",
		         iface);
		return OGM_ERR_IO;
	}
	g->fake = g->a.get_fake(g->gv);
	identity(g, serial);
	g->a.set_fill(g->fake, fill, g);
	return OGM_OK;
}

int gvcam_new(struct simrig *rig, const char *iface, const char *serial,
              struct gvcam **out, char *err, size_t errlen)
{
	struct gvcam *g = calloc(1, sizeof *g);
	int e;

	if (!g) {
		snprintf(err, errlen, "out of memory");
		return OGM_ERR_NOMEM;
	}
	g->rig = rig;
	g->efd = -1;
	pthread_mutex_init(&g->mu, NULL);
	pthread_cond_init(&g->cv, NULL);
	simrig_camera_params(rig, &g->base, &g->rw, &g->rh);
	g->rgb[0] = malloc((size_t)g->rw * g->rh * 3 * sizeof(uint16_t));
	g->rgb[1] = malloc((size_t)g->rw * g->rh * 3 * sizeof(uint16_t));
	g->efd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
	if (!g->rgb[0] || !g->rgb[1] || g->efd < 0) {
		snprintf(err, errlen, "out of memory or descriptors");
		gvcam_free(g);
		return OGM_ERR_NOMEM;
	}
	e = load(&g->a, err, errlen);
	if (!e)
		e = start(g, iface, serial, err, errlen);
	if (e) {
		gvcam_free(g);
		return e;
	}
	*out = g;
	return OGM_OK;
}

void gvcam_free(struct gvcam *g)
{
	if (!g)
		return;
	if (g->gv) {
		/* a fill waiting for us gives up by its timeout; wake it */
		pthread_mutex_lock(&g->mu);
		g->job.state = 0;
		pthread_cond_broadcast(&g->cv);
		pthread_mutex_unlock(&g->mu);
		g->a.unref(g->gv); /* joins Aravis' thread */
	}
	/* Aravis stays loaded: GLib types it registered cannot go away */
	if (g->efd >= 0)
		close(g->efd);
	free(g->rgb[0]);
	free(g->rgb[1]);
	free(g->prev);
	pthread_mutex_destroy(&g->mu);
	pthread_cond_destroy(&g->cv);
	free(g);
}
