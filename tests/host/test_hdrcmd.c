/* test_hdrcmd.c - `ogm merge`, `ogm normalize`, `ogm calibrate` on files:
 * results equal the library's, bad input is a clear non-zero exit and
 * writes nothing */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/exr.h"
#include "radiometry/hdr.h"
#include "hdr_synth.h"
#include "cli/commands.h"
#include "ogm_err.h"
#include "radiometry/profile.h"
#include "radiometry/response.h"
#include "../check.h"

/* The reason of a library error (common/errmsg.h), shown by CHECK. */
static char msg[256];

#define W 16
#define H 12
#define C 3
#define COUNT (W * H * C)
#define NEXP 4

static char dir[64];

static int run(int (*cmd)(int, char **), const char *name, ...)
{
	char *argv[32];
	int argc = 0;
	va_list ap;
	const char *a;

	argv[argc++] = (char *)name;
	va_start(ap, name);
	while ((a = va_arg(ap, const char *)) && argc < 31)
		argv[argc++] = (char *)a;
	va_end(ap);
	argv[argc] = NULL;
	return cmd(argc, argv);
}

static const char *path(const char *name)
{
	static char buf[8][256];
	static int i;
	i = (i + 1) % 8;
	snprintf(buf[i], sizeof(buf[i]), "%s/%s", dir, name);
	return buf[i];
}

static void write_frame(const char *p, const uint16_t *d, double t, float bump)
{
	struct ogm_exr *img = ogm_exr_new_rgb(W, H, NULL, 0);
	const char *n[3] = {"R", "G", "B"};
	for (int c = 0; c < C; c++) {
		float *pl = ogm_exr_plane(img, n[c]);
		for (int i = 0; i < W * H; i++)
			pl[i] = d[i * C + c] + (i == 0 ? bump : 0);
	}
	if (t > 0)
		ogm_exr_set_float(img, "ogm:exposure", (float)t, NULL, 0);
	ogm_exr_set_v2f(img, OGM_EXR_ATTR_LIGHT_DIR, 30, 90, NULL, 0);
	CHECK(ogm_exr_write(img, p, NULL, 0) == OGM_OK, "write %s", p);
	ogm_exr_free(img);
}

static const double exps[NEXP] = {0.001, 0.01, 0.1, 1.0};
static float E[COUNT];
static uint16_t raw[NEXP][COUNT];
static struct camera_sensor sensor;

