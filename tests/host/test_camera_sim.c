/* test_camera_sim.c - the sim camera backend against a real `ogm-sim
 * serve`: CAMERA_INFO -> sensor model, ARM + controller trigger -> FRAME
 * matched by seq with trigger timestamps, ROI (centred and cut), stale
 * frames discarded, an exposure the camera did not use dropped (fault
 * "camera stale"), a lost frame timing out in virtual time (fault
 * "camera drop") and counted by its frame_no gap.
 *
 * With "hdr": a full bracket of the white plate through the same path,
 * merged by hdr_merge() and compared with the simulator's true radiance
 * (its optics and the plate's reflectance: light at the zenith, no
 * analyzer), and OpenCV's MergeDebevec on the same frames.
 *
 * With "response": the sim's 8-bit non-linear camera (--8bit, gamma 2.2
 * on the ADC value) and a textured sample; response_recover() on a
 * bracket must find the sim's curve.
 *
 *   test_camera_sim PATH-TO-OGM-SIM [hdr|response]
 */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "camera/camera.h"
#include "link/clock.h"
#include "link/ctrl.h"
#include "radiometry/cv_merge.h"
#include "radiometry/hdr.h"
#include "hil/sample.h" // SAMPLE_WHITE_REFLECTANCE
#include "hil/simcam.h" // simcam_optics_default
#include "ogm_err.h"
#include "ogm_msg.h"
#include "radiometry/response.h"
#include "rig/rig.h"
#include "link/simlink.h"
#include "../check.h"

/* The reason of a library error (common/errmsg.h), shown by CHECK. */
static char msg[256];

struct env {
	struct simlink *sl;
	struct clock *clk;
	struct ctrl *ct;
	struct camera *cam;
	struct rig rig;
};

/* Arm, have the controller fire, wait for trigger_done and the frame. */
static int shot(struct env *e, uint32_t seq, uint32_t exp_us, int dark,
                struct camera_frame *f)
{
	struct camera_arming arm = {seq, exp_us, CAMERA_TRIGGER_PULSE};
	struct ogm_msg done;
	int err = camera_arm(e->cam, &arm);

	if (err)
		return err;
	err = ctrl_trigger(e->ct, seq, OGM_TRIG_PULSE, exp_us, dark);
	if (err)
		return err;
	do
		err = ctrl_wait_event(e->ct, OGM_MSG_ID_trigger_done, &done,
		                      clock_now_us(e->clk) + exp_us + 5000000);
	while (!err && done.u.trigger_done.token != seq);
	if (err)
		return err;
	err = camera_wait_frame(e->cam, camera_frame_timeout_us(e->cam, exp_us),
	                        f);
	/* the frame carries the trigger's controller timestamps: what the
	 * capture matches it to the controller's trigger_done by */
	if (!err)
		CHECK(f->trigger_start_us ==
		                      (int64_t)done.u.trigger_done.start_us &&
		              f->trigger_end_us ==
		                      (int64_t)done.u.trigger_done.end_us,
		      "frame %u: trigger %lld..%lld, trigger_done %llu..%llu",
		      f->seq, (long long)f->trigger_start_us,
		      (long long)f->trigger_end_us,
		      (unsigned long long)done.u.trigger_done.start_us,
		      (unsigned long long)done.u.trigger_done.end_us);
	return err;
}

static double mean(const struct camera_frame *f)
{
	double s = 0;
	size_t n = (size_t)f->width * f->height * f->channels;
	for (size_t i = 0; i < n; i++)
		s += f->data[i];
	return s / n;
}

