/* camera_libcamera.cpp - libcamera backend (C++ behind camera_libcamera.h)
 *
 * Manual exposure: before libcamera 0.5 the AGC is turned off with
 * AeEnable = false; from 0.5 on, ExposureTimeMode/AnalogueGainMode =
 * Manual replace it. The choice is made at compile time from
 * <libcamera/version.h>, so one source builds against Debian 12's 0.0.3
 * and bookworm-backports' newer releases.
 *
 * One request is in flight at a time: the frame that comes back carries
 * the controls the pipeline actually applied in its metadata. Pipelines
 * apply controls a few frames late, so the first frames after a change
 * usually report the old exposure: those are dropped and the request is
 * queued again, until the metadata matches or max_retakes is used up.
 *
 * Pixels are converted by the V4L2 backend's converter (libcamera's
 * unpacked raw formats have the same layout as V4L2's).
 */
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <sys/mman.h>

#include <linux/videodev2.h>

#include <libcamera/libcamera.h>
#include <libcamera/version.h>

#include "camera/camera_libcamera.h"

extern "C" {
#include "camera/camera_v4l2.h" // camera_v4l2_convert, camera_v4l2_fmt_find
#include "util/log.h"
#include "ogm_err.h"
}

#define OGM_LC_VERSION                                                         \
	(LIBCAMERA_VERSION_MAJOR * 10000 + LIBCAMERA_VERSION_MINOR * 100 +     \
	 LIBCAMERA_VERSION_PATCH)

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
const struct camera_v4l2_fmt *lc_fmt(const PixelFormat &pf)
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
			return camera_v4l2_fmt_find(m.fourcc);
	return nullptr;
}

bool matches(uint32_t want_us, int32_t got_us)
{
	/* Sensors quantise exposure to whole lines (tens of us); accept
	 * 1% or 100 us, whichever is larger. */
	double d = std::fabs((double)got_us - (double)want_us);
	return d <= 100.0 || d <= 0.01 * want_us;
}

} // namespace

struct camera_lc {
	std::shared_ptr<Camera> cam;
	std::unique_ptr<CameraConfiguration> config;
	std::unique_ptr<FrameBufferAllocator> alloc;
	Stream *stream = nullptr;
	const struct camera_v4l2_fmt *fmt = nullptr;
	std::vector<std::unique_ptr<Request>> requests;
	std::vector<std::pair<void *, size_t>> maps; /* per buffer */
	std::vector<size_t> offsets;
	bool acquired = false, started = false, manual = false;
	unsigned buffers = 4;

	std::mutex mu;
	std::condition_variable cv;
	std::deque<Request *> done;

	void completed(Request *r)
	{
		std::lock_guard<std::mutex> g(mu);
		done.push_back(r);
		cv.notify_one();
	}
	void teardown();
	int configure(enum camera_pixfmt want, struct camera_info *info);
};

void camera_lc::teardown()
{
	if (started)
		cam->stop();
	started = false;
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

int camera_lc::configure(enum camera_pixfmt want, struct camera_info *info)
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
		return OGM_ERR_NOT_SUPPORTED;
	StreamConfiguration &sc = config->at(0);
	/* Prefer an unpacked format we can convert, best rank first. */
	const struct camera_v4l2_fmt *best = nullptr;
	PixelFormat best_pf;
	for (const PixelFormat &pf : sc.formats().pixelformats()) {
		const struct camera_v4l2_fmt *f = lc_fmt(pf);
		if (!f || (want != CAMERA_FMT_AUTO && f->family != want))
			continue;
		if (!best || f->rank > best->rank) {
			best = f;
			best_pf = pf;
		}
	}
	if (!best) {
		log_error("libcamera: %s: no %s format we can convert (packed "
		          "CSI-2 raw is not supported)",
		          cam->id().c_str(), raw ? "raw" : "processed");
		return OGM_ERR_NOT_SUPPORTED;
	}
	sc.pixelFormat = best_pf;
	sc.bufferCount = buffers;
	if (config->validate() == CameraConfiguration::Invalid ||
	    lc_fmt(sc.pixelFormat) != best) {
		log_error("libcamera: %s: configuration %s refused",
		          cam->id().c_str(), sc.toString().c_str());
		return OGM_ERR_NOT_SUPPORTED;
	}
	if (cam->configure(config.get()) < 0)
		return OGM_ERR_CAMERA;
	fmt = best;
	stream = sc.stream();
	alloc = std::make_unique<FrameBufferAllocator>(cam);
	if (alloc->allocate(stream) < 0)
		return OGM_ERR_NOMEM;
	for (const auto &fb : alloc->buffers(stream)) {
		const FrameBuffer::Plane &p = fb->planes()[0];
		size_t len = p.offset + p.length;
		void *m = mmap(nullptr, len, PROT_READ, MAP_SHARED, p.fd.get(),
		               0);
		if (m == MAP_FAILED)
			return OGM_ERR_NOMEM;
		maps.emplace_back(m, len);
		offsets.push_back(p.offset);
		std::unique_ptr<Request> r =
		        cam->createRequest(maps.size() - 1);
		if (!r || r->addBuffer(stream, fb.get()) < 0)
			return OGM_ERR_CAMERA;
		requests.push_back(std::move(r));
	}
	uint32_t ow, oh, nc;
	camera_v4l2_out_size(fmt, sc.size.width, sc.size.height, &ow, &oh, &nc);
	info->max_width = ow;
	info->max_height = oh;
	info->has_raw = fmt->encoding == CAMERA_ENC_LINEAR;
	camera_sensor_default(&info->sensor, fmt->bits);
	log_debug("libcamera: %s: %s", cam->id().c_str(),
	          sc.toString().c_str());
	return OGM_OK;
}