static void test_merge(void)
{
	struct synth_rng r = {8};
	struct hdr_params p;
	struct hdr_frame hf[NEXP];
	float want[COUNT];
	uint8_t wmask[W * H];
	struct ogm_exr *img = NULL;
	char name[32];

	synth_sensor(&sensor);
	synth_radiance(&r, E, COUNT, 100, 1e6);
	E[0] = 1e9f; /* one sample saturated everywhere */
	for (int i = 0; i < NEXP; i++) {
		synth_expose(&r, &sensor, E, COUNT, exps[i], raw[i]);
		snprintf(name, sizeof(name), "f%d.exr", i);
		write_frame(path(name), raw[i], exps[i], 0);
		hf[i] = (struct hdr_frame){raw[i], NULL, 0, exps[i]};
	}
	hdr_params_default(&p, &sensor);
	CHECK(hdr_merge(&p, hf, NEXP, W, H, C, want, wmask, NULL, msg,
	                sizeof msg) == OGM_OK,
	      "lib");
	CHECK(run(cmd_merge, "merge", "-s", "1.5,2.5,64,4095", "-o",
	          path("hdr.exr"), path("f0.exr"), path("f1.exr"),
	          path("f2.exr"), path("f3.exr"), NULL) == 0,
	      "merge");
	CHECK(ogm_exr_read(path("hdr.exr"), &img, NULL, 0) == OGM_OK, "read");
	if (img) {
		const float *pr = ogm_exr_plane_const(img, "R");
		const float *pm = ogm_exr_plane_const(img, "mask");
		const float *ev;
		float tx, ty;
		int n = 0;
		CHECK(pr && pm, "channels");
		for (int i = 0; pr && pm && i < W * H; i++) {
			/* the file holds the exposure as float32 */
			CHECK(fabsf(pr[i] - want[i * C]) <=
			              1e-5f * fabsf(want[i * C]),
			      "px %d %g %g", i, pr[i], want[i * C]);
			CHECK(pm[i] == wmask[i], "mask %d", i);
		}
		CHECK(pm && pm[0] == HDR_MASK_SATURATED, "saturated flagged");
		CHECK(ogm_exr_get_floatvec(img, OGM_EXR_ATTR_EXPOSURES, &ev, &n,
		                           NULL, 0) == OGM_OK &&
		              n == NEXP && fabsf(ev[3] - 1.f) < 1e-6f,
		      "exposures attr");
		CHECK(ogm_exr_get_v2f(img, OGM_EXR_ATTR_LIGHT_DIR, &tx, &ty,
		                      NULL, 0) == OGM_OK &&
		              tx == 30 && ty == 90,
		      "direction kept");
		ogm_exr_free(img);
	}
	/* --profile: the profile's sensor model gives the same merge as -s
	 * with its numbers (a 3-channel profile of synth_sensor) */
	{
		struct profile pf;
		struct characterize_result cr;
		memset(&cr, 0, sizeof cr);
		cr.channels = 3;
		cr.bit_depth = 12;
		cr.width = W;
		cr.height = H;
		for (int c = 0; c < 3; c++) {
			struct characterize_channel *h = &cr.ch[c];
			h->k_dn_per_e = 1 / 1.5;
			h->read_noise_e = 2.5 * 1.5;
			h->black_dn = 64;
			h->full_well_e = (4095 - 64) * 1.5;
			h->sat_e = h->full_well_e;
			h->sat_dn = 4095;
		}
		profile_from_result(&cr, &pf);
		CHECK(profile_save(&pf, path("prof.json"), msg, sizeof msg) ==
		              OGM_OK,
		      "profile save");
		CHECK(run(cmd_merge, "merge", "--profile", path("prof.json"),
		          "-o", path("hdrp.exr"), path("f0.exr"),
		          path("f1.exr"), path("f2.exr"), path("f3.exr"),
		          NULL) == 0,
		      "merge --profile");
		CHECK(ogm_exr_read(path("hdrp.exr"), &img, NULL, 0) == OGM_OK,
		      "read");
		const float *pr = img ? ogm_exr_plane_const(img, "G") : NULL;
		for (int i = 0; pr && i < W * H; i++)
			CHECK(fabsf(pr[i] - want[i * C + 1]) <=
			              1e-5f * fabsf(want[i * C + 1]),
			      "--profile px %d %g %g", i, pr[i],
			      want[i * C + 1]);
		ogm_exr_free(img);
		img = NULL;
		CHECK(run(cmd_merge, "merge", "--profile", path("prof.json"),
		          "-s", "1,1,0,4095", "-o", path("bad.exr"),
		          path("f0.exr"), NULL) == 2,
		      "--profile and -s");
		CHECK(run(cmd_merge, "merge", "--profile", path("none.json"),
		          "-o", path("bad.exr"), path("f0.exr"), NULL) == 1,
		      "missing profile");
		CHECK(access(path("bad.exr"), F_OK) != 0, "nothing written");
	}
	/* bad input: exit 1 or 2, nothing written */
	unlink(path("bad.exr"));
	CHECK(run(cmd_merge, "merge", "-o", path("bad.exr"),
	          path("missing.exr"), NULL) == 1,
	      "missing frame");
	write_frame(path("noexp.exr"), raw[0], 0, 0);
	CHECK(run(cmd_merge, "merge", "-o", path("bad.exr"), path("noexp.exr"),
	          NULL) == 1,
	      "no exposure");
	write_frame(path("frac.exr"), raw[0], 0.001, 0.5f);
	CHECK(run(cmd_merge, "merge", "-o", path("bad.exr"), path("frac.exr"),
	          NULL) == 1,
	      "not DN");
	CHECK(run(cmd_merge, "merge", "-e", "1,2", "-o", path("bad.exr"),
	          path("f0.exr"), NULL) == 2,
	      "exposure count");
	CHECK(run(cmd_merge, "merge", path("f0.exr"), NULL) == 2, "no -o");
	CHECK(access(path("bad.exr"), F_OK) != 0, "nothing written");
	CHECK(run(cmd_merge, "merge", "--help", NULL) == 0, "help");
}

