/* test_truth.c - `ogm-sim truth`: the separate-OUT layout with the exact
 * components, summary.json, and clear errors for bad input. */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../protocol/check.h"
#include "common/exr.h"
#include "ogm_err.h"
#include "sample.h"
#include "truth.h"

#define W 32
#define H 24
#define N (W * H)

static char tmp[64];

static void write_file(const char *name, const char *text)
{
	char p[256];
	snprintf(p, sizeof(p), "%s/%s", tmp, name);
	FILE *f = fopen(p, "w");
	CHECK(f != NULL);
	if (f) {
		fputs(text, f);
		fclose(f);
	}
}

/* Read PATH and compare its channels with planes (exact: a copy). */
static void check_exr(const char *rel, const char *const *ch, int nch,
                      const float *const *want, double theta, double phi)
{
	char p[256];
	snprintf(p, sizeof(p), "%s/out/%s", tmp, rel);
	struct ogm_exr *img = NULL;
	CHECK_EQ(ogm_exr_read(p, &img, NULL, 0), OGM_OK);
	if (!img)
		return;
	CHECK_EQ(ogm_exr_check_layout(img, rel, W, H, ch, nch, NULL, 0),
	         OGM_OK);
	CHECK_EQ(ogm_exr_channel_count(img), nch);
	for (int c = 0; c < nch; c++) {
		const float *got = ogm_exr_plane_const(img, ch[c]);
		CHECK(got && memcmp(got, want[c], N * sizeof(float)) == 0);
	}
	float x, y;
	int err = ogm_exr_get_v2f(img, OGM_EXR_ATTR_LIGHT_DIR, &x, &y, NULL, 0);
	if (theta >= 0) {
		CHECK_EQ(err, OGM_OK);
		CHECK(x == (float)theta && y == (float)phi);
	} else {
		CHECK_EQ(err, OGM_ERR_NOT_FOUND);
	}
	const char *units = NULL;
	CHECK_EQ(ogm_exr_get_string(img, OGM_EXR_ATTR_UNITS, &units, NULL, 0),
	         OGM_OK);
	CHECK(units && strcmp(units, "reflectance factor") == 0);
	ogm_exr_free(img);
}

static double mean(const float *p)
{
	double s = 0;
	for (int i = 0; i < N; i++)
		s += p[i];
	return s / N;
}