extern "C" const char *camera_lc_version(void)
{
	static char v[24];
	std::snprintf(v, sizeof(v), "%d.%d.%d", LIBCAMERA_VERSION_MAJOR,
	              LIBCAMERA_VERSION_MINOR, LIBCAMERA_VERSION_PATCH);
	return v;
}

static void describe(const std::shared_ptr<Camera> &cam, struct camera_info *in)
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
	in->has_hw_trigger = 0;
	camera_sensor_default(&in->sensor, 16);
}

extern "C" int camera_lc_list(struct camera_info *out, size_t max,
                              size_t *count)
{
	*count = 0;
	try {
		int r = manager_get();
		if (r < 0) {
			log_info("libcamera %s: camera manager did not start: "
			         "%s",
			         camera_lc_version(), std::strerror(-r));
			return OGM_OK;
		}
		auto cams = manager->cameras();
		if (cams.empty())
			log_info("libcamera %s: no cameras found",
			         camera_lc_version());
		size_t n = 0;
		for (const auto &c : cams) {
			if (n < max)
				describe(c, &out[n]);
			n++;
		}
		*count = n;
		manager_put();
	} catch (const std::exception &e) {
		log_error("libcamera: %s", e.what());
		return OGM_ERR_CAMERA;
	}
	return OGM_OK;
}

extern "C" int camera_lc_open(const char *id, unsigned buffers,
                              int allow_no_exposure_control,
                              struct camera_lc **out, struct camera_info *info)
{
	camera_lc *c = nullptr;
	int err = OGM_OK;

	try {
		int r = manager_get();
		if (r < 0) {
			log_error("libcamera: camera manager did not start: %s",
			          std::strerror(-r));
			return OGM_ERR_NODEV;
		}
		c = new camera_lc;
		c->buffers = buffers ? buffers : 4;
		if (id[0])
			c->cam = manager->get(id);
		else if (!manager->cameras().empty())
			c->cam = manager->cameras()[0];
		if (!c->cam) {
			log_error("libcamera %s: %s", camera_lc_version(),
			          id[0] ? "no camera with that id"
			                : "no cameras found");
			err = OGM_ERR_NODEV;
			goto fail;
		}
		if (c->cam->acquire() < 0) {
			log_error("libcamera: %s is in use",
			          c->cam->id().c_str());
			err = OGM_ERR_BUSY;
			goto fail;
		}
		c->acquired = true;
		describe(c->cam, info);
		c->manual = info->has_exposure_control;
		if (!c->manual && !allow_no_exposure_control) {
			log_error("libcamera: %s has no ExposureTime control: "
			          "its exposure cannot be set manually, so an "
			          "exposure bracket would be meaningless; "
			          "refused "
			          "(the plan may allow it for tests)",
			          c->cam->id().c_str());
			err = OGM_ERR_NOT_SUPPORTED;
			goto fail;
		}
		c->cam->requestCompleted.connect(c, &camera_lc::completed);
		err = c->configure(CAMERA_FMT_AUTO, info);
		if (err)
			goto fail;
		*out = c;
		return OGM_OK;
	} catch (const std::bad_alloc &) {
		err = OGM_ERR_NOMEM;
	} catch (const std::exception &e) {
		log_error("libcamera: %s", e.what());
		err = OGM_ERR_CAMERA;
	}
fail:
	camera_lc_free(c);
	if (!c)
		manager_put();
	return err;
}

