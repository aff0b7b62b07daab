/* camera_libcamera.cpp - libcamera backend (camera_libcamera_ops)
 *
 * Manual exposure: before libcamera 0.5 the AGC is turned off with
 * AeEnable = false; from 0.5 on, ExposureTimeMode/AnalogueGainMode =
 * Manual replace it. The choice is made at compile time from
 * <libcamera/version.h>, so one source builds against Debian 12's 0.0.3
 * and bookworm-backports' newer releases.
 *
 * One request is in flight at a time, and the controls go out only with
 * the request after they changed (a camera may restart its exposure
 * pipeline on every write). Pipelines apply controls a few frames late:
 *  - where the frame's metadata carries ExposureTime (pipelines with an
 *    IPA), a frame whose ExposureTime (or AnalogueGain) differs from the
 *    request is dropped and the request queued again, until it matches or
 *    LC_MAX_RETAKES is used up;
 *  - the UVC pipeline reports only the SensorTimestamp (0.0.3, and
 *    the later releases' sources as read). There the frames of the first LC_PIPELINE_FRAMES
 *    requests after a change are dropped: each request's buffer is queued
 *    after its controls were written and is filled by a frame that began
 *    later (uvcvideo never completes a frame begun without a buffer), so
 *    the (LC_PIPELINE_FRAMES + 1)th is at least that many frames after
 *    the change, as with the V4L2 backend's two frames of pipeline. Such
 *    frames record the requested exposure, exposure_reported 0.
 *
 * An unplugged camera fails its request at once (the kernel errors the
 * buffer), and libcamera's disconnected signal follows once udev reports
 * the removal: from then on every call is OGM_ERR_DISCONNECTED, the
 * exposure set included, so a capture stops as with V4L2.
 *
 * Bring-up controls (`ogm camera`) are the ControlInfoMap's and the
 * properties; see the section before the operations.
 *
 * Pixels are converted by pixfmt.c (libcamera's unpacked raw formats have
 * the same layout as V4L2's). The C++ stays in the anonymous namespace;
 * what camera.c sees is the operations table at the end, whose functions
 * have C linkage and catch every exception.
 */
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <strings.h> // strcasecmp
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <sys/mman.h>

#include <linux/videodev2.h>

#include <libcamera/libcamera.h>
#include <libcamera/version.h>

#include "camera/camera_libcamera.h"
#include "camera/internal.h"
#include "camera/pixfmt.h" // pixfmt_find, pixfmt_convert

extern "C" {
#include "link/clock.h" // clock_now_us
#include "util/log.h"
#include "ogm_err.h"
}

#define OGM_LC_VERSION                                                         \
	(LIBCAMERA_VERSION_MAJOR * 10000 + LIBCAMERA_VERSION_MINOR * 100 +     \
	 LIBCAMERA_VERSION_PATCH)

/* Frames a capture may take before the pipeline applies new controls. */
#define LC_MAX_RETAKES 8
/* Frames a camera may still expose with the old controls after a change,
 * where the metadata does not say (the UVC pipeline): a camera latches a
 * new exposure at a frame start and has up to this many in its sensor's
 * pipeline (camera_v4l2.c assumes the same). */
#define LC_PIPELINE_FRAMES 2

using namespace libcamera;

namespace
{

/* The one CameraManager of the process (libcamera allows only one). */
std::unique_ptr<CameraManager> manager;
int manager_users;

int manager_get()
{
	if (manager_users++ > 0)
		return 0;
	/* libcamera's own INFO/WARN lines (missing IPA modules on a PC,
	 * its version banner) would drown ours; -vv shows them. The
	 * variable is read once, when libcamera's logger starts, and a
	 * user's own setting wins. */
	if (log_get_level() < LOG_DEBUG)
		setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0);
	manager = std::make_unique<CameraManager>();
	int r = manager->start();
	if (r < 0) {
		manager.reset();
		manager_users = 0;
		return r;
	}
	return 0;
}

void manager_put()
{
	if (--manager_users > 0)
		return;
	manager->stop();
	manager.reset();
	manager_users = 0;
}

/* libcamera format name -> the V4L2 fourcc with the same memory layout. */
const struct pixfmt *lc_fmt(const PixelFormat &pf)
{
	static const struct {
		const char *name;
		uint32_t fourcc;
	} map[] = {
	        {"SRGGB8", V4L2_PIX_FMT_SRGGB8},
	        {"SGRBG8", V4L2_PIX_FMT_SGRBG8},
	        {"SGBRG8", V4L2_PIX_FMT_SGBRG8},
	        {"SBGGR8", V4L2_PIX_FMT_SBGGR8},
	        {"SRGGB10", V4L2_PIX_FMT_SRGGB10},
	        {"SGRBG10", V4L2_PIX_FMT_SGRBG10},
	        {"SGBRG10", V4L2_PIX_FMT_SGBRG10},
	        {"SBGGR10", V4L2_PIX_FMT_SBGGR10},
	        {"SRGGB12", V4L2_PIX_FMT_SRGGB12},
	        {"SGRBG12", V4L2_PIX_FMT_SGRBG12},
	        {"SGBRG12", V4L2_PIX_FMT_SGBRG12},
	        {"SBGGR12", V4L2_PIX_FMT_SBGGR12},
	        {"SRGGB16", V4L2_PIX_FMT_SRGGB16},
	        {"SGRBG16", V4L2_PIX_FMT_SGRBG16},
	        {"SGBRG16", V4L2_PIX_FMT_SGBRG16},
	        {"SBGGR16", V4L2_PIX_FMT_SBGGR16},
	        {"R8", V4L2_PIX_FMT_GREY},
	        {"R10", V4L2_PIX_FMT_Y10},
	        {"R12", V4L2_PIX_FMT_Y12},
	        {"R16", V4L2_PIX_FMT_Y16},
	        /* DRM naming: BGR888 is R, G, B in memory = V4L2 RGB24 */
	        {"BGR888", V4L2_PIX_FMT_RGB24},
	        {"YUYV", V4L2_PIX_FMT_YUYV},
	};
	std::string n = pf.toString();
	for (const auto &m : map)
		if (n == m.name)
			return pixfmt_find(m.fourcc);
	return nullptr;
}