/* The sim camera's info and sensor model, and what it refuses. */
static void check_info(struct env *e)
{
	struct camera_info in;
	struct camera_frame f = {0};
	struct camera_arming none = {1, 1000, CAMERA_TRIGGER_NONE};

	CHECK(camera_get_info(e->cam, &in) == OGM_OK, "info");
	CHECK(!strcmp(in.uri, "sim") && in.has_hw_trigger &&
	              in.has_exposure_control && in.has_raw,
	      "caps");
	CHECK(in.max_width == 64 && in.max_height == 48, "size %ux%u",
	      in.max_width, in.max_height);
	/* 12-bit defaults (docs/hil.md): 5 e-/DN, 2.5 e- read noise, black
	 * 64, full well 20000 e- = 4000 DN + black */
	CHECK(in.sensor.measured && in.sensor.bit_depth == 12, "sensor");
	CHECK(in.sensor.gain_e_per_dn == 5 && in.sensor.black_level_dn == 64,
	      "gain %g black %g", in.sensor.gain_e_per_dn,
	      in.sensor.black_level_dn);
	CHECK(in.sensor.read_noise_dn == 0.5, "read noise %g DN",
	      in.sensor.read_noise_dn);
	CHECK(in.sensor.white_level_dn == 4064, "white %g",
	      in.sensor.white_level_dn);

	/* fixed gain: refused, the sensor model untouched */
	CHECK(camera_set_gain(e->cam, 2.0) == OGM_ERR_NOT_SUPPORTED, "gain");
	CHECK(strstr(camera_errmsg(e->cam), "fixed gain (asked for 2)"),
	      "gain why: %s", camera_errmsg(e->cam));
	CHECK(camera_set_gain(e->cam, 1.0) == OGM_OK, "unity gain");
	CHECK(camera_set_gain(e->cam, -1) == OGM_ERR_INVAL, "bad gain");
	{
		struct camera_info in2;
		camera_get_info(e->cam, &in2);
		CHECK(in2.sensor.gain_e_per_dn == 5 &&
		              in2.sensor.read_noise_dn == 0.5,
		      "model kept");
	}
	CHECK(camera_arm(e->cam, &none) == OGM_ERR_NOT_SUPPORTED, "no sw");
	CHECK(camera_wait_frame(e->cam, 1000, &f) == OGM_ERR_STATE, "no arm");
}

/* Injected camera faults: a stale exposure (dropped, retaken) and a lost
 * frame (a timeout in virtual time, then a counted gap). */
static void check_faults(struct env *e)
{
	struct camera_frame f = {0};
	struct camera_stats st;
	char text[256];
	int err;

	/* the camera keeps the previous exposure: dropped, for a retake */
	camera_get_stats(e->cam, &st);
	CHECK(simlink_fault(e->sl, "camera stale 1", text, sizeof(text)) ==
	              OGM_OK,
	      "fault: %s", text);
	err = shot(e, 10, 50000, 0, &f);
	CHECK(err == OGM_ERR_DROPPED, "stale: %s", ogm_strerror(err));
	{
		struct camera_stats st2;
		camera_get_stats(e->cam, &st2);
		CHECK(st2.discarded == st.discarded + 1, "discarded %llu",
		      (unsigned long long)st2.discarded);
	}
	err = shot(e, 11, 50000, 0, &f);
	CHECK(err == OGM_OK && f.exposure_us == 50000, "retake: %s",
	      ogm_strerror(err));
	camera_frame_clear(&f);

	/* a frame that never comes: timeout in virtual time, then the next
	 * frame's frame_no shows the gap */
	CHECK(simlink_fault(e->sl, "camera drop 1", text, sizeof(text)) ==
	              OGM_OK,
	      "fault: %s", text);
	{
		time_t t0 = time(NULL);
		uint64_t v0 = clock_now_us(e->clk);
		err = shot(e, 12, 1000, 0, &f);
		CHECK(err == OGM_ERR_TIMEOUT, "drop: %s", ogm_strerror(err));
		CHECK(clock_now_us(e->clk) - v0 >=
		              (uint64_t)camera_frame_timeout_us(e->cam, 1000),
		      "virtual timeout");
		CHECK(time(NULL) - t0 < 5, "not in wall time");
	}
	camera_get_stats(e->cam, &st);
	err = shot(e, 13, 1000, 0, &f);
	CHECK(err == OGM_OK && f.seq == 13, "after drop: %s",
	      ogm_strerror(err));
	camera_frame_clear(&f);
	{
		struct camera_stats st2;
		camera_get_stats(e->cam, &st2);
		CHECK(st2.drops == st.drops + 1 && st2.timeouts >= 1,
		      "drops %llu timeouts %llu", (unsigned long long)st2.drops,
		      (unsigned long long)st2.timeouts);
	}
}