static void test_layout(void)
{
	write_file("directions.csv", "theta_deg,phi_deg,file\n"
	                             "15,180,t015_p180.exr\n"
	                             "40,90,t040_p090.exr\r\n"
	                             "\n"
	                             "0,0,t000_p000.exr\n");
	char dirs[128], out[128], msg[256];
	snprintf(dirs, sizeof(dirs), "%s/directions.csv", tmp);
	snprintf(out, sizeof(out), "%s/out", tmp);
	struct truth_opts o;
	truth_opts_default(&o);
	CHECK_EQ(o.width, 512);
	CHECK_EQ(o.height, 512);
	CHECK(o.theta_c_deg == 15.0 && o.phi_c_deg == 0.0);
	o.sample = "silk-red";
	o.width = W;
	o.height = H;
	o.seed = 3;
	o.directions = dirs;
	o.out = out;
	int err = truth_write(&o, msg, sizeof(msg));
	if (err)
		fprintf(stderr, "truth_write: %s\n", msg);
	CHECK_EQ(err, OGM_OK);

	static const char *const rgb[] = {"R", "G", "B"}, *const y[] = {"Y"};
	struct sample *s = sample_new("silk-red", 3);
	struct sample_truth t;
	CHECK_EQ(sample_truth_init(&t, W, H), OGM_OK);
	double d[3][2] = {{15, 180}, {40, 90}, {0, 0}};
	const char *files[] = {"t015_p180.exr", "t040_p090.exr",
	                       "t000_p000.exr"};
	double bs_mean[3] = {0}, ls_mean = 0;
	for (int k = 0; k < 3; k++) {
		struct sample_geometry g = {d[k][0], d[k][1], 15, 0, 0};
		CHECK_EQ(sample_eval(s, &g, &t), OGM_OK);
		char rel[64];
		const float *bs[3] = {t.body_specular[0], t.body_specular[1],
		                      t.body_specular[2]};
		const float *ls[1] = {t.light_specular};
		snprintf(rel, sizeof(rel), "body_specular/%s", files[k]);
		check_exr(rel, rgb, 3, bs, d[k][0], d[k][1]);
		snprintf(rel, sizeof(rel), "light_specular/%s", files[k]);
		check_exr(rel, y, 1, ls, d[k][0], d[k][1]);
		for (int c = 0; c < 3; c++)
			bs_mean[c] += mean(t.body_specular[c]) / 3.0;
		ls_mean += mean(t.light_specular) / 3.0;
	}
	CHECK(ls_mean > 0.0);
	const float *bd[3] = {t.body_diffuse[0], t.body_diffuse[1],
	                      t.body_diffuse[2]};
	const float *ld[1] = {t.light_diffuse};
	check_exr("body_diffuse.exr", rgb, 3, bd, -1, 0);
	check_exr("light_diffuse.exr", y, 1, ld, -1, 0);

	char p[256];
	snprintf(p, sizeof(p), "%s/out/summary.json", tmp);
	json_error_t je;
	json_t *root = json_load_file(p, 0, &je);
	CHECK(root != NULL);
	if (root) {
		json_t *m = json_object_get(root, "mean");
		CHECK(json_is_object(m));
		CHECK(strcmp(json_string_value(json_object_get(root, "sample")),
		             "silk-red") == 0);
		CHECK_EQ(
		        json_integer_value(json_object_get(root, "directions")),
		        3);
		CHECK_EQ(json_integer_value(json_object_get(root, "width")), W);
		CHECK_EQ(json_integer_value(json_object_get(root, "seed")), 3);
		double v =
		        json_real_value(json_object_get(m, "light_specular"));
		CHECK(fabs(v - ls_mean) < 1e-9 * (1 + ls_mean));
		v = json_real_value(json_object_get(m, "light_diffuse"));
		CHECK(fabs(v - mean(t.light_diffuse)) < 1e-9);
		for (int c = 0; c < 3; c++) {
			v = json_real_value(json_array_get(
			        json_object_get(m, "body_specular"),
			        (size_t)c));
			CHECK(fabs(v - bs_mean[c]) < 1e-9 * (1 + bs_mean[c]));
			v = json_real_value(json_array_get(
			        json_object_get(m, "body_diffuse"), (size_t)c));
			CHECK(fabs(v - mean(t.body_diffuse[c])) < 1e-9);
		}
		json_decref(root);
	}
	sample_truth_clear(&t);
	sample_free(s);
}

/* Each bad input is an exact error code and a message naming the line. */
static void bad_csv(const char *text, int want, const char *in_msg)
{
	write_file("bad.csv", text);
	char dirs[128], out[128], msg[256];
	snprintf(dirs, sizeof(dirs), "%s/bad.csv", tmp);
	snprintf(out, sizeof(out), "%s/out_bad", tmp);
	struct truth_opts o;
	truth_opts_default(&o);
	o.sample = "cotton-red";
	o.width = 8;
	o.height = 8;
	o.directions = dirs;
	o.out = out;
	CHECK_EQ(truth_write(&o, msg, sizeof(msg)), want);
	if (!strstr(msg, in_msg)) {
		fprintf(stderr, "message '%s' lacks '%s'\n", msg, in_msg);
		check_failures++;
	}
	/* nothing written before the input is known good */
	CHECK(access(out, F_OK) != 0);
}