bool matches(uint32_t want_us, int32_t got_us)
{
	/* Sensors quantise exposure to whole lines (tens of us); accept
	 * 1% or 100 us, whichever is larger. */
	double d = std::fabs((double)got_us - (double)want_us);
	return d <= 100.0 || d <= 0.01 * want_us;
}

/* One acquired libcamera camera: the backend's cam->priv. */
struct lc_camera {
	std::shared_ptr<Camera> cam;
	std::unique_ptr<CameraConfiguration> config;
	std::unique_ptr<FrameBufferAllocator> alloc;
	Stream *stream = nullptr;
	const struct pixfmt *fmt = nullptr;
	std::vector<std::unique_ptr<Request>> requests;
	std::vector<std::pair<void *, size_t>> maps; /* per buffer */
	std::vector<size_t> offsets;
	bool acquired = false, started = false, manual = false;
	unsigned buffers = 4;

	uint32_t roi[4] = {0, 0, 0, 0}; /* x, y, w, h; w 0 = full */
	double gain = 1.0;
	/* The controls last sent with a request (sent: since the start),
	 * and the requests completed since (the stale rule without
	 * metadata). */
	bool sent = false, warned_no_md = false;
	uint32_t sent_exposure_us = 0;
	double sent_gain = 0;
	unsigned since_change = 0;
	bool armed = false;
	struct camera_arming arm = {};
	char *why = nullptr; /* the handle's errmsg (camera_errmsg) */
	size_t whylen = 0;

	/* Bring-up (`ogm camera`): the values --set sent, and the last
	 * completed request's metadata, by control id. */
	std::map<unsigned, ControlValue> user_sent, last_md;

	std::mutex mu;
	std::condition_variable cv;
	std::deque<Request *> done;
	/* the camera's disconnected signal came (libcamera's thread sets
	 * it, under mu for the waits) */
	std::atomic<bool> gone{false};

	void completed(Request *r)
	{
		std::lock_guard<std::mutex> g(mu);
		done.push_back(r);
		cv.notify_one();
	}
	void removed()
	{
		std::lock_guard<std::mutex> g(mu);
		gone = true;
		cv.notify_one();
	}
	int disconnected();
	bool failed_gone(Request *r);
	int run(struct camera *owner, Request *req,
	        std::chrono::steady_clock::time_point deadline, Request **out);
	void teardown();
	int configure(enum camera_pixfmt want, struct camera_info *info);
	int map_buffers();
	int take(struct camera *owner, uint32_t exposure_us, int64_t timeout_us,
	         struct camera_frame *frame);
	int await(struct camera *owner,
	          std::chrono::steady_clock::time_point deadline);
	bool fresh(Request *r, uint32_t exposure_us);
	int check(Request *r, uint32_t exposure_us, bool retake,
	          struct camera_frame *frame, struct camera_stats *st);
	void controls_for(ControlList &cl, uint32_t exposure_us);
};

void lc_camera::teardown()
{
	/* (a disconnected camera refuses stop(); its pipeline has
	 * completed every request by then) */
	if (started && !gone)
		cam->stop();
	started = false;
	sent = false;
	for (auto &m : maps)
		if (m.first)
			munmap(m.first, m.second);
	maps.clear();
	offsets.clear();
	requests.clear();
	if (alloc && stream)
		alloc->free(stream);
	alloc.reset();
	stream = nullptr;
	done.clear();
}

/* Allocate, map and wrap in a request every buffer of the stream. */
int lc_camera::map_buffers()
{
	alloc = std::make_unique<FrameBufferAllocator>(cam);
	if (alloc->allocate(stream) < 0)
		return ogm_errmsg_set(why, whylen, OGM_ERR_NOMEM,
		                      "libcamera: %s: cannot allocate buffers",
		                      cam->id().c_str());
	for (const auto &fb : alloc->buffers(stream)) {
		const FrameBuffer::Plane &p = fb->planes()[0];
		size_t len = p.offset + p.length;
		void *m = mmap(nullptr, len, PROT_READ, MAP_SHARED, p.fd.get(),
		               0);
		if (m == MAP_FAILED)
			return ogm_errmsg_set(why, whylen, OGM_ERR_NOMEM,
			                      "libcamera: %s: mmap: %s",
			                      cam->id().c_str(),
			                      std::strerror(errno));
		maps.emplace_back(m, len);
		offsets.push_back(p.offset);
		std::unique_ptr<Request> r =
		        cam->createRequest(maps.size() - 1);
		if (!r || r->addBuffer(stream, fb.get()) < 0)
			return ogm_errmsg_set(why, whylen, OGM_ERR_CAMERA,
			                      "libcamera: %s: cannot create a "
			                      "request",
			                      cam->id().c_str());
		requests.push_back(std::move(r));
	}
	return OGM_OK;
}

