/* truth.c - exact component images in the `ogm separate` OUT layout */
#include "truth.h"

#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "common/text.h"    // ogm_text_fprintf
#include "common/exr.h"     // ogm_exr_new, ogm_exr_write
#include "ogm_err.h"        // enum ogm_err
#include "common/version.h" // OGM_VERSION

#define TRUTH_MAX_DIRS 100000

void truth_opts_default(struct truth_opts *o)
{
	memset(o, 0, sizeof(*o));
	o->width = 512;
	o->height = 512;
	o->seed = 1;
	o->theta_c_deg = 15.0;
	o->phi_c_deg = 0.0;
	o->stage_deg = 0.0;
}

__attribute__((format(printf, 4, 5))) static int
fail(char *msg, size_t len, int err, const char *fmt, ...)
{
	if (msg && len) {
		va_list ap;
		va_start(ap, fmt);
		vsnprintf(msg, len, fmt, ap);
		va_end(ap);
	}
	return err;
}

struct direction {
	double theta_deg, phi_deg;
	char *file;
};

static void dirs_free(struct direction *d, size_t n)
{
	for (size_t i = 0; i < n; i++)
		free(d[i].file);
	free(d);
}

/* A file name from directions.csv must stay inside OUT/<component>/. */
static int file_name_ok(const char *f)
{
	if (!f[0] || f[0] == '/' || strstr(f, "..") || strchr(f, '/') ||
	    strchr(f, '\\'))
		return 0;
	size_t n = strlen(f);
	return n > 4 && strcmp(f + n - 4, ".exr") == 0;
}

/* Parse directions.csv: header theta_deg,phi_deg,file; then one row per
 * direction. Errors name the line. */
static int dirs_read(const char *path, struct direction **out, size_t *count,
                     char *msg, size_t len)
{
	FILE *f = fopen(path, "r");
	if (!f)
		return fail(msg, len,
		            errno == ENOENT ? OGM_ERR_NOT_FOUND : OGM_ERR_IO,
		            "%s: %s", path, strerror(errno));
	struct direction *d = NULL;
	size_t n = 0, cap = 0;
	char line[1024];
	int lineno = 0, err = OGM_OK;
	while (fgets(line, sizeof(line), f)) {
		lineno++;
		size_t l = strlen(line);
		if (l == sizeof(line) - 1 && line[l - 1] != '\n') {
			err = fail(msg, len, OGM_ERR_PARSE,
			           "%s:%d: line too long", path, lineno);
			break;
		}
		while (l && (line[l - 1] == '\n' || line[l - 1] == '\r'))
			line[--l] = '\0';
		if (lineno == 1) {
			if (strcmp(line, "theta_deg,phi_deg,file") != 0) {
				err = fail(msg, len, OGM_ERR_PARSE,
				           "%s:1: header must be "
				           "theta_deg,phi_deg,file",
				           path);
				break;
			}
			continue;
		}
		if (l == 0)
			continue;
		char *c1 = strchr(line, ','),
		     *c2 = c1 ? strchr(c1 + 1, ',') : 0;
		if (!c2 || strchr(c2 + 1, ',')) {
			err = fail(msg, len, OGM_ERR_PARSE,
			           "%s:%d: expected 3 fields", path, lineno);
			break;
		}
		*c1 = *c2 = '\0';
		char *e1, *e2;
		double th = strtod(line, &e1), ph = strtod(c1 + 1, &e2);
		if (e1 == line || *e1 || e2 == c1 + 1 || *e2 || !isfinite(th) ||
		    !isfinite(ph) || th < 0.0 || th > 90.0) {
			err = fail(msg, len, OGM_ERR_PARSE,
			           "%s:%d: bad angle (theta 0..90 deg)", path,
			           lineno);
			break;
		}
		if (!file_name_ok(c2 + 1)) {
			err = fail(msg, len, OGM_ERR_PARSE,
			           "%s:%d: file must be a plain name ending "
			           "in .exr",
			           path, lineno);
			break;
		}
		for (size_t i = 0; i < n; i++)
			if (strcmp(d[i].file, c2 + 1) == 0) {
				err = fail(msg, len, OGM_ERR_PARSE,
				           "%s:%d: duplicate file %s", path,
				           lineno, c2 + 1);
				break;
			}
		if (err)
			break;
		if (n == TRUTH_MAX_DIRS) {
			err = fail(msg, len, OGM_ERR_RANGE,
			           "%s:%d: more than %d directions", path,
			           lineno, TRUTH_MAX_DIRS);
			break;
		}
		if (n == cap) {
			size_t nc = cap ? cap * 2 : 64;
			struct direction *nd = realloc(d, nc * sizeof(*d));
			if (!nd) {
				err = OGM_ERR_NOMEM;
				break;
			}
			d = nd;
			cap = nc;
		}
		d[n].theta_deg = th;
		d[n].phi_deg = ph;
		d[n].file = strdup(c2 + 1);
		if (!d[n].file) {
			err = OGM_ERR_NOMEM;
			break;
		}
		n++;
	}
	if (!err && ferror(f))
		err = fail(msg, len, OGM_ERR_IO, "%s: read error", path);
	if (!err && lineno == 0)
		err = fail(msg, len, OGM_ERR_PARSE, "%s: empty file", path);
	if (!err && n == 0)
		err = fail(msg, len, OGM_ERR_PARSE, "%s: no directions", path);
	fclose(f);
	if (err) {
		dirs_free(d, n);
		if (err == OGM_ERR_NOMEM)
			fail(msg, len, err, "out of memory");
		return err;
	}
	*out = d;
	*count = n;
	return OGM_OK;
}