static void run(struct env *e)
{
	struct camera_frame f = {0};
	double dark_mean;
	int err;

	check_info(e);
	/* centred ROI, shutter closed: a dark frame near the black level */
	CHECK(camera_set_roi(e->cam, UINT32_MAX, UINT32_MAX, 32, 24) == OGM_OK,
	      "roi");
	err = shot(e, 7, 20000, 1, &f);
	CHECK(err == OGM_OK, "shot: %s", ogm_strerror(err));
	if (!err) {
		CHECK(f.seq == 7 && f.width == 32 && f.height == 24 &&
		              f.channels == 3 && f.bit_depth == 12,
		      "frame %u %ux%ux%u %u", f.seq, f.width, f.height,
		      f.channels, f.bit_depth);
		CHECK(f.exposure_us == 20000 && f.exposure_reported, "exp %u",
		      f.exposure_us);
		CHECK(f.trigger_start_us >= 0 &&
		              f.trigger_end_us - f.trigger_start_us == 20000,
		      "trigger %lld..%lld", (long long)f.trigger_start_us,
		      (long long)f.trigger_end_us);
		dark_mean = mean(&f);
		CHECK(dark_mean > 63 && dark_mean < 66, "dark mean %g",
		      dark_mean);
	}
	camera_frame_clear(&f);

	/* shutter open: light on the white plate (and open from here on) */
	CHECK(ctrl_shutter(e->ct, 1) == OGM_OK, "shutter");
	err = shot(e, 8, 20000, 0, &f);
	CHECK(err == OGM_OK && mean(&f) > 200, "lit: %s %g", ogm_strerror(err),
	      f.data ? mean(&f) : 0);
	camera_frame_clear(&f);

	/* off-centre ROI: cut from the full frame */
	CHECK(camera_set_roi(e->cam, 0, 0, 16, 8) == OGM_OK, "roi2");
	err = shot(e, 9, 1000, 0, &f);
	CHECK(err == OGM_OK && f.width == 16 && f.height == 8, "cut %ux%u",
	      f.width, f.height);
	camera_frame_clear(&f);
	CHECK(camera_set_roi(e->cam, 60, 0, 16, 8) == OGM_ERR_RANGE, "out");
	CHECK(strstr(camera_errmsg(e->cam), "outside the"), "roi why: %s",
	      camera_errmsg(e->cam));
	check_faults(e);
}

#define NEXP 6
#define NDARK 2

/* The paper's bracket through the sim camera; darks with the shutter
 * closed, NDARK per exposure, averaged. */