extern "C" void camera_lc_free(struct camera_lc *c)
{
	if (!c)
		return;
	c->teardown();
	if (c->cam) {
		c->cam->requestCompleted.disconnect(c);
		if (c->acquired)
			c->cam->release();
	}
	c->config.reset();
	c->cam.reset();
	delete c;
	manager_put();
}

extern "C" int camera_lc_set_format(struct camera_lc *c, enum camera_pixfmt fmt,
                                    struct camera_info *info)
{
	try {
		return c->configure(fmt, info);
	} catch (const std::exception &e) {
		log_error("libcamera: %s", e.what());
		return OGM_ERR_CAMERA;
	}
}

extern "C" int camera_lc_capture(struct camera_lc *c, uint32_t exposure_us,
                                 double gain, const uint32_t roi[4],
                                 int64_t timeout_us, unsigned max_retakes,
                                 struct camera_frame *frame,
                                 struct camera_stats *st)
{
	try {
		if (!c->started) {
			if (c->cam->start() < 0)
				return OGM_ERR_CAMERA;
			c->started = true;
		}
		auto deadline = std::chrono::steady_clock::now() +
		                std::chrono::microseconds(timeout_us);
		Request *req = c->requests[0].get();
		for (unsigned attempt = 0; attempt <= max_retakes; attempt++) {
			req->reuse(Request::ReuseBuffers);
			ControlList &cl = req->controls();
			if (c->manual) {
#if OGM_LC_VERSION >= 500
				cl.set(controls::ExposureTimeMode,
				       controls::ExposureTimeModeManual);
				cl.set(controls::AnalogueGainMode,
				       controls::AnalogueGainModeManual);
#else
				cl.set(controls::AeEnable, false);
#endif
				cl.set(controls::ExposureTime,
				       (int32_t)exposure_us);
				cl.set(controls::AnalogueGain, (float)gain);
			}
			if (c->cam->queueRequest(req) < 0)
				return OGM_ERR_CAMERA;
			std::unique_lock<std::mutex> lk(c->mu);
			if (!c->cv.wait_until(lk, deadline, [c] {
				    return !c->done.empty();
			    })) {
				lk.unlock();
				/* stop() cancels the request we still own */
				c->cam->stop();
				c->started = false;
				c->done.clear();
				return OGM_ERR_TIMEOUT;
			}
			Request *r = c->done.front();
			c->done.pop_front();
			lk.unlock();
			if (r->status() != Request::RequestComplete) {
				st->discarded++;
				continue;
			}
			const ControlList &md = r->metadata();
			auto et = md.get(controls::ExposureTime);
			auto ag = md.get(controls::AnalogueGain);
			bool ok =
			        !c->manual ||
			        (et && matches(exposure_us, *et) &&
			         (!ag || std::fabs(*ag - gain) <= 0.02 * gain));
			FrameBuffer *fb = r->buffers().begin()->second;
			const FrameMetadata &fm = fb->metadata();
			if (fm.status != FrameMetadata::FrameSuccess || !ok) {
				if (!ok)
					log_debug("libcamera: frame %u exposed "
					          "%d "
					          "us, requested %u: retake",
					          fm.sequence, et ? *et : -1,
					          exposure_us);
				st->discarded++;
				if (attempt > 0)
					st->retakes++;
				continue;
			}
			size_t idx = (size_t)r->cookie();
			const uint8_t *px =
			        (const uint8_t *)c->maps[idx].first +
			        c->offsets[idx];
			const StreamConfiguration &sc = c->config->at(0);
			int err = camera_v4l2_convert(
			        c->fmt, px, fm.planes()[0].bytesused,
			        sc.size.width, sc.size.height, sc.stride,
			        roi[0], roi[1], roi[2], roi[3], frame);
			if (err)
				return err;
			frame->driver_seq = fm.sequence;
			frame->exposure_us = et ? (uint32_t)*et : exposure_us;
			frame->exposure_reported = et ? 1 : 0;
			return OGM_OK;
		}
		log_warn("libcamera: %s: exposure still not %u us after %u "
		         "retakes",
		         c->cam->id().c_str(), exposure_us, max_retakes);
		return OGM_ERR_DROPPED;
	} catch (const std::bad_alloc &) {
		return OGM_ERR_NOMEM;
	} catch (const std::exception &e) {
		log_error("libcamera: %s", e.what());
		return OGM_ERR_CAMERA;
	}
}