static int make_dir(const char *path, char *msg, size_t len)
{
	if (mkdir(path, 0777) != 0 && errno != EEXIST)
		return fail(msg, len, OGM_ERR_IO, "%s: %s", path,
		            strerror(errno));
	struct stat st;
	if (stat(path, &st) != 0 || !S_ISDIR(st.st_mode))
		return fail(msg, len, OGM_ERR_IO, "%s: not a directory", path);
	return OGM_OK;
}

static double plane_mean(const float *p, size_t n)
{
	double s = 0.0;
	for (size_t i = 0; i < n; i++)
		s += p[i];
	return n ? s / (double)n : 0.0;
}

/* Write planes (1 = Y, 3 = RGB) of a truth image to path; a direction
 * (theta >= 0) for the specular files, none for the diffuse ones. */
static int write_planes(const char *path, int w, int h, const float *const *p,
                        int nch, double theta, double phi, const char *quantity,
                        char *msg, size_t len)
{
	static const char *const rgb[] = {"R", "G", "B"};
	static const char *const y[] = {"Y"};
	char why[256];
	struct ogm_exr *img =
	        ogm_exr_new(w, h, nch == 3 ? rgb : y, nch, why, sizeof(why));
	if (!img)
		return fail(msg, len, OGM_ERR_NOMEM, "%s: %s", path, why);
	size_t n = (size_t)w * (size_t)h;
	for (int c = 0; c < nch; c++)
		memcpy(ogm_exr_plane(img, nch == 3 ? rgb[c] : y[0]), p[c],
		       n * sizeof(float));
	int err;
	err = ogm_exr_set_standard(img, theta >= 0.0 ? theta : NAN, phi,
	                           "reflectance factor", msg, len);
	if (!err)
		err = ogm_exr_set_string(img, OGM_EXR_ATTR_QUANTITY, quantity,
		                         msg, len);
	if (!err)
		err = ogm_exr_write(img, path, msg, len);
	ogm_exr_free(img);
	return err;
}

static int join(char *buf, size_t len, const char *a, const char *b,
                const char *c)
{
	int r = snprintf(buf, len, "%s/%s%s%s", a, b, c ? "/" : "", c ? c : "");
	return r > 0 && (size_t)r < len ? OGM_OK : OGM_ERR_OVERFLOW;
}

static json_t *json_rgb(const double v[3])
{
	return json_pack("[f,f,f]", v[0], v[1], v[2]);
}