static void run_hdr(struct env *e)
{
	static const uint32_t exp_us[NEXP] = {2500,   20000,   125000,
	                                      800000, 5000000, 15000000};
	struct camera_frame fr[NEXP];
	struct hdr_frame hf[NEXP];
	float *dark[NEXP], *rad, *cv;
	uint8_t *mask;
	struct camera_info in;
	struct hdr_params p;
	struct hdr_stats st;
	struct simcam_optics o;
	struct sim_endpoint_plant plant;
	size_t npix, count;
	uint32_t seq = 100;
	double theta_i;
	int err = OGM_OK;

	memset(fr, 0, sizeof(fr));
	CHECK(camera_get_info(e->cam, &in) == OGM_OK, "info");
	CHECK(simlink_plant(e->sl, &plant) == OGM_OK, "plant");
	/* where the light really is (the plant's truth, unhomed at power-on
	 * as a real rig): the white plate is Lambertian, so only
	 * cos(theta_i) matters */
	CHECK(plant.analyzer_in == 0, "analyzer out");
	theta_i = rig_steps_to_deg(&e->rig, OGM_AXIS_LIGHT_EL, plant.pos[2]);
	printf("light elevation %.3f deg (%d steps)\n", theta_i, plant.pos[2]);
	npix = (size_t)in.max_width * in.max_height;
	count = npix * 3;
	rad = malloc(count * sizeof(float));
	cv = malloc(count * sizeof(float));
	mask = malloc(npix);
	for (int i = 0; i < NEXP; i++) {
		dark[i] = calloc(count, sizeof(float));
		for (int d = 0; d < NDARK && !err; d++) {
			struct camera_frame f = {0};
			err = shot(e, seq++, exp_us[i], 1, &f);
			CHECK(err == OGM_OK, "dark %d: %s", i,
			      ogm_strerror(err));
			for (size_t k = 0; !err && k < count; k++)
				dark[i][k] += f.data[k] / (float)NDARK;
			camera_frame_clear(&f);
		}
	}
	CHECK(ctrl_shutter(e->ct, 1) == OGM_OK, "shutter");
	for (int i = 0; i < NEXP && !err; i++) {
		err = shot(e, seq++, exp_us[i], 0, &fr[i]);
		CHECK(err == OGM_OK, "frame %d: %s", i, ogm_strerror(err));
		hf[i] = (struct hdr_frame){fr[i].data, dark[i], NDARK,
		                           fr[i].exposure_us / 1e6};
	}
	if (!err) {
		double sum[3] = {0}, sum2[3] = {0};
		hdr_params_default(&p, &in.sensor);
		CHECK(hdr_merge(&p, hf, NEXP, in.max_width, in.max_height, 3,
		                rad, mask, &st, msg, sizeof msg) == OGM_OK,
		      "merge");
		CHECK(st.saturated == 0 && st.low_snr == 0, "mask %zu %zu",
		      st.saturated, st.low_snr);
		CHECK(cv_merge_debevec(&p, hf, NEXP, in.max_width,
		                       in.max_height, 3, cv, msg,
		                       sizeof msg) == OGM_OK,
		      "opencv");
		simcam_optics_default(&o);
		for (int c = 0; c < 3; c++) {
			double truth = o.light_e_per_s[c] *
			               SAMPLE_WHITE_REFLECTANCE *
			               cos(theta_i * M_PI / 180) /
			               in.sensor.gain_e_per_dn;
			double cvs = 0, m, sd, want_sd, fisher = 0;
			double r2 = in.sensor.read_noise_dn *
			            in.sensor.read_noise_dn;
			for (size_t px = 0; px < npix; px++) {
				double v = rad[px * 3 + c] / truth - 1;
				double w = cv[px * 3 + c] / truth - 1;
				sum[c] += v;
				sum2[c] += v * v;
				cvs += w * w;
			}
			m = sum[c] / npix;
			sd = sqrt(sum2[c] / npix - m * m);
			/* the Cramer-Rao bound from the unsaturated frames */
			for (int i = 0; i < NEXP; i++) {
				double t = exp_us[i] / 1e6, sig = truth * t;
				if (sig + in.sensor.black_level_dn >=
				    0.98 * in.sensor.white_level_dn)
					continue;
				fisher += t * t /
				          (sig / in.sensor.gain_e_per_dn +
				           r2 * (1 + 1.0 / NDARK));
			}
			want_sd = sqrt(1 / fisher) / truth;
			printf("channel %d: truth %.0f DN/s, ogm mean error "
			       "%+.5f, sd %.5f (CRB %.5f); OpenCV rel RMSE "
			       "%.5f\n",
			       c, truth, m, sd, want_sd, sqrt(cvs / npix));
			/* unbiased to 4 standard errors of the mean, and
			 * within 15% of the bound per pixel */
			CHECK(fabs(m) < 4 * want_sd / sqrt((double)npix) + 1e-4,
			      "bias %g", m);
			CHECK(sd < 1.15 * want_sd && sd > 0.85 * want_sd,
			      "sd %g vs %g", sd, want_sd);
			CHECK(sqrt(cvs / npix) > 3 * sqrt(sum2[c] / npix),
			      "OpenCV not worse");
		}
	}
	for (int i = 0; i < NEXP; i++) {
		camera_frame_clear(&fr[i]);
		free(dark[i]);
	}
	free(rad);
	free(cv);
	free(mask);
}

#define NRESP 12