int lc_camera::configure(enum camera_pixfmt want, struct camera_info *info)
{
	teardown();
	/* The raw role first: that is the linear sensor data. */
	bool raw = want == CAMERA_FMT_AUTO || want == CAMERA_FMT_BAYER ||
	           want == CAMERA_FMT_GREY;
	/* a vector converts to both the old StreamRoles and the newer
	 * Span<const StreamRole> parameter */
	std::vector<StreamRole> roles{raw ? StreamRole::Raw
	                                  : StreamRole::StillCapture};
	config = cam->generateConfiguration(roles);
	if (!config || config->empty()) {
		roles = {StreamRole::StillCapture};
		config = cam->generateConfiguration(roles);
		raw = false;
	}
	if (!config || config->empty())
		return ogm_errmsg_set(why, whylen, OGM_ERR_NOT_SUPPORTED,
		                      "libcamera: %s: no stream configuration",
		                      cam->id().c_str());
	StreamConfiguration &sc = config->at(0);
	/* Prefer an unpacked format we can convert, best rank first. */
	const struct pixfmt *best = nullptr;
	PixelFormat best_pf;
	for (const PixelFormat &pf : sc.formats().pixelformats()) {
		const struct pixfmt *f = lc_fmt(pf);
		if (!f || (want != CAMERA_FMT_AUTO && f->family != want))
			continue;
		if (!best || f->rank > best->rank) {
			best = f;
			best_pf = pf;
		}
	}
	if (!best)
		return ogm_errmsg_set(why, whylen, OGM_ERR_NOT_SUPPORTED,
		                      "libcamera: %s: no %s format we can "
		                      "convert (packed CSI-2 raw is not "
		                      "supported)",
		                      cam->id().c_str(),
		                      raw ? "raw" : "processed");
	sc.pixelFormat = best_pf;
	sc.bufferCount = buffers;
	if (config->validate() == CameraConfiguration::Invalid ||
	    lc_fmt(sc.pixelFormat) != best)
		return ogm_errmsg_set(why, whylen, OGM_ERR_NOT_SUPPORTED,
		                      "libcamera: %s: configuration %s refused",
		                      cam->id().c_str(), sc.toString().c_str());
	if (cam->configure(config.get()) < 0)
		return ogm_errmsg_set(why, whylen, OGM_ERR_CAMERA,
		                      "libcamera: %s: configure failed",
		                      cam->id().c_str());
	fmt = best;
	stream = sc.stream();
	int err = map_buffers();
	if (err)
		return err;
	uint32_t ow, oh, nc;
	pixfmt_out_size(fmt, sc.size.width, sc.size.height, &ow, &oh, &nc);
	info->max_width = ow;
	info->max_height = oh;
	info->has_raw = fmt->encoding == CAMERA_ENC_LINEAR;
	pixfmt_sensor_default(&info->sensor, fmt->bits);
	log_debug("libcamera: %s: %s", cam->id().c_str(),
	          sc.toString().c_str());
	return OGM_OK;
}

/* Does completed request r carry the controls of the last change? From
 * its metadata where the pipeline reports ExposureTime, else by the
 * number of requests completed since the change (see the file comment). */
bool lc_camera::fresh(Request *r, uint32_t exposure_us)
{
	const ControlList &md = r->metadata();
	auto et = md.get(controls::ExposureTime);
	auto ag = md.get(controls::AnalogueGain);

	since_change++;
	if (!manual)
		return true;
	if (et)
		return matches(exposure_us, *et) &&
		       (!ag || std::fabs(*ag - gain) <= 0.02 * gain);
	if (!warned_no_md)
		log_debug("libcamera: %s reports no ExposureTime: frames are "
		          "taken from the %uth request after a change",
		          cam->id().c_str(), LC_PIPELINE_FRAMES + 1);
	warned_no_md = true;
	return since_change > LC_PIPELINE_FRAMES;
}

/* A completed request: 1 to retake (wrong or possibly old exposure,
 * failed), else the result of converting its buffer into frame. */
int lc_camera::check(Request *r, uint32_t exposure_us, bool retake,
                     struct camera_frame *frame, struct camera_stats *st)
{
	if (r->status() != Request::RequestComplete) {
		st->discarded++;
		return 1;
	}
	bool ok = fresh(r, exposure_us);
	auto et = r->metadata().get(controls::ExposureTime);
	FrameBuffer *fb = r->buffers().begin()->second;
	const FrameMetadata &fm = fb->metadata();
	if (fm.status != FrameMetadata::FrameSuccess || !ok) {
		if (!ok)
			log_debug("libcamera: frame %u exposed %d us (-1: not "
			          "reported), request %u after the change to "
			          "%u us: retake",
			          fm.sequence, et ? *et : -1, since_change,
			          exposure_us);
		st->discarded++;
		if (retake)
			st->retakes++;
		return 1;
	}
	size_t idx = (size_t)r->cookie();
	const uint8_t *px = (const uint8_t *)maps[idx].first + offsets[idx];
	const StreamConfiguration &sc = config->at(0);
	int err = pixfmt_convert(fmt, px, fm.planes()[0].bytesused,
	                         sc.size.width, sc.size.height, sc.stride,
	                         roi[0], roi[1], roi[2], roi[3], frame);
	if (err)
		return err;
	frame->driver_seq = fm.sequence;
	frame->exposure_us = et ? (uint32_t)*et : exposure_us;
	frame->exposure_reported = et ? 1 : 0;
	return OGM_OK;
}

/* Wait for a completed request until deadline, keeping the rig alive
 * (camera_keepalive) every CAMERA_KEEPALIVE_US: OGM_OK with one in done,
 * OGM_ERR_TIMEOUT, OGM_ERR_DISCONNECTED (the camera went away: its
 * reason set), or the keepalive's error. */
int lc_camera::await(struct camera *owner,
                     std::chrono::steady_clock::time_point deadline)
{
	std::unique_lock<std::mutex> lk(mu);

	for (;;) {
		auto step = std::chrono::steady_clock::now() +
		            std::chrono::microseconds(CAMERA_KEEPALIVE_US);
		if (cv.wait_until(lk, step < deadline ? step : deadline,
		                  [this] { return !done.empty() || gone; })) {
			if (!done.empty())
				return OGM_OK;
			lk.unlock();
			return disconnected();
		}
		if (std::chrono::steady_clock::now() >= deadline)
			return OGM_ERR_TIMEOUT;
		lk.unlock();
		int err = camera_keepalive(owner);
		lk.lock();
		if (err)
			return err;
	}
}

int lc_camera::disconnected()
{
	return ogm_errmsg_set(why, whylen, OGM_ERR_DISCONNECTED,
	                      "libcamera: %s: the camera was disconnected",
	                      cam->id().c_str());
}