static void test_errors(void)
{
	bad_csv("theta,phi,file\n15,180,a.exr\n", OGM_ERR_PARSE, "bad.csv:1:");
	bad_csv("", OGM_ERR_PARSE, "empty");
	bad_csv("theta_deg,phi_deg,file\n", OGM_ERR_PARSE, "no directions");
	bad_csv("theta_deg,phi_deg,file\n15,180,a.exr\n15,x,b.exr\n",
	        OGM_ERR_PARSE, "bad.csv:3:");
	bad_csv("theta_deg,phi_deg,file\n95,0,a.exr\n", OGM_ERR_PARSE,
	        "bad.csv:2:");
	bad_csv("theta_deg,phi_deg,file\n15,180\n", OGM_ERR_PARSE,
	        "bad.csv:2: expected 3 fields");
	bad_csv("theta_deg,phi_deg,file\n15,180,a.exr,x\n", OGM_ERR_PARSE,
	        "bad.csv:2: expected 3 fields");
	bad_csv("theta_deg,phi_deg,file\n15,180,../a.exr\n", OGM_ERR_PARSE,
	        "bad.csv:2:");
	bad_csv("theta_deg,phi_deg,file\n15,180,sub/a.exr\n", OGM_ERR_PARSE,
	        "bad.csv:2:");
	bad_csv("theta_deg,phi_deg,file\n15,180,a.png\n", OGM_ERR_PARSE,
	        "bad.csv:2:");
	bad_csv("theta_deg,phi_deg,file\n15,180,a.exr\n16,180,a.exr\n",
	        OGM_ERR_PARSE, "bad.csv:3: duplicate");

	char msg[256], out[128];
	snprintf(out, sizeof(out), "%s/out_bad", tmp);
	struct truth_opts o;
	truth_opts_default(&o);
	o.sample = "cotton-red";
	o.directions = "/nonexistent/directions.csv";
	o.out = out;
	CHECK_EQ(truth_write(&o, msg, sizeof(msg)), OGM_ERR_NOT_FOUND);
	o.sample = "velvet";
	CHECK_EQ(truth_write(&o, msg, sizeof(msg)), OGM_ERR_NOT_FOUND);
	CHECK(strstr(msg, "velvet") != NULL);
	o.sample = "white";
	o.width = 0;
	CHECK_EQ(truth_write(&o, msg, sizeof(msg)), OGM_ERR_INVAL);
	CHECK_EQ(truth_write(NULL, msg, sizeof(msg)), OGM_ERR_INVAL);
}

static int run_main(int argc, const char **argv)
{
	return truth_main(argc, (char **)argv);
}

static void test_cli(void)
{
	char dirs[128], out[128];
	snprintf(dirs, sizeof(dirs), "%s/directions.csv", tmp);
	snprintf(out, sizeof(out), "%s/out_cli", tmp);
	const char *a1[] = {"truth", "--sample", "list", NULL};
	CHECK_EQ(run_main(3, a1), 0);
	const char *a2[] = {"truth", "--bogus", NULL};
	CHECK_EQ(run_main(2, a2), 2);
	const char *a3[] = {"truth", "--size", "12x", dirs, out, NULL};
	CHECK_EQ(run_main(5, a3), 2);
	const char *a4[] = {
	        "truth", "--sample", "plastic-blue", "--size", "16x8", "--seed",
	        "5",     "--stage",  "30",           dirs,     out,    NULL};
	CHECK_EQ(run_main(11, a4), 0);
	char p[256];
	snprintf(p, sizeof(p), "%s/light_specular/t040_p090.exr", out);
	struct ogm_exr *img = NULL;
	CHECK_EQ(ogm_exr_read(p, &img, NULL, 0), OGM_OK);
	if (img) {
		CHECK_EQ(ogm_exr_width(img), 16);
		CHECK_EQ(ogm_exr_height(img), 8);
		ogm_exr_free(img);
	}
	const char *a5[] = {"truth",  "--shares", "--sample", "silk-red",
	                    "--size", "32x32",    NULL};
	CHECK_EQ(run_main(6, a5), 0);
	const char *a6[] = {"truth", "--shares", "--sample", "nope", NULL};
	CHECK_EQ(run_main(4, a6), 1);
	const char *a7[] = {"truth", "--sample", "nope", dirs, out, NULL};
	CHECK_EQ(run_main(5, a7), 1);
}

int main(void)
{
	snprintf(tmp, sizeof(tmp), "/tmp/ogm_truth_XXXXXX");
	if (!mkdtemp(tmp)) {
		perror("mkdtemp");
		return 1;
	}
	test_layout();
	test_errors();
	test_cli();
	char cmd[128];
	snprintf(cmd, sizeof(cmd), "rm -rf '%s'", tmp);
	if (system(cmd) != 0)
		fprintf(stderr, "could not remove %s\n", tmp);
	return check_report();
}