int truth_write(const struct truth_opts *o, char *msg, size_t len)
{
	if (msg && len)
		msg[0] = '\0';
	if (!o || !o->sample || !o->directions || !o->out)
		return fail(msg, len, OGM_ERR_INVAL, "missing argument");
	if (o->width <= 0 || o->height <= 0 || o->width > 16384 ||
	    o->height > 16384)
		return fail(msg, len, OGM_ERR_INVAL, "bad image size %dx%d",
		            o->width, o->height);
	if (sample_lookup(o->sample) != OGM_OK) {
		char why[512];
		sample_unknown(why, sizeof(why), o->sample);
		return fail(msg, len, OGM_ERR_NOT_FOUND, "%s", why);
	}

	struct direction *dirs = NULL;
	size_t ndirs = 0;
	int err = dirs_read(o->directions, &dirs, &ndirs, msg, len);
	if (err)
		return err;

	struct sample *s = sample_new(o->sample, o->seed);
	struct sample_truth t = {0};
	char path[PATH_MAX];
	int w = o->width, h = o->height;
	size_t n = (size_t)w * (size_t)h;
	double bs_sum[3] = {0}, ls_sum = 0.0;
	if (!s) {
		err = fail(msg, len, OGM_ERR_NOMEM, "out of memory");
		goto out;
	}
	err = sample_truth_init(&t, w, h);
	if (err) {
		fail(msg, len, err, "out of memory");
		goto out;
	}
	err = make_dir(o->out, msg, len);
	for (int k = 0; !err && k < 2; k++) {
		err = join(path, sizeof(path), o->out,
		           k ? "light_specular" : "body_specular", NULL);
		if (!err)
			err = make_dir(path, msg, len);
	}
	if (err)
		goto out;

	struct sample_geometry g = {
	        .theta_c_deg = o->theta_c_deg,
	        .phi_c_deg = o->phi_c_deg,
	        .stage_deg = o->stage_deg,
	};
	for (size_t d = 0; d < ndirs; d++) {
		g.theta_i_deg = dirs[d].theta_deg;
		g.phi_i_deg = dirs[d].phi_deg;
		err = sample_eval(s, &g, &t);
		if (err) {
			fail(msg, len, err, "evaluating %s", dirs[d].file);
			goto out;
		}
		const float *bs[3] = {t.body_specular[0], t.body_specular[1],
		                      t.body_specular[2]};
		const float *ls[1] = {t.light_specular};
		err = join(path, sizeof(path), o->out, "body_specular",
		           dirs[d].file);
		if (!err)
			err = write_planes(
			        path, w, h, bs, 3, g.theta_i_deg, g.phi_i_deg,
			        "ground truth: body-colour specular", msg, len);
		if (!err)
			err = join(path, sizeof(path), o->out, "light_specular",
			           dirs[d].file);
		if (!err)
			err = write_planes(
			        path, w, h, ls, 1, g.theta_i_deg, g.phi_i_deg,
			        "ground truth: light-colour specular", msg,
			        len);
		if (err)
			goto out;
		for (int c = 0; c < 3; c++)
			bs_sum[c] += plane_mean(t.body_specular[c], n);
		ls_sum += plane_mean(t.light_specular, n);
	}

	/* The diffuse planes do not depend on the direction: the last
	 * evaluation's are the sample's. */
	const float *bd[3] = {t.body_diffuse[0], t.body_diffuse[1],
	                      t.body_diffuse[2]};
	const float *ld[1] = {t.light_diffuse};
	err = join(path, sizeof(path), o->out, "body_diffuse.exr", NULL);
	if (!err)
		err = write_planes(path, w, h, bd, 3, -1.0, 0.0,
		                   "ground truth: body-colour diffuse", msg,
		                   len);
	if (!err)
		err = join(path, sizeof(path), o->out, "light_diffuse.exr",
		           NULL);
	if (!err)
		err = write_planes(path, w, h, ld, 1, -1.0, 0.0,
		                   "ground truth: light-colour diffuse", msg,
		                   len);
	if (err)
		goto out;

	double bdm[3], bsm[3];
	for (int c = 0; c < 3; c++) {
		bdm[c] = plane_mean(t.body_diffuse[c], n);
		bsm[c] = bs_sum[c] / (double)ndirs;
	}
	struct sample_info info;
	sample_get_info(s, &info);
	json_t *root = json_pack(
	        "{s:s, s:s, s:s, s:I, s:i, s:i, s:I, s:{s:f, s:f}, s:f, "
	        "s:[f,f,f], s:f, s:{s:o, s:f, s:o, s:f}}",
	        "generator", "ogm-sim truth", "software",
	        "ogm " OGM_VERSION " (build " OGM_VERSION_BUILD ")", "sample",
	        o->sample, "seed", (json_int_t)o->seed, "width", w, "height", h,
	        "directions", (json_int_t)ndirs, "camera", "theta_deg",
	        o->theta_c_deg, "phi_deg", o->phi_c_deg, "stage_deg",
	        o->stage_deg, "body_color", info.body_color[0],
	        info.body_color[1], info.body_color[2], "white_reflectance",
	        info.white_reflectance, "mean", "body_diffuse", json_rgb(bdm),
	        "light_diffuse", plane_mean(t.light_diffuse, n),
	        "body_specular", json_rgb(bsm), "light_specular",
	        ls_sum / (double)ndirs);
	if (!root) {
		err = fail(msg, len, OGM_ERR_NOMEM, "out of memory");
		goto out;
	}
	err = join(path, sizeof(path), o->out, "summary.json", NULL);
	if (!err && json_dump_file(root, path,
	                           JSON_SORT_KEYS | JSON_INDENT(2) |
	                                   JSON_REAL_PRECISION(17)) != 0)
		err = fail(msg, len, OGM_ERR_IO, "%s: cannot write", path);
	json_decref(root);
out:
	sample_truth_clear(&t);
	sample_free(s);
	dirs_free(dirs, ndirs);
	return err;
}