/* A request that failed (cancelled: the pipeline could not queue it; a
 * buffer error): is the camera gone? The kernel fails the buffers at once
 * when a device is unplugged, and libcamera's disconnected signal follows
 * when udev reports the removal, so it is awaited for a moment. */
bool lc_camera::failed_gone(Request *r)
{
	FrameBuffer *fb = r->buffers().begin()->second;
	if (r->status() == Request::RequestComplete &&
	    fb->metadata().status == FrameMetadata::FrameSuccess)
		return false;
	std::unique_lock<std::mutex> lk(mu);
	return cv.wait_for(lk, std::chrono::seconds(2),
	                   [this] { return gone.load(); });
}

/* Queue req and wait for a completed request until deadline (*out), see
 * await. On a timeout the camera is stopped (which cancels what we still
 * own), so the next request starts afresh. */
int lc_camera::run(struct camera *owner, Request *req,
                   std::chrono::steady_clock::time_point deadline,
                   Request **out)
{
	if (gone)
		return disconnected();
	if (!started) {
		if (cam->start() < 0)
			return gone ? disconnected()
			            : ogm_errmsg_set(
			                      why, whylen, OGM_ERR_CAMERA,
			                      "libcamera: %s: cannot start",
			                      cam->id().c_str());
		started = true;
	}
	if (cam->queueRequest(req) < 0)
		return gone ? disconnected()
		            : ogm_errmsg_set(why, whylen, OGM_ERR_CAMERA,
		                             "libcamera: %s: cannot queue a "
		                             "request",
		                             cam->id().c_str());
	int waited = await(owner, deadline);
	if (waited == OGM_ERR_DISCONNECTED)
		return waited;
	if (waited) {
		cam->stop();
		started = false;
		sent = false; /* sent again, counted again */
		done.clear();
		return waited; /* TIMEOUT (said by the caller), or the reason set */
	}
	std::lock_guard<std::mutex> g(mu);
	*out = done.front();
	done.pop_front();
	last_md.clear();
	for (const auto &[id, v] : (*out)->metadata())
		last_md[id] = v;
	return OGM_OK;
}

/* The manual controls into a request's list, only when they differ from
 * those last sent: the change restarts the stale rule's count. */
void lc_camera::controls_for(ControlList &cl, uint32_t exposure_us)
{
	if (!manual ||
	    (sent && sent_exposure_us == exposure_us && sent_gain == gain))
		return;
#if OGM_LC_VERSION >= 500
	cl.set(controls::ExposureTimeMode, controls::ExposureTimeModeManual);
	cl.set(controls::AnalogueGainMode, controls::AnalogueGainModeManual);
#else
	cl.set(controls::AeEnable, false);
#endif
	cl.set(controls::ExposureTime, (int32_t)exposure_us);
	cl.set(controls::AnalogueGain, (float)gain);
	sent = true;
	sent_exposure_us = exposure_us;
	sent_gain = gain;
	since_change = 0;
}

/* Take one frame with manual exposure_us and the gain set: a frame that
 * does not carry them (fresh: by its metadata, or too soon after the
 * change) is dropped and retaken, up to LC_MAX_RETAKES times. The ROI is
 * cut in software. OGM_ERR_TIMEOUT, OGM_ERR_DROPPED (still wrong after
 * the retakes), OGM_ERR_CAMERA. */
int lc_camera::take(struct camera *owner, uint32_t exposure_us,
                    int64_t timeout_us, struct camera_frame *frame)
{
	struct camera_stats *st = &owner->stats;
	auto deadline = std::chrono::steady_clock::now() +
	                std::chrono::microseconds(timeout_us);
	Request *req = requests[0].get();
	for (unsigned attempt = 0; attempt <= LC_MAX_RETAKES; attempt++) {
		req->reuse(Request::ReuseBuffers);
		controls_for(req->controls(), exposure_us);
		Request *r = nullptr;
		int err = run(owner, req, deadline, &r);
		if (err == OGM_ERR_TIMEOUT)
			return ogm_errmsg_set(why, whylen, OGM_ERR_TIMEOUT,
			                      "libcamera: %s: no frame within "
			                      "%lld us",
			                      cam->id().c_str(),
			                      (long long)timeout_us);
		if (err)
			return err;
		if (failed_gone(r))
			return disconnected();
		err = check(r, exposure_us, attempt > 0, frame, st);
		if (err <= 0)
			return err;
	}
	return ogm_errmsg_set(why, whylen, OGM_ERR_DROPPED,
	                      "libcamera: %s: exposure still not %u us after "
	                      "%u retakes",
	                      cam->id().c_str(), exposure_us, LC_MAX_RETAKES);
}

/* "FORMAT:WxH" of every pixel format the camera offers for its raw role
 * (all of them, for the UVC pipeline), at its largest size, into
 * in->formats as far as it fits; has_raw if one of them is linear. */
void describe_formats(const std::shared_ptr<Camera> &cam,
                      struct camera_info *in)
{
	std::vector<StreamRole> roles{StreamRole::Raw};
	std::unique_ptr<CameraConfiguration> cfg =
	        cam->generateConfiguration(roles);
	if (!cfg || cfg->empty())
		return;
	const StreamFormats &sf = cfg->at(0).formats();
	size_t used = 0;
	for (const PixelFormat &pf : sf.pixelformats()) {
		const struct pixfmt *f = lc_fmt(pf);
		if (f && f->encoding == CAMERA_ENC_LINEAR)
			in->has_raw = 1;
		Size big;
		for (const Size &z : sf.sizes(pf))
			if (z.width * z.height > big.width * big.height)
				big = z;
		char item[64];
		int n = std::snprintf(item, sizeof item, "%s%s:%ux%u",
		                      used ? " " : "", pf.toString().c_str(),
		                      big.width, big.height);
		if (n < 0 || used + (size_t)n >= sizeof in->formats)
			break;
		std::memcpy(in->formats + used, item, (size_t)n + 1);
		used += (size_t)n;
	}
}