static void write_hdr(const char *p, float v, float dark_frac)
{
	struct ogm_exr *img = ogm_exr_new_rgb(W, H, NULL, 0);
	const char *n[3] = {"R", "G", "B"};
	for (int c = 0; c < C; c++) {
		float *pl = ogm_exr_plane(img, n[c]);
		for (int i = 0; i < W * H; i++)
			pl[i] = i < dark_frac * W * H ? 0 : v * (c + 1);
	}
	CHECK(ogm_exr_write(img, p, NULL, 0) == OGM_OK, "write");
	ogm_exr_free(img);
}

static void test_normalize(void)
{
	struct ogm_exr *img = NULL;

	write_hdr(path("s.exr"), 50, 0);
	write_hdr(path("w.exr"), 200, 0);
	CHECK(run(cmd_normalize, "normalize", "-p", "0.8", path("s.exr"),
	          path("w.exr"), path("r.exr"), NULL) == 0,
	      "normalize");
	CHECK(ogm_exr_read(path("r.exr"), &img, NULL, 0) == OGM_OK, "read");
	if (img) {
		const float *g = ogm_exr_plane_const(img, "G");
		const char *u = NULL;
		CHECK(g && fabsf(g[7] - 0.2f) < 1e-6f, "0.25 x 0.8: %g",
		      g ? g[7] : -1);
		CHECK(ogm_exr_get_string(img, OGM_EXR_ATTR_UNITS, &u, NULL,
		                         0) == OGM_OK &&
		              !strcmp(u, "reflectance factor"),
		      "units");
		ogm_exr_free(img);
	}
	/* --profile: the profile's colour matrix is applied (G row 0.5 x
	 * each channel: 0.3 from a neutral 0.2) */
	{
		struct profile pf;
		struct characterize_result cr;
		memset(&cr, 0, sizeof cr);
		cr.channels = 3;
		cr.bit_depth = 12;
		for (int c = 0; c < 3; c++) {
			cr.ch[c].k_dn_per_e = 1;
			cr.ch[c].sat_dn = 4095;
		}
		profile_from_result(&cr, &pf);
		pf.has_colour = 1;
		const double m[3][3] = {{1, 0, 0}, {0.5, 0.5, 0.5}, {0, 0, 1}};
		memcpy(pf.colour, m, sizeof m);
		CHECK(profile_save(&pf, path("colour.json"), msg, sizeof msg) ==
		              OGM_OK,
		      "save");
		CHECK(run(cmd_normalize, "normalize", "-p", "0.8", "--profile",
		          path("colour.json"), path("s.exr"), path("w.exr"),
		          path("rc.exr"), NULL) == 0,
		      "normalize --profile");
		CHECK(ogm_exr_read(path("rc.exr"), &img, NULL, 0) == OGM_OK,
		      "read");
		const float *g = img ? ogm_exr_plane_const(img, "G") : NULL;
		CHECK(g && fabsf(g[7] - 0.3f) < 1e-6f, "colour: %g",
		      g ? g[7] : -1);
		ogm_exr_free(img);
		img = NULL;
		CHECK(run(cmd_normalize, "normalize", "--profile",
		          path("prof.json"), path("s.exr"), path("w.exr"),
		          path("r3.exr"), NULL) == 1,
		      "a profile without a colour matrix");
	}
	unlink(path("r2.exr"));
	CHECK(run(cmd_normalize, "normalize", path("s.exr"),
	          path("nowhite.exr"), path("r2.exr"), NULL) == 1,
	      "white missing");
	write_hdr(path("wdark.exr"), 200, 0.7f);
	CHECK(run(cmd_normalize, "normalize", path("s.exr"), path("wdark.exr"),
	          path("r2.exr"), NULL) == 1,
	      "white too dark");
	CHECK(access(path("r2.exr"), F_OK) != 0, "nothing written");
	CHECK(run(cmd_normalize, "normalize", path("s.exr"), NULL) == 2,
	      "usage");
}