static const char truth_usage[] =
        "usage: ogm-sim truth [options] DIRECTIONS.csv OUT\n"
        "       ogm-sim truth --shares [options]\n"
        "Writes the exact four components of a sample (separate-OUT\n"
        "layout: body_diffuse.exr, light_diffuse.exr, body_specular/,\n"
        "light_specular/, summary.json) for the directions of a\n"
        "directions.csv (header theta_deg,phi_deg,file).\n"
        "  --sample NAME     sample (default silk-red; 'list' lists them)\n"
        "  --size WxH        image size (default 512x512)\n"
        "  --seed N          texture seed (default 1)\n"
        "  --camera T,P      camera elevation, azimuth deg (default 15,0)\n"
        "  --stage DEG       stage rotation (default 0)\n"
        "  --shares          print Table 2 from truth instead: shares of\n"
        "                    light- and body-colour specular in the total\n"
        "                    reflectance (all samples unless --sample)\n"
        "  --light T,P       light direction for --shares (default 15,180)\n";

static int parse_pair(const char *s, double *a, double *b)
{
	char *e;
	*a = strtod(s, &e);
	if (e == s || *e != ',' || !isfinite(*a))
		return -1;
	const char *s2 = e + 1;
	*b = strtod(s2, &e);
	return (e == s2 || *e || !isfinite(*b)) ? -1 : 0;
}

static int print_shares(const char *name, const struct truth_opts *o, double lt,
                        double lp)
{
	struct sample *s = sample_new(name, o->seed);
	if (!s) {
		char why[512];
		sample_unknown(why, sizeof(why), name);
		ogm_text_fprintf(stderr, "ogm-sim truth: %s\n", why);
		return 1;
	}
	struct sample_geometry g = {lt, lp, o->theta_c_deg, o->phi_c_deg,
	                            o->stage_deg};
	double ls, bs, df;
	int err = sample_shares(s, &g, o->width, o->height, &ls, &bs, &df);
	sample_free(s);
	if (err) {
		ogm_text_fprintf(stderr, "ogm-sim truth: %s: %s\n", name,
		                 ogm_strerror(err));
		return 1;
	}
	printf("%-15s %6.1f %6.1f %6.1f\n", name, 100.0 * ls, 100.0 * bs,
	       100.0 * df);
	return 0;
}

