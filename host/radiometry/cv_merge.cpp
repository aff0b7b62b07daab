/* cv_merge.cpp - OpenCV MergeDebevec adapter (see cv_merge.h) */
#include <cmath>
#include <exception>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/photo.hpp>

#include "radiometry/cv_merge.h"

extern "C" {
#include "common/errmsg.h" // ogm_errmsg_set
#include "ogm_err.h"
}

extern "C" int cv_merge_debevec(const struct hdr_params *p,
                                const struct hdr_frame *frames, size_t n,
                                uint32_t width, uint32_t height,
                                uint32_t channels, float *radiance, char *msg,
                                size_t len)
{
	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!p || !frames || !n || !radiance || !width || !height ||
	    (channels != 1 && channels != 3))
		return OGM_ERR_INVAL;
	const double black = p->sensor.black_level_dn;
	const double range = p->sensor.white_level_dn - black;
	if (!(range > 0))
		return OGM_ERR_INVAL;
	const size_t count = (size_t)width * height * channels;
	const int type = channels == 3 ? CV_8UC3 : CV_8UC1;
	const double to_code = 255.0 / range;

	try {
		std::vector<cv::Mat> images;
		std::vector<float> times;
		for (size_t i = 0; i < n; i++) {
			if (!frames[i].data || !(frames[i].exposure_s > 0))
				return OGM_ERR_INVAL;
			cv::Mat m((int)height, (int)width, type);
			uint8_t *dst = m.ptr<uint8_t>(0);
			const uint16_t *src = frames[i].data;
			const float *dark = frames[i].dark;
			for (size_t k = 0; k < count; k++) {
				double v = src[k] - (dark ? dark[k] : black);
				long z = std::lround(v * to_code);
				dst[k] = (uint8_t)(z < 0     ? 0
				                   : z > 255 ? 255
				                             : z);
			}
			images.push_back(m);
			times.push_back((float)frames[i].exposure_s);
		}
		/* Linear response; code 0 mapped like code 1 as OpenCV's
		 * default does, so log() stays finite. */
		cv::Mat response(256, 1, CV_32FC(channels));
		for (int z = 0; z < 256; z++)
			for (uint32_t c = 0; c < channels; c++)
				response.ptr<float>(z)[c] = (float)(z ? z : 1);
		cv::Mat out;
		cv::Ptr<cv::MergeDebevec> merge = cv::createMergeDebevec();
		merge->process(images, out, times, response);
		const float *res = out.ptr<float>(0);
		const float back = (float)(1.0 / to_code);
		for (size_t k = 0; k < count; k++)
			radiance[k] = res[k] * back;
	} catch (const std::bad_alloc &) {
		return OGM_ERR_NOMEM;
	} catch (const std::exception &e) {
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "cv_merge: OpenCV: %s", e.what());
	}
	return OGM_OK;
}