void describe(const std::shared_ptr<Camera> &cam, struct camera_info *in)
{
	std::memset(in, 0, sizeof(*in));
	std::snprintf(in->uri, sizeof(in->uri), "libcamera:%s",
	              cam->id().c_str());
	const auto model = cam->properties().get(properties::Model);
	std::snprintf(in->name, sizeof(in->name), "%s",
	              model ? model->c_str() : cam->id().c_str());
	std::snprintf(in->driver, sizeof(in->driver), "libcamera");
	const auto size = cam->properties().get(properties::PixelArraySize);
	if (size) {
		in->max_width = size->width;
		in->max_height = size->height;
	}
	const ControlInfoMap &ctrls = cam->controls();
	auto e = ctrls.find(&controls::ExposureTime);
	in->has_exposure_control = e != ctrls.end();
	if (e != ctrls.end()) {
		in->min_exposure_us = (uint32_t)e->second.min().get<int32_t>();
		in->max_exposure_us = (uint32_t)e->second.max().get<int32_t>();
	}
	/* libcamera's multiplier: for UVC, 1.0 is the camera's default
	 * gain and the rest a guess of the pipeline's (UVC has no unit) */
	auto g = ctrls.find(&controls::AnalogueGain);
	if (g != ctrls.end()) {
		in->min_gain = g->second.min().get<float>();
		in->max_gain = g->second.max().get<float>();
	}
	in->has_hw_trigger = 0;
	describe_formats(cam, in);
	pixfmt_sensor_default(&in->sensor, 16);
}

/* ---- controls (`ogm camera`) ------------------------------------------
 *
 * The camera's ControlInfoMap, in libcamera's names, settable; its
 * properties (Model, PixelArraySize, ...) read-only beside them. A value
 * is the last completed request's metadata where it carries the control,
 * else what --set sent, else the control's default: the origin says
 * which. A set goes out with one request at once (libcamera applies
 * controls only with requests); a pipeline that refuses it cancels the
 * request, and one whose metadata does not report the control leaves it
 * unconfirmed, which is said. */

/* A scalar's value as a number (bool 0/1); NaN for anything else. */
double ctl_num(const ControlValue &v)
{
	if (v.isArray())
		return NAN;
	switch (v.type()) {
	case ControlTypeBool:
		return v.get<bool>() ? 1 : 0;
	case ControlTypeByte:
		return v.get<uint8_t>();
	case ControlTypeInteger32:
		return v.get<int32_t>();
	case ControlTypeInteger64:
		return (double)v.get<int64_t>();
	case ControlTypeFloat:
		return v.get<float>();
	default:
		return NAN;
	}
}

std::string ctl_text(const ControlValue &v)
{
	char b[40];
	double d = ctl_num(v);

	if (v.type() == ControlTypeNone)
		return "";
	if (std::isnan(d))
		return v.toString();
	if (v.type() == ControlTypeBool)
		return d ? "true" : "false";
	std::snprintf(b, sizeof b, "%.*g",
	              v.type() == ControlTypeFloat ? 6 : 19, d);
	return b;
}

void ctl_copy(char *dst, size_t n, const std::string &src)
{
	std::snprintf(dst, n, "%s", src.c_str());
}

enum camera_control_type ctl_type(const ControlId *id, const ControlInfo *info)
{
	if (id->type() == ControlTypeBool)
		return CAMERA_CTRL_BOOL;
	if (info && !info->values().empty())
		return CAMERA_CTRL_ENUM;
	switch (id->type()) {
	case ControlTypeByte:
	case ControlTypeInteger32:
	case ControlTypeInteger64:
		return CAMERA_CTRL_INT;
	case ControlTypeFloat:
		return CAMERA_CTRL_FLOAT;
	default:
		return CAMERA_CTRL_STRING;
	}
}

/* A control of the ControlInfoMap into *o with its value and origin. */
void ctl_fill(const lc_camera *c, const ControlId *id, const ControlInfo &info,
              struct camera_control *o)
{
	std::memset(o, 0, sizeof *o);
	ctl_copy(o->name, sizeof o->name, id->name());
	o->type = ctl_type(id, &info);
	o->writable = 1;
	if (info.min().type() != ControlTypeNone)
		ctl_copy(o->min, sizeof o->min, ctl_text(info.min()));
	if (info.max().type() != ControlTypeNone)
		ctl_copy(o->max, sizeof o->max, ctl_text(info.max()));
	if (id->id() == controls::ExposureTime.id())
		ctl_copy(o->unit, sizeof o->unit, "us");
	if (o->type == CAMERA_CTRL_ENUM) {
		std::string ch;
		for (const ControlValue &v : info.values())
			ch += (ch.empty() ? "" : "\n") + ctl_text(v);
		ctl_copy(o->choices, sizeof o->choices, ch);
	}
	auto md = c->last_md.find(id->id());
	auto us = c->user_sent.find(id->id());
	if (md != c->last_md.end()) {
		ctl_copy(o->value, sizeof o->value, ctl_text(md->second));
		ctl_copy(o->origin, sizeof o->origin, "metadata");
	} else if (us != c->user_sent.end()) {
		ctl_copy(o->value, sizeof o->value, ctl_text(us->second));
		ctl_copy(o->origin, sizeof o->origin, "sent");
	} else if (info.def().type() != ControlTypeNone) {
		ctl_copy(o->value, sizeof o->value, ctl_text(info.def()));
		ctl_copy(o->origin, sizeof o->origin, "default");
	}
}