int truth_main(int argc, char **argv)
{
	static const struct option opts[] = {
	        {"sample", required_argument, NULL, 's'},
	        {"size", required_argument, NULL, 'z'},
	        {"seed", required_argument, NULL, 'S'},
	        {"camera", required_argument, NULL, 'c'},
	        {"stage", required_argument, NULL, 't'},
	        {"shares", no_argument, NULL, 'T'},
	        {"light", required_argument, NULL, 'l'},
	        {"help", no_argument, NULL, 'h'},
	        {NULL, 0, NULL, 0},
	};
	struct truth_opts o;
	truth_opts_default(&o);
	int shares = 0;
	double lt = 15.0, lp = 180.0;
	const char *sample = NULL;
	optind = 1;
	int ch;
	while ((ch = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
		char *e, tail;
		switch (ch) {
		case 's':
			sample = optarg;
			break;
		case 'z':
			if (sscanf(optarg, "%dx%d%c", &o.width, &o.height,
			           &tail) != 2 ||
			    o.width <= 0 || o.height <= 0 || o.width > 16384 ||
			    o.height > 16384) {
				ogm_text_fprintf(stderr,
				                 "ogm-sim truth: bad --size\n");
				return 2;
			}
			break;
		case 'S':
			o.seed = strtoull(optarg, &e, 0);
			if (e == optarg || *e) {
				ogm_text_fprintf(stderr,
				                 "ogm-sim truth: bad --seed\n");
				return 2;
			}
			break;
		case 'c':
			if (parse_pair(optarg, &o.theta_c_deg, &o.phi_c_deg)) {
				fprintf(stderr,
				        "ogm-sim truth: bad --camera\n");
				return 2;
			}
			break;
		case 't':
			o.stage_deg = strtod(optarg, &e);
			if (e == optarg || *e || !isfinite(o.stage_deg)) {
				ogm_text_fprintf(
				        stderr, "ogm-sim truth: bad --stage\n");
				return 2;
			}
			break;
		case 'T':
			shares = 1;
			break;
		case 'l':
			if (parse_pair(optarg, &lt, &lp)) {
				ogm_text_fprintf(
				        stderr, "ogm-sim truth: bad --light\n");
				return 2;
			}
			break;
		case 'h':
			fputs(truth_usage, stdout);
			return 0;
		default:
			fputs(truth_usage, stderr);
			return 2;
		}
	}
	size_t nnames;
	const char *const *names = sample_names(&nnames);
	if (sample && strcmp(sample, "list") == 0) {
		for (size_t i = 0; i < nnames; i++)
			puts(names[i]);
		return 0;
	}
	if (shares) {
		printf("# Table 2 from truth: light (%g, %g) deg, camera (%g, "
		       "%g) deg, stage %g deg, %dx%d, seed %llu\n",
		       lt, lp, o.theta_c_deg, o.phi_c_deg, o.stage_deg, o.width,
		       o.height, (unsigned long long)o.seed);
		printf("%-15s %6s %6s %6s\n", "# sample", "ls%", "bs%",
		       "diff%");
		if (sample)
			return print_shares(sample, &o, lt, lp);
		int rc = 0;
		for (size_t i = 0; i < nnames; i++)
			if (strcmp(names[i], "white") != 0)
				rc |= print_shares(names[i], &o, lt, lp);
		return rc;
	}
	if (argc - optind != 2) {
		fputs(truth_usage, stderr);
		return 2;
	}
	o.sample = sample ? sample : "silk-red";
	o.directions = argv[optind];
	o.out = argv[optind + 1];
	char msg[512];
	int err = truth_write(&o, msg, sizeof(msg));
	if (err) {
		ogm_text_fprintf(stderr, "ogm-sim truth: %s (%s)\n", msg,
		                 ogm_strerror(err));
		return 1;
	}
	return 0;
}