static void test_calibrate(void)
{
	struct synth_rng r = {9};
	uint16_t codes[3][COUNT];
	struct response resp;
	char name[32];

	for (int i = 0; i < 3; i++) {
		for (int k = 0; k < COUNT; k++) {
			double x = (k * 37 % 997) / 997.0 * pow(8, i) / 16;
			double z = 255 * pow(x > 1 ? 1 : x, 1 / 2.2) +
			           synth_uniform(&r) - 0.5;
			codes[i][k] = (uint16_t)(z < 0 ? 0 : z > 255 ? 255 : z);
		}
		snprintf(name, sizeof(name), "c%d.exr", i);
		write_frame(path(name), codes[i], pow(8, i), 0);
	}
	CHECK(run(cmd_calibrate, "calibrate", "-n", "100", "-o",
	          path("resp.txt"), path("c0.exr"), path("c1.exr"),
	          path("c2.exr"), NULL) == 0,
	      "calibrate");
	CHECK(response_load(path("resp.txt"), &resp, msg, sizeof msg) ==
	                      OGM_OK &&
	              resp.channels == 3,
	      "load");
	/* g rises by ln 8 per exposure step, about 2.2 ln(2) per code
	 * doubling: check one doubling in the well-exposed range */
	CHECK(fabs(resp.g[1][200] - resp.g[1][100] - 2.2 * log(2.0)) < 0.15,
	      "slope %g", resp.g[1][200] - resp.g[1][100]);
	/* --profile: the same curve in a response-only camera profile, which
	 * ogm merge --profile merges through like --response */
	{
		struct profile pf;
		CHECK(run(cmd_calibrate, "calibrate", "-n", "100", "--profile",
		          "-o", path("prof8.json"), path("c0.exr"),
		          path("c1.exr"), path("c2.exr"), NULL) == 0,
		      "calibrate --profile");
		CHECK(profile_load(path("prof8.json"), &pf, msg, sizeof msg) ==
		                      OGM_OK &&
		              pf.has_response && !profile_has_sensor(&pf) &&
		              pf.bit_depth == 8 && pf.date[0],
		      "profile load: %s", msg);
		CHECK(pf.response.channels == 3 &&
		              !memcmp(pf.response.g, resp.g, sizeof resp.g),
		      "same curve");
		CHECK(run(cmd_merge, "merge", "--response", path("resp.txt"),
		          "-o", path("m8a.exr"), path("c0.exr"), path("c1.exr"),
		          path("c2.exr"), NULL) == 0 &&
		              run(cmd_merge, "merge", "--profile",
		                  path("prof8.json"), "-o", path("m8b.exr"),
		                  path("c0.exr"), path("c1.exr"),
		                  path("c2.exr"), NULL) == 0,
		      "merge 8-bit");
		struct ogm_exr *a = NULL, *b = NULL;
		ogm_exr_read(path("m8a.exr"), &a, NULL, 0);
		ogm_exr_read(path("m8b.exr"), &b, NULL, 0);
		const float *pa = a ? ogm_exr_plane_const(a, "G") : NULL;
		const float *pb = b ? ogm_exr_plane_const(b, "G") : NULL;
		CHECK(pa && pb && !memcmp(pa, pb, W * H * sizeof(float)),
		      "--profile merges as --response");
		ogm_exr_free(a);
		ogm_exr_free(b);
	}
	CHECK(run(cmd_calibrate, "calibrate", "-o", path("resp2.txt"),
	          path("c0.exr"), NULL) == 2,
	      "one frame");
	CHECK(run(cmd_calibrate, "calibrate", "-o", path("resp2.txt"),
	          "--camera", "v4l2:/dev/does-not-exist", "-e", "1,2",
	          NULL) == 1,
	      "no camera");
}

int main(void)
{
	if (check_tmpdir(dir, sizeof(dir), "ogm-test-hdrcmd"))
		return check_report();
	test_merge();
	test_normalize();
	test_calibrate();
	check_rmtree(dir);
	return check_report();
}