/* A property (read-only) into *o. */
void prop_fill(unsigned idnum, const ControlValue &v, struct camera_control *o)
{
	auto it = properties::properties.find(idnum);
	std::memset(o, 0, sizeof *o);
	if (it != properties::properties.end()) {
		ctl_copy(o->name, sizeof o->name, it->second->name());
		o->type = ctl_type(it->second, nullptr);
	} else {
		std::snprintf(o->name, sizeof o->name, "property-%u", idnum);
		o->type = CAMERA_CTRL_STRING;
	}
	ctl_copy(o->value, sizeof o->value, ctl_text(v));
	o->writable = 0;
}

/* Call f(camera_control) for each control, then each property. */
template <typename F> void ctl_each(const lc_camera *c, F f)
{
	std::vector<std::pair<std::string, struct camera_control>> all;
	struct camera_control o;

	for (const auto &[id, info] : c->cam->controls()) {
		ctl_fill(c, id, info, &o);
		all.emplace_back(o.name, o);
	}
	/* libcamera's maps are unordered: by name, the controls first */
	std::sort(all.begin(), all.end(), [](const auto &a, const auto &b) {
		return a.first < b.first;
	});
	size_t nctl = all.size();
	for (const auto &[idnum, v] : c->cam->properties()) {
		prop_fill(idnum, v, &o);
		all.emplace_back(o.name, o);
	}
	std::sort(
	        all.begin() + (long)nctl, all.end(),
	        [](const auto &a, const auto &b) { return a.first < b.first; });
	for (const auto &p : all)
		f(p.second);
}

/* text -> a value of id's type within info's range (or one of its
 * values); the reason into why. */
int ctl_parse(const lc_camera *c, const ControlId *id, const ControlInfo &info,
              const char *text, ControlValue *out)
{
	const char *cid = c->cam->id().c_str(), *name = id->name().c_str();
	char *end = nullptr;
	double d;

	errno = 0;
	if (id->type() == ControlTypeBool) {
		static const char *const t[] = {"1", "true", "on", "yes"};
		static const char *const f[] = {"0", "false", "off", "no"};
		for (int i = 0; i < 4; i++) {
			if (!strcasecmp(text, t[i])) {
				*out = ControlValue(true);
				return OGM_OK;
			}
			if (!strcasecmp(text, f[i])) {
				*out = ControlValue(false);
				return OGM_OK;
			}
		}
		return ogm_errmsg_set(c->why, c->whylen, OGM_ERR_RANGE,
		                      "libcamera: %s: %s is a boolean: true or "
		                      "false, not '%s'",
		                      cid, name, text);
	}
	bool isfloat = id->type() == ControlTypeFloat;
	if (!isfloat && id->type() != ControlTypeByte &&
	    id->type() != ControlTypeInteger32 &&
	    id->type() != ControlTypeInteger64)
		return ogm_errmsg_set(c->why, c->whylen, OGM_ERR_NOT_SUPPORTED,
		                      "libcamera: %s: %s is not a number or a "
		                      "boolean: ogm camera cannot set it",
		                      cid, name);
	d = isfloat ? std::strtod(text, &end)
	            : (double)std::strtoll(text, &end, 10);
	if (end == text || *end || errno || !std::isfinite(d))
		return ogm_errmsg_set(
		        c->why, c->whylen, OGM_ERR_RANGE,
		        "libcamera: %s: %s wants %s, not '%s'", cid, name,
		        isfloat ? "a number" : "an integer", text);
	bool in = true;
	std::string range;
	if (!info.values().empty()) {
		in = false;
		for (const ControlValue &v : info.values()) {
			in = in || ctl_num(v) == d;
			range += (range.empty() ? "one of " : ", ") +
			         ctl_text(v);
		}
	} else {
		double lo = ctl_num(info.min()), hi = ctl_num(info.max());
		in = !(d < lo) && !(d > hi); /* NaN: no bound */
		range = ctl_text(info.min()) + ".." + ctl_text(info.max());
	}
	if (!in)
		return ogm_errmsg_set(c->why, c->whylen, OGM_ERR_RANGE,
		                      "libcamera: %s: %s=%s is outside %s", cid,
		                      name, text, range.c_str());
	if (isfloat)
		*out = ControlValue((float)d);
	else if (id->type() == ControlTypeByte)
		*out = ControlValue((uint8_t)d);
	else if (id->type() == ControlTypeInteger32)
		*out = ControlValue((int32_t)d);
	else
		*out = ControlValue((int64_t)d);
	return OGM_OK;
}

/* Send id = v with one request now: OGM_ERR_STATE if the pipeline
 * refused it (cancelled the request), a warning if its metadata does not
 * confirm it. */
int ctl_apply(struct camera *owner, lc_camera *c, const ControlId *id,
              const ControlValue &v)
{
	const char *cid = c->cam->id().c_str(), *name = id->name().c_str();
	Request *req = c->requests[0].get(), *r = nullptr;

	req->reuse(Request::ReuseBuffers);
	req->controls().set(id->id(), v);
	int err = c->run(
	        owner, req,
	        std::chrono::steady_clock::now() + std::chrono::seconds(5), &r);
	if (err == OGM_ERR_TIMEOUT)
		return ogm_errmsg_set(c->why, c->whylen, OGM_ERR_TIMEOUT,
		                      "libcamera: %s: the request with %s did "
		                      "not complete within 5 s",
		                      cid, name);
	if (err)
		return err;
	if (r->status() == Request::RequestCancelled) {
		if (c->failed_gone(r))
			return c->disconnected();
		return ogm_errmsg_set(c->why, c->whylen, OGM_ERR_STATE,
		                      "libcamera: %s: the pipeline refused "
		                      "%s=%s (it cancelled the request; a "
		                      "manual control while its automatic mode "
		                      "is on is refused so)",
		                      cid, name, ctl_text(v).c_str());
	}
	c->user_sent[id->id()] = v;
	c->sent = false; /* the capture's own controls go out again */
	auto md = c->last_md.find(id->id());
	if (md == c->last_md.end())
		log_warn("libcamera: %s: %s=%s went out with a request, but "
		         "the pipeline's metadata does not report %s: not "
		         "confirmed",
		         cid, name, ctl_text(v).c_str(), name);
	else if (ctl_num(md->second) != ctl_num(v))
		log_warn("libcamera: %s: %s=%s sent, the pipeline reports %s",
		         cid, name, ctl_text(v).c_str(),
		         ctl_text(md->second).c_str());
	return OGM_OK;
}