/* 0.5 ms .. 1 s in factors of 2 of silk-red, 8-bit camera. */
static void run_response(struct env *e)
{
	struct camera_frame fr[NRESP];
	struct response_frame rf[NRESP];
	struct response_params rp;
	struct response resp;
	struct camera_info in;
	double maxerr = 0;
	int err = OGM_OK;

	memset(fr, 0, sizeof(fr));
	CHECK(camera_get_info(e->cam, &in) == OGM_OK, "info");
	CHECK(!in.has_raw && in.sensor.bit_depth == 8 &&
	              in.sensor.white_level_dn == 255 && !in.sensor.measured,
	      "8-bit camera");
	CHECK(ctrl_shutter(e->ct, 1) == OGM_OK, "shutter");
	for (int i = 0; i < NRESP && !err; i++) {
		err = shot(e, 200 + i, 500u << i, 0, &fr[i]);
		CHECK(err == OGM_OK, "frame %d: %s", i, ogm_strerror(err));
		CHECK(err || (fr[i].encoding == CAMERA_ENC_NONLINEAR &&
		              fr[i].bit_depth == 8),
		      "encoding");
		rf[i] = (struct response_frame){fr[i].data,
		                                fr[i].exposure_us / 1e6};
	}
	if (!err) {
		response_params_default(&rp);
		err = response_recover(&rp, rf, NRESP, in.max_width,
		                       in.max_height, 3, &resp, msg,
		                       sizeof msg);
		CHECK(err == OGM_OK, "recover: %s", ogm_strerror(err));
	}
	if (!err) {
		/* the sim: code = 255 x^(1/2.2), x linear in the light.
		 * Judged over the codes the bracket really produced (the
		 * curve beyond them is the smoothness term's
		 * extrapolation), which must reach 230 in every channel. */
		for (int c = 0; c < 3; c++) {
			unsigned top = 0, hi;
			for (int i = 0; i < NRESP; i++)
				for (size_t k = (size_t)c;
				     k <
				     (size_t)in.max_width * in.max_height * 3;
				     k += 3)
					if (fr[i].data[k] < 255 &&
					    fr[i].data[k] > top)
						top = fr[i].data[k];
			CHECK(top >= 230, "channel %d reaches only %u", c, top);
			hi = top - 10 < 240 ? top - 10 : 240;
			for (unsigned z = 40; z <= hi; z++) {
				double want = 2.2 * log(z / 128.0);
				double got = resp.g[c][z] - resp.g[c][128];
				if (fabs(got - want) > maxerr)
					maxerr = fabs(got - want);
			}
		}
		printf("sim 8-bit camera: recovered curve within %.4f (ln "
		       "units) of gamma 2.2 over codes 40..240\n",
		       maxerr);
		/* The worst code's error depends on the noise realisation:
		 * over 7 ARM-sequence bases (the sim seeds each frame's noise
		 * by its ARM seq) it was 0.028..0.056, with 150 or 500
		 * sampled pixels alike (8-bit quantisation at the curve's
		 * ends dominates). 0.07 ln units = 7 % in linear units at
		 * the worst code. */
		CHECK(maxerr < 0.07, "max error %g", maxerr);
	}
	for (int i = 0; i < NRESP; i++)
		camera_frame_clear(&fr[i]);
}

int main(int argc, char **argv)
{
	char dir[64], link[128], ep[128], spec[140];
	struct camera_open_opts co = {0};
	struct env e = {0};
	pid_t pid;
	int status, err;

	if (argc < 2 || argc > 3)
		return 2;
	if (check_tmpdir(dir, sizeof(dir), "ogm-test-camsim"))
		return check_report();
	snprintf(link, sizeof(link), "%s/link", dir);
	snprintf(ep, sizeof(ep), "%s/ep", dir);
	pid = fork();
	if (pid == 0) {
		if (argc == 3 && !strcmp(argv[2], "response"))
			execl(argv[1], argv[1], "serve", "--link", link,
			      "--socket", ep, "-W", "64", "-H", "48", "--8bit",
			      "-S", "silk-red", (char *)NULL);
		else
			execl(argv[1], argv[1], "serve", "--link", link,
			      "--socket", ep, "-W", "64", "-H", "48", "--bits",
			      "12", (char *)NULL);
		_exit(127);
	}
	for (int i = 0; i < 500; i++) { /* up to 5 s for the sockets */
		struct stat sb;
		if (!stat(ep, &sb) && !stat(link, &sb))
			break;
		usleep(10000);
	}
	err = simlink_open(ep, &e.sl, NULL, 0);
	CHECK(err == OGM_OK, "simlink: %s", ogm_strerror(err));
	if (!err)
		e.clk = clock_new_sim(e.sl);
	rig_defaults(&e.rig);
	snprintf(spec, sizeof(spec), "sim:%s", link);
	if (e.clk) {
		err = ctrl_open(spec, &e.rig, e.clk, &e.ct, NULL, 0);
		CHECK(err == OGM_OK, "ctrl: %s", ogm_strerror(err));
	}
	co.clock = e.clk;
	co.sim = e.sl;
	if (e.ct) {
		char m[256] = "";
		err = camera_open("sim", &co, &e.cam, m, sizeof m);
		CHECK(err == OGM_OK, "camera: %s", m);
	}
	if (e.cam && argc == 3 && !strcmp(argv[2], "hdr"))
		run_hdr(&e);
	else if (e.cam && argc == 3 && !strcmp(argv[2], "response"))
		run_response(&e);
	else if (e.cam)
		run(&e);
	camera_free(e.cam);
	ctrl_free(e.ct);
	clock_free(e.clk);
	simlink_free(e.sl);
	kill(pid, SIGTERM);
	waitpid(pid, &status, 0);
	check_rmtree(dir);
	return check_report();
}