void lc_free(lc_camera *c)
{
	if (!c)
		return;
	c->teardown();
	if (c->cam) {
		c->cam->requestCompleted.disconnect(c);
		c->cam->disconnected.disconnect(c);
		if (c->acquired)
			c->cam->release();
	}
	c->config.reset();
	c->cam.reset();
	delete c;
	manager_put();
}

/* Acquire camera `id` ("" = the first), configure its raw stream where it
 * has one (else a still-capture RGB/YUYV stream, marked non-linear) and
 * fill *info. OGM_ERR_NODEV if there is no such camera, OGM_ERR_BUSY if
 * another process holds it, OGM_ERR_NOT_SUPPORTED if it has no manual
 * exposure (unless allow_no_exposure_control) or no convertible format;
 * the reason goes into msg, which the camera keeps for later failures. */
int lc_acquire(const char *id, unsigned buffers, int allow_no_exposure_control,
               lc_camera **out, struct camera_info *info, char *msg, size_t len)
{
	lc_camera *c = nullptr;
	int err = OGM_OK;

	try {
		int r = manager_get();
		if (r < 0)
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_NODEV,
			        "libcamera: camera manager did not "
			        "start: %s",
			        std::strerror(-r));
		c = new lc_camera;
		c->why = msg;
		c->whylen = len;
		c->buffers = buffers ? buffers : 4;
		if (id[0])
			c->cam = manager->get(id);
		else if (!manager->cameras().empty())
			c->cam = manager->cameras()[0];
		if (!c->cam) {
			err = ogm_errmsg_set(msg, len, OGM_ERR_NODEV,
			                     "libcamera %s: %s",
			                     camera_libcamera_version(),
			                     id[0] ? "no camera with that id"
			                           : "no cameras found");
			goto fail;
		}
		if (c->cam->acquire() < 0) {
			err = ogm_errmsg_set(msg, len, OGM_ERR_BUSY,
			                     "libcamera: %s is in use",
			                     c->cam->id().c_str());
			goto fail;
		}
		c->acquired = true;
		describe(c->cam, info);
		c->manual = info->has_exposure_control;
		if (!c->manual && !allow_no_exposure_control) {
			err = ogm_errmsg_set(msg, len, OGM_ERR_NOT_SUPPORTED,
			                     "libcamera: %s has no "
			                     "ExposureTime control: its "
			                     "exposure cannot be set manually, "
			                     "so an exposure "
			                     "bracket would be meaningless; "
			                     "refused (the plan "
			                     "may allow it for tests)",
			                     c->cam->id().c_str());
			goto fail;
		}
		c->cam->requestCompleted.connect(c, &lc_camera::completed);
		c->cam->disconnected.connect(c, &lc_camera::removed);
		err = c->configure(CAMERA_FMT_AUTO, info);
		if (err)
			goto fail;
		*out = c;
		return OGM_OK;
	} catch (const std::bad_alloc &) {
		err = ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                     "libcamera: out of memory");
	} catch (const std::exception &e) {
		err = ogm_errmsg_set(msg, len, OGM_ERR_CAMERA, "libcamera: %s",
		                     e.what());
	}
fail:
	lc_free(c);
	if (!c)
		manager_put();
	return err;
}

} // namespace

extern "C" const char *camera_libcamera_version(void)
{
	static char v[24];
	std::snprintf(v, sizeof(v), "%d.%d.%d", LIBCAMERA_VERSION_MAJOR,
	              LIBCAMERA_VERSION_MINOR, LIBCAMERA_VERSION_PATCH);
	return v;
}

/* ---- the operations (internal.h), with C linkage --------------------- */

extern "C" {

/* Cameras libcamera finds. With none, logs that and returns OGM_OK with
 * *count 0; if the camera manager cannot start, logs why and returns
 * OGM_OK too (listing must not fail for it). */
static int lc_list(struct camera_info *out, size_t max, size_t *count)
{
	*count = 0;
	try {
		int r = manager_get();
		if (r < 0) {
			log_info("libcamera %s: camera manager did not start: "
			         "%s",
			         camera_libcamera_version(), std::strerror(-r));
			return OGM_OK;
		}
		size_t n = 0;
		{
			/* the cameras are released before the manager
			 * stops (it stops only unused ones) */
			auto cams = manager->cameras();
			if (cams.empty())
				log_info("libcamera %s: no cameras found",
				         camera_libcamera_version());
			for (const auto &c : cams) {
				if (n < max)
					describe(c, &out[n]);
				n++;
			}
		}
		*count = n;
		manager_put();
	} catch (const std::exception &e) {
		/* Listing survives it: camera_list goes on with the other
		 * backends. */
		log_warn("libcamera: %s", e.what());
		return OGM_ERR_CAMERA;
	}
	return OGM_OK;
}

static int lc_open(struct camera *cam, const char *path)
{
	lc_camera *c = nullptr;
	int err = lc_acquire(path, cam->opts.buffers,
	                     cam->opts.allow_no_exposure_control, &c,
	                     &cam->info, cam->errmsg, sizeof cam->errmsg);

	if (err)
		return err;
	cam->priv = c;
	return OGM_OK;
}

static void lc_close(struct camera *cam)
{
	lc_free(static_cast<lc_camera *>(cam->priv));
}

static int lc_set_roi(struct camera *cam, uint32_t x, uint32_t y, uint32_t w,
                      uint32_t h)
{
	lc_camera *c = static_cast<lc_camera *>(cam->priv);

	c->roi[0] = x;
	c->roi[1] = y;
	c->roi[2] = w;
	c->roi[3] = h;
	return OGM_OK;
}

static int lc_set_format(struct camera *cam, enum camera_pixfmt fmt)
{
	lc_camera *c = static_cast<lc_camera *>(cam->priv);

	std::memset(c->roi, 0, sizeof(c->roi));
	try {
		return c->configure(fmt, &cam->info);
	} catch (const std::exception &e) {
		return camera_fail(cam, OGM_ERR_CAMERA, "libcamera: %s",
		                   e.what());
	}
}

static int lc_set_gain(struct camera *cam, double gain)
{
	static_cast<lc_camera *>(cam->priv)->gain = gain;
	return OGM_OK;
}

static int lc_set_exposure(struct camera *cam, uint32_t us, uint32_t *actual)
{
	lc_camera *c = static_cast<lc_camera *>(cam->priv);

	/* the capture sets the exposure before each frame: where a V4L2
	 * camera's write fails once it is unplugged, this says so */
	if (c->gone)
		return c->disconnected();
	if ((cam->info.min_exposure_us && us < cam->info.min_exposure_us) ||
	    (cam->info.max_exposure_us && us > cam->info.max_exposure_us))
		return camera_fail(
		        cam, OGM_ERR_RANGE,
		        "libcamera: exposure %u us outside %u..%u us", us,
		        cam->info.min_exposure_us, cam->info.max_exposure_us);
	*actual = us;
	return OGM_OK;
}

static int lc_arm(struct camera *cam, const struct camera_arming *arm)
{
	lc_camera *c = static_cast<lc_camera *>(cam->priv);

	if (arm->mode != CAMERA_TRIGGER_NONE)
		return camera_fail(cam, OGM_ERR_NOT_SUPPORTED,
		                   "libcamera: no hardware trigger input; use "
		                   "software capture (trigger: none)");
	c->arm = *arm;
	c->armed = true;
	return OGM_OK;
}

static int lc_wait(struct camera *cam, int64_t timeout_us,
                   struct camera_frame *frame)
{
	lc_camera *c = static_cast<lc_camera *>(cam->priv);
	int err;

	if (!c->armed)
		return camera_fail(cam, OGM_ERR_STATE,
		                   "libcamera: wait without an arm");
	c->armed = false;
	try {
		err = c->take(cam, c->arm.exposure_us, timeout_us, frame);
	} catch (const std::bad_alloc &) {
		return camera_fail(cam, OGM_ERR_NOMEM,
		                   "libcamera: out of memory");
	} catch (const std::exception &e) {
		return camera_fail(cam, OGM_ERR_CAMERA, "libcamera: %s",
		                   e.what());
	}
	if (err)
		return err;
	frame->seq = c->arm.seq;
	frame->timestamp_us = (int64_t)clock_now_us(NULL); /* monotonic */
	return OGM_OK;
}

static int lc_controls(struct camera *cam, struct camera_control *out,
                       size_t max, size_t *count)
{
	const lc_camera *c = static_cast<lc_camera *>(cam->priv);
	size_t n = 0;

	try {
		ctl_each(c, [&](const struct camera_control &o) {
			if (n < max)
				out[n] = o;
			n++;
		});
	} catch (const std::exception &e) {
		return camera_fail(cam, OGM_ERR_CAMERA, "libcamera: %s",
		                   e.what());
	}
	*count = n;
	return OGM_OK;
}

static int lc_get_control(struct camera *cam, const char *name,
                          struct camera_control *out)
{
	const lc_camera *c = static_cast<lc_camera *>(cam->priv);
	bool found = false;

	try {
		ctl_each(c, [&](const struct camera_control &o) {
			if (!found && !std::strcmp(o.name, name)) {
				*out = o;
				found = true;
			}
		});
	} catch (const std::exception &e) {
		return camera_fail(cam, OGM_ERR_CAMERA, "libcamera: %s",
		                   e.what());
	}
	if (!found)
		return camera_fail(cam, OGM_ERR_NOT_FOUND,
		                   "libcamera: %s has no control '%s' (`ogm "
		                   "camera URI` lists them)",
		                   c->cam->id().c_str(), name);
	return OGM_OK;
}

static int lc_set_control(struct camera *cam, const char *name,
                          const char *value)
{
	lc_camera *c = static_cast<lc_camera *>(cam->priv);

	try {
		for (const auto &[id, info] : c->cam->controls()) {
			if (id->name() != name)
				continue;
			ControlValue v;
			int err = ctl_parse(c, id, info, value, &v);
			return err ? err : ctl_apply(cam, c, id, v);
		}
		struct camera_control o;
		if (!lc_get_control(cam, name, &o))
			return camera_fail(cam, OGM_ERR_STATE,
			                   "libcamera: %s: %s is a property of "
			                   "the camera: read-only",
			                   c->cam->id().c_str(), name);
		return OGM_ERR_NOT_FOUND; /* the reason is set */
	} catch (const std::exception &e) {
		return camera_fail(cam, OGM_ERR_CAMERA, "libcamera: %s",
		                   e.what());
	}
}

static int64_t lc_overhead(const struct camera *cam, uint32_t exposure_us)
{
	(void)cam;
	/* Retakes while the pipeline catches up: a few more exposures. */
	return 3 * (int64_t)exposure_us + 200000;
}

/* C++17 has no designated initialisers: in struct camera_ops order. */
const struct camera_ops camera_libcamera_ops = {
        "libcamera",     /* scheme */
        lc_list,         /* list */
        lc_open,         /* open */
        lc_close,        /* close */
        lc_set_roi,      /* set_roi */
        lc_set_format,   /* set_format */
        lc_set_gain,     /* set_gain */
        lc_set_exposure, /* set_exposure */
        lc_arm,          /* arm */
        lc_wait,         /* wait */
        lc_overhead,     /* overhead_us */
        lc_controls,     /* controls */
        lc_get_control,  /* get_control */
        lc_set_control,  /* set_control */
};

} /* extern "C" */
