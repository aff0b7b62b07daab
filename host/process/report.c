/* report.c - the HTML report (see report.h) */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <jansson.h>

#include "common/errmsg.h" // ogm_errmsg_set
#include "common/text.h"   // ogm_text_put_html
#include "util/log.h"      // log_info
#include "ogm_err.h"
#include "common/outdir.h" // ogm_outdir_*
#include "util/path.h"     // path_join
#include "process/report.h"
#include "process/report_assets.h" // report_assets_*
#include "process/report_data.h"   // report_data_json
#include "process/report_images.h" // report_images_write
#include "common/version.h"        // OGM_VERSION

struct rctx {
	const struct report_opts *o;
	FILE *html;
	char *msg;
	size_t len;
	const char *tmp;
	json_t *summary, *analysis, *evaluation;
	json_t *manifest; /* the input dataset's, or NULL */
	json_t *meta;     /* data/meta.js */
	double theta, phi;
	int panel;      /* index of the panel direction in summary.json */
	char base[256]; /* the direction's file name */
};

/* The message into the caller's buffer; returns err. */
#define rfail(c, err, ...)                                                     \
	ogm_errmsg_set((c)->msg, (c)->len, (err), __VA_ARGS__)

void report_opts_default(struct report_opts *o)
{
	memset(o, 0, sizeof(*o));
}

static json_t *load_json(struct rctx *c, const char *dir, const char *name,
                         int *err)
{
	char p[PATH_MAX];
	json_error_t je;
	json_t *j;

	path_join(p, sizeof(p), dir, name, NULL);
	j = json_load_file(p, 0, &je);
	if (!j)
		*err = rfail(
		        c, access(p, F_OK) ? OGM_ERR_NOT_FOUND : OGM_ERR_PARSE,
		        "%s: %s (line %d)", p, je.text, je.line);
	return j;
}

static int copy_file(struct rctx *c, const char *from, const char *to)
{
	FILE *a = fopen(from, "rb"), *b;
	char buf[65536];
	size_t n;
	int err = OGM_OK;

	if (!a)
		return rfail(c,
		             errno == ENOENT ? OGM_ERR_NOT_FOUND : OGM_ERR_IO,
		             "%s: %s", from, strerror(errno));
	b = fopen(to, "wb");
	if (!b) {
		fclose(a);
		return rfail(c, OGM_ERR_IO, "%s: %s", to, strerror(errno));
	}
	while ((n = fread(buf, 1, sizeof(buf), a)) > 0)
		if (fwrite(buf, 1, n, b) != n) {
			err = rfail(c, OGM_ERR_IO, "%s: %s", to,
			            strerror(errno));
			break;
		}
	if (ferror(a))
		err = rfail(c, OGM_ERR_IO, "%s: read error", from);
	fclose(a);
	if (fclose(b) && !err)
		err = rfail(c, OGM_ERR_IO, "%s: %s", to, strerror(errno));
	return err;
}

static double num(json_t *o, const char *path)
{
	/* "a.b.c" lookup */
	char key[64];
	const char *s = path;
	while (o && *s) {
		const char *dot = strchr(s, '.');
		size_t n = dot ? (size_t)(dot - s) : strlen(s);
		if (n >= sizeof(key))
			return NAN;
		memcpy(key, s, n);
		key[n] = 0;
		o = json_object_get(o, key);
		s += n + (dot ? 1 : 0);
	}
	return json_is_number(o) ? json_number_value(o) : NAN;
}

static void pct(FILE *f, double v)
{
	if (isfinite(v))
		fprintf(f, "<td>%.1f %%</td>", 100 * v);
	else
		fprintf(f, "<td>–</td>");
}

/* v at 4 decimals with a real minus sign; what rounds to zero is 0.0000
 * (no "-0.0000"). */
static void dec4(FILE *f, double v)
{
	if (fabs(v) < 0.00005)
		v = 0;
	fprintf(f, "%s%.4f", v < 0 ? "−" : "", fabs(v));
}

static void val(FILE *f, double v)
{
	fprintf(f, "<td>");
	if (isfinite(v))
		dec4(f, v);
	else
		fprintf(f, "–");
	fprintf(f, "</td>");
}

/* A dotted-path string of j ("a.b"), or NULL. */
static const char *str_at(json_t *j, const char *path)
{
	char key[64];
	const char *s = path;

	while (j && *s) {
		const char *dot = strchr(s, '.');
		size_t n = dot ? (size_t)(dot - s) : strlen(s);
		if (n >= sizeof(key))
			return NULL;
		memcpy(key, s, n);
		key[n] = 0;
		j = json_object_get(j, key);
		s += n + (dot ? 1 : 0);
	}
	return json_string_value(j);
}

/* A header row: label and the (escaped) text, or nothing without text. */
static void row(FILE *f, const char *label, const char *text)
{
	if (!text || !*text)
		return;
	fprintf(f, "<tr><th>%s</th><td>", label);
	ogm_text_put_html(f, text);
	fprintf(f, "</td></tr>\n");
}

/* Capture duration in rig time: first start to last end over the
 * manifest's captures (NAN without them). */
static double capture_hours(json_t *man)
{
	json_t *caps = json_object_get(man, "captures"), *e;
	double lo = INFINITY, hi = -INFINITY;
	size_t i;

	json_array_foreach(caps, i, e)
	{
		json_t *t = json_object_get(e, "rig_time_us");
		double a = json_number_value(json_array_get(t, 0)),
		       b = json_number_value(json_array_get(t, 1));
		if (json_array_size(t) == 2) {
			lo = a < lo ? a : lo;
			hi = b > hi ? b : hi;
		}
	}
	return hi >= lo ? (hi - lo) / 3.6e9 : NAN;
}

/* Header: what was measured, when, how, with which software. */
static void header(struct rctx *c)
{
	FILE *f = c->html;
	json_t *man = c->manifest, *s = c->summary, *cam, *plan, *ex, *v;
	char buf[512];
	size_t i;
	int n = 0;

	cam = json_object_get(man, "camera");
	plan = json_object_get(man, "plan");
	fprintf(f, "<table class=\"meta\">\n");
	row(f, "sample", str_at(man, "sample"));
	row(f, "input", str_at(s, "input.path"));
	row(f, "captured (UTC)", str_at(man, "created"));
	if (isfinite(capture_hours(man))) {
		snprintf(buf, sizeof(buf), "%.2f h of rig time",
		         capture_hours(man));
		row(f, "duration", buf);
	}
	if (plan) {
		ex = json_object_get(plan, "exposures_s");
		n = snprintf(buf, sizeof(buf), "%g directions, %zu exposures (",
		             num(plan, "directions"), json_array_size(ex));
		json_array_foreach(ex, i,
		                   v) if (n > 0 && (size_t)n < sizeof(buf)) n +=
		        snprintf(buf + n, sizeof(buf) - (size_t)n, "%s%g",
		                 i ? ", " : "", json_number_value(v));
		if (n > 0 && (size_t)n < sizeof(buf))
			snprintf(buf + n, sizeof(buf) - (size_t)n,
			         " s), plan %s",
			         str_at(plan, "source") ? str_at(plan, "source")
			                                : "?");
		row(f, "plan", buf);
	}
	snprintf(buf, sizeof(buf), "camera at θ = %g°, φ = %g°; firmware %s",
	         num(man, "rig.camera_theta_deg"),
	         num(man, "rig.camera_phi_deg"),
	         str_at(man, "rig.firmware") ? str_at(man, "rig.firmware")
	                                     : "?");
	if (man)
		row(f, "rig", buf);
	if (cam) {
		snprintf(buf, sizeof(buf), "%s (%s), %g × %g pixels, %g bit",
		         str_at(cam, "name") ? str_at(cam, "name") : "?",
		         str_at(cam, "driver") ? str_at(cam, "driver") : "?",
		         json_number_value(json_array_get(
		                 json_object_get(cam, "roi"), 0)),
		         json_number_value(json_array_get(
		                 json_object_get(cam, "roi"), 1)),
		         num(cam, "sensor.bit_depth"));
		row(f, "camera", buf);
		row(f, "camera profile", str_at(cam, "profile"));
	}
	snprintf(buf, sizeof(buf), "%g directions, %g × %g pixels",
	         num(s, "input.directions"), num(s, "input.width"),
	         num(s, "input.height"));
	row(f, "separated", buf);
	snprintf(buf, sizeof(buf),
	         "separation ogm %s (build %s), report ogm %s "
	         "(build %s)",
	         str_at(s, "software.version") ? str_at(s, "software.version")
	                                       : "?",
	         str_at(s, "software.build") ? str_at(s, "software.build")
	                                     : "?",
	         OGM_VERSION, OGM_VERSION_BUILD);
	row(f, "software", buf);
	snprintf(buf, sizeof(buf),
	         "%s: generalized dichromatic model; threshold %s "
	         "(k = %g), colour split %s, sd %s",
	         /* a separation older than --method ran the rule */
	         str_at(s, "parameters.method") ? str_at(s, "parameters.method")
	                                        : "paper rule",
	         str_at(s, "parameters.threshold")
	                 ? str_at(s, "parameters.threshold")
	                 : "?",
	         num(s, "parameters.k"),
	         str_at(s, "parameters.color_split")
	                 ? str_at(s, "parameters.color_split")
	                 : "?",
	         str_at(s, "parameters.sd") ? str_at(s, "parameters.sd") : "?");
	row(f, "method", buf);
	fprintf(f, "</table>\n");
}

/* files/: copies of the files the page's numbers come from, linked. */
static int data_links(struct rctx *c)
{
	struct {
		const char *dir, *name, *as; /* as: the copy's name */
	} fl[] = {
	        {c->o->input, "manifest.json", NULL},
	        {c->o->input, "plan.yaml", NULL},
	        {c->o->separated, "summary.json", NULL},
	        {c->o->analysis, "analysis.json", NULL},
	        {c->o->analysis, "table2.csv", NULL},
	        {c->o->analysis, "fig3.csv", NULL},
	        {c->o->analysis, "fig6.csv", NULL},
	        {c->o->analysis, "fig7.csv", NULL},
	        {c->o->evaluation, "evaluation.json", NULL},
	        {c->o->evaluation, "table3.csv", NULL},
	        {c->o->truth, "summary.json", "truth_summary.json"},
	};
	char from[PATH_MAX], to[PATH_MAX + 64];
	int err;

	fprintf(c->html, "<p class=\"links\">Data of this page: ");
	for (size_t i = 0; i < sizeof(fl) / sizeof(*fl); i++) {
		if (!fl[i].dir)
			continue;
		path_join(from, sizeof(from), fl[i].dir, fl[i].name, NULL);
		if (access(from, F_OK))
			continue; /* e.g. no plan.yaml in a plain directory */
		const char *as = fl[i].as ? fl[i].as : fl[i].name;
		snprintf(to, sizeof(to), "%s/files/%s", c->tmp, as);
		if ((err = copy_file(c, from, to)))
			return err;
		fprintf(c->html, "<a href=\"files/%s\">%s</a> ", as, as);
	}
	fprintf(c->html, "(copies) and the arrays in <code>data/</code> "
	                 "(format: docs/formats.md, “Report”).</p>\n");
	return OGM_OK;
}

/* The containers the script fills (report.js), with what they show. */
static void sections(struct rctx *c)
{
	FILE *f = c->html;

	fprintf(f,
	        "<section id=\"images\"><h2>Component images</h2>\n"
	        "<p class=\"note\">Specular components and the measured "
	        "input at the light direction θ = %g°, φ = %g° (<code>",
	        c->theta, c->phi);
	ogm_text_put_html(f, c->base); /* a file name of the input: any text */
	fprintf(f,
	        "</code>); the diffuse components do not depend on it. "
	        "One colour scale for all images of a quantity (reflectance "
	        "factor) unless “per image” is chosen. Wheel or +/− zooms, "
	        "dragging pans (all images together); in “select region” "
	        "mode dragging sets the region of the hemisphere maps.</p>\n"
	        "<div class=\"controls\" id=\"img-controls\"></div>\n"
	        "<div class=\"panels\" id=\"img-panels\"></div></section>\n");
	if (c->o->truth)
		fprintf(f,
		        "<section id=\"truth\"><h2>Against the simulator's "
		        "truth</h2>\n<p class=\"note\">The data come from "
		        "<code>ogm-sim</code>, which knows the exact "
		        "components "
		        "(<code>ogm-sim truth</code>, <a "
		        "href=\"files/truth_summary.json\">truth_summary.json"
		        "</a>). Each component of this separation (left), the "
		        "truth (middle, same scale) and ours − truth (right, "
		        "red: ours higher); the specular ones at the panel "
		        "direction. Scores over every pixel, direction and "
		        "channel below.</p>\n<div class=\"controls\" "
		        "id=\"truth-controls\"></div>\n<div id=\"truth-rows\">"
		        "</div>\n<h3>Scores against truth</h3>\n<p "
		        "class=\"note\">Bias = mean of ours − truth, RMSE = "
		        "root "
		        "mean square of it (reflectance factor), rRMSE = RMSE "
		        "/ "
		        "RMS of the truth; over all pixels and directions, per "
		        "channel and pooled (“all”).</p>\n<div "
		        "id=\"truth-scores\"></div></section>\n");
	fprintf(f, "<section id=\"hemi\"><h2>All directions at a glance</h2>\n"
	           "<p class=\"note\">Mean over the selected region of each "
	           "component against the light direction: θ is the radius "
	           "(0° in the centre), φ the angle (0° to the right, "
	           "counter-clockwise). The diffuse components do not depend "
	           "on the direction and are given as numbers. Click a map to "
	           "relight at that direction.</p>\n"
	           "<div class=\"controls\" id=\"hemi-controls\"></div>\n"
	           "<div class=\"panels\" id=\"hemi-maps\"></div></section>\n");
	fprintf(f, "<section id=\"relight\"><h2>Relighting viewer</h2>\n"
	           "<p class=\"note\">The measured reflectance at a light "
	           "direction, each component there, the sum of the ticked "
	           "components and the residual measured − sum.</p>\n"
	           "<div class=\"controls\" id=\"relight-controls\"></div>\n"
	           "<div class=\"panels\" id=\"relight-panels\"></div>"
	           "</section>\n");
	fprintf(f, "<section id=\"figures\"><h2>The paper's figures</h2>\n"
	           "<div class=\"figs\">\n");
	static const char *const figs[][2] = {
	        {"fig6", "Fig. 6: light- and body-colour specular against θi "
	                 "(mean over the analysis region)"},
	        {"fig7", "Fig. 7: the same per pixel of the region: median and "
	                 "10–90 % band (individual pixels on demand)"},
	        {"fig3_body", "Fig. 3: one pixel's body-colour values over all "
	                      "directions (log count), with µ and the "
	                      "threshold"},
	        {"fig3_light", "Fig. 3: the same, light-colour part"},
	};
	for (size_t i = 0; i < sizeof(figs) / sizeof(*figs); i++)
		fprintf(f,
		        "<figure><div class=\"chart\"><canvas "
		        "id=\"%s\"></canvas>"
		        "</div><figcaption>%s</figcaption></figure>\n",
		        figs[i][0], figs[i][1]);
	fprintf(f, "</div></section>\n");
}

static int table2(struct rctx *c)
{
	json_t *t2 = json_object_get(c->analysis, "table2");

	fprintf(c->html,
	        "<section><h2>Table 2: shares of the reflectance</h2>\n");
	fprintf(c->html,
	        "<p>At θi = %g°, φi = %g°, region %g×%g at (%g, %g): share of "
	        "each component in the total reflectance (sums of channel "
	        "sums); the residual is what no component explains.</p>\n"
	        "<table><tr><th></th><th>light-colour specular</th>"
	        "<th>body-colour specular</th><th>light-colour diffuse</th>"
	        "<th>body-colour diffuse</th><th>residual</th></tr>\n",
	        num(t2, "theta_deg"), num(t2, "phi_deg"), num(t2, "region.w"),
	        num(t2, "region.h"), num(t2, "region.x"), num(t2, "region.y"));
	for (int k = 0; k < 2; k++) {
		json_t *r = json_object_get(t2, k ? "truth" : "ours");
		if (!r)
			continue;
		fprintf(c->html, "<tr><th>%s</th>",
		        k ? "ground truth" : "ours");
		pct(c->html, num(r, "light_specular"));
		pct(c->html, num(r, "body_specular"));
		pct(c->html, num(r, "light_diffuse"));
		pct(c->html, num(r, "body_diffuse"));
		pct(c->html, num(r, "residual"));
		fprintf(c->html, "</tr>\n");
	}
	fprintf(c->html, "</table></section>\n");
	return OGM_OK;
}
static void stats_row(FILE *f, const char *name, json_t *s)
{
	if (!s)
		return;
	fprintf(f, "<tr><th>");
	ogm_text_put_html(f, name);
	fprintf(f, "</th>");
	val(f, num(s, "mean"));
	val(f, num(s, "mean_reference"));
	val(f, num(s, "bias"));
	val(f, num(s, "rmse"));
	val(f, num(s, "correlation"));
	fprintf(f, "</tr>\n");
}

/* Standard deviation over the evaluation's directions of one per-direction
 * mean (key of its per_direction rows). */
static double spread(json_t *e, const char *key)
{
	json_t *rows = json_object_get(e, "per_direction"), *r;
	double s = 0, s2 = 0;
	size_t i, n = 0;

	json_array_foreach(rows, i, r)
	{
		double v = num(r, key);
		if (isfinite(v)) {
			s += v;
			s2 += v * v;
			n++;
		}
	}
	return n > 1 ? sqrt(fmax(0, (s2 - s * s / n) / (n - 1))) : NAN;
}

/* A Table 3 cell: value ± spread over directions, 4 decimals. */
static void t3cell(FILE *f, double v, double sd)
{
	if (!isfinite(v)) {
		fprintf(f, "<td>–</td>");
		return;
	}
	fprintf(f, "<td>");
	dec4(f, v);
	/* a spread below the last digit shown is said as such, not as
	 * "± 0.0000" */
	if (isfinite(sd) && sd < 0.00005)
		fprintf(f, " <small>± &lt; 0.0001</small>");
	else if (isfinite(sd))
		fprintf(f, " <small>± %.4f</small>", sd);
	fprintf(f, "</td>");
}

static void table3(struct rctx *c)
{
	json_t *e = c->evaluation, *t3 = json_object_get(e, "table3");
	json_t *tr = json_object_get(e, "truth");
	FILE *f = c->html;

	fprintf(f, "<section id=\"table3\"><h2>Table 3: against the "
	           "polarization method</h2>\n");
	if (!e) {
		fprintf(f, "<p>No evaluation was given (<code>ogm evaluate"
		           "</code>, e.g. after <code>ogm demo "
		           "--polarized</code>).</p></section>\n");
		return;
	}
	fprintf(f,
	        "<p>Mean reflectance factor (white standard = 1) over all "
	        "pixels and directions, (R+G+B)/3; ± is the standard "
	        "deviation of the per-direction means over the %zu "
	        "directions. Polarized specular: ",
	        json_array_size(json_object_get(e, "per_direction")));
	ogm_text_put_html(
	        f, json_string_value(json_object_get(
	                   json_object_get(e, "input"), "specular_pol")));
	fprintf(f, ". The paper's values (its Table 3, other samples and "
	           "rig) are for comparison of magnitude only.</p>\n"
	           "<table><tr><th>method</th><th>diffuse</th>"
	           "<th>specular</th></tr>\n<tr><th>ours</th>");
	t3cell(f, num(t3, "ours.diffuse"), spread(e, "diffuse_ours"));
	t3cell(f, num(t3, "ours.specular"), spread(e, "specular_ours"));
	fprintf(f, "</tr>\n<tr><th>polarized</th>");
	t3cell(f, num(t3, "polarized.diffuse"), spread(e, "diffuse_pol"));
	t3cell(f, num(t3, "polarized.specular"), spread(e, "specular_pol"));
	fprintf(f, "</tr>\n");
	if (tr) {
		fprintf(f, "<tr><th>ground truth (simulator)</th>");
		t3cell(f, num(tr, "table3.diffuse"), NAN);
		t3cell(f, num(tr, "table3.specular"), NAN);
		fprintf(f, "</tr>\n");
	}
	/* the seed paper's Table 3 (silk-like and cotton fabrics) */
	fprintf(f, "<tr class=\"paper\"><th>paper, silk-like: ours / "
	           "polarized</th><td>0.0748 / 0.0640</td>"
	           "<td>0.3650 / 0.3747</td></tr>\n"
	           "<tr class=\"paper\"><th>paper, cotton: ours / polarized"
	           "</th><td>0.1147 / 0.1206</td><td>0.0459 / 0.0359</td>"
	           "</tr>\n</table>\n");
	fprintf(f, "<h3>Per-sample comparison</h3>\n<p>Over every pixel and "
	           "direction (reflectance factor; correlation without "
	           "unit; – where it is undefined: a reference that is the "
	           "same everywhere).</p>\n<table><tr>"
	           "<th>quantity</th><th>mean</th><th>reference mean</th>"
	           "<th>bias</th><th>RMSE</th><th>correlation</th></tr>\n");
	stats_row(f, "diffuse: ours vs polarized",
	          json_object_get(e, "diffuse"));
	stats_row(f, "specular: ours vs polarized",
	          json_object_get(e, "specular"));
	if (tr) {
		static const char *const comps[][2] = {
		        {"body_diffuse", "body-colour diffuse"},
		        {"light_diffuse", "light-colour diffuse"},
		        {"body_specular", "body-colour specular"},
		        {"light_specular", "light-colour specular"},
		        {"diffuse", "diffuse"},
		        {"specular", "specular"}};
		json_t *to = json_object_get(tr, "ours"),
		       *tp = json_object_get(tr, "polarized");
		char name[96];
		for (size_t i = 0; i < sizeof(comps) / sizeof(*comps); i++) {
			snprintf(name, sizeof(name), "%s: ours vs truth",
			         comps[i][1]);
			stats_row(f, name, json_object_get(to, comps[i][0]));
		}
		stats_row(f, "diffuse: polarized vs truth",
		          json_object_get(tp, "diffuse"));
		stats_row(f, "specular: polarized vs truth",
		          json_object_get(tp, "specular"));
	}
	fprintf(f, "</table></section>\n");
}

static void metadata(struct rctx *c)
{
	FILE *f = c->html;
	json_t *s = c->summary, *in = json_object_get(s, "input"),
	       *par = json_object_get(s, "parameters"),
	       *m = json_object_get(s, "mean");
	const char *key;
	json_t *v;

	fprintf(f, "<h2>Run</h2>\n<table>\n");
	fprintf(f, "<tr><th>report</th><td>ogm %s (build %s)</td></tr>\n",
	        OGM_VERSION, OGM_VERSION_BUILD);
	fprintf(f, "<tr><th>separation</th><td>");
	ogm_text_put_html(f,
	                  json_string_value(json_object_get(
	                          json_object_get(s, "software"), "version")));
	fprintf(f, " (build ");
	ogm_text_put_html(f, json_string_value(json_object_get(
	                             json_object_get(s, "software"), "build")));
	fprintf(f, ")</td></tr>\n<tr><th>input</th><td>");
	ogm_text_put_html(f, json_string_value(json_object_get(in, "path")));
	fprintf(f, " — %g directions, %g × %g pixels</td></tr>\n",
	        num(in, "directions"), num(in, "width"), num(in, "height"));
	json_object_foreach(par, key, v)
	{
		fprintf(f, "<tr><th>");
		ogm_text_put_html(f, key);
		fprintf(f, "</th><td>");
		if (json_is_string(v))
			ogm_text_put_html(f, json_string_value(v));
		else if (json_is_number(v))
			fprintf(f, "%g", json_number_value(v));
		fprintf(f, "</td></tr>\n");
	}
	fprintf(f,
	        "<tr><th>mean body diffuse (R, G, B)</th><td>%.5g, %.5g, "
	        "%.5g</td></tr>\n",
	        json_real_value(
	                json_array_get(json_object_get(m, "body_diffuse"), 0)),
	        json_real_value(
	                json_array_get(json_object_get(m, "body_diffuse"), 1)),
	        json_real_value(
	                json_array_get(json_object_get(m, "body_diffuse"), 2)));
	fprintf(f, "<tr><th>mean light diffuse</th><td>%.5g</td></tr>\n",
	        num(m, "light_diffuse"));
	fprintf(f, "<tr><th>mean light specular</th><td>%.5g</td></tr>\n",
	        num(m, "light_specular"));
	fprintf(f, "<tr><th>separation time</th><td>%.2f s</td></tr>\n",
	        num(s, "timing_s.total"));
	fprintf(f, "</table>\n");
}

/* The Chart.js build Debian's libjs-chart.js installs, copied into the
 * report with its licence (the page loads nothing from elsewhere). */
#define CHARTJS_DIR "/usr/share/javascript/chart.js"
#define CHARTJS_COPYRIGHT "/usr/share/doc/libjs-chart.js/copyright"

static int write_blob(struct rctx *c, const char *rel, const unsigned char *p,
                      size_t n)
{
	char path[PATH_MAX + 64];
	FILE *f;

	snprintf(path, sizeof(path), "%s/%s", c->tmp, rel);
	f = fopen(path, "wb");
	if (!f)
		return rfail(c, OGM_ERR_IO, "%s: %s", path, strerror(errno));
	if (fwrite(p, 1, n, f) != n) {
		fclose(f);
		return rfail(c, OGM_ERR_IO, "%s: %s", path, strerror(errno));
	}
	if (fclose(f))
		return rfail(c, OGM_ERR_IO, "%s: %s", path, strerror(errno));
	return OGM_OK;
}

static int assets(struct rctx *c)
{
	char to[PATH_MAX + 64];
	int err;

	if (access(CHARTJS_DIR "/chart.min.js", R_OK))
		return rfail(c, OGM_ERR_NOT_FOUND,
		             "%s/chart.min.js: %s (the report's plots need "
		             "Chart.js: apt-get install libjs-chart.js)",
		             CHARTJS_DIR, strerror(errno));
	snprintf(to, sizeof(to), "%s/lib/chart.min.js", c->tmp);
	if ((err = copy_file(c, CHARTJS_DIR "/chart.min.js", to)))
		return err;
	snprintf(to, sizeof(to), "%s/lib/chart.js-copyright.txt", c->tmp);
	if ((err = copy_file(c, CHARTJS_COPYRIGHT, to)))
		return err;
	if ((err = write_blob(c, "report.js", report_assets_report_js,
	                      report_assets_report_js_len)))
		return err;
	return write_blob(c, "report.css", report_assets_report_css,
	                  report_assets_report_css_len);
}

/* fig7.csv as text (the page parses it), or NULL. */
static json_t *read_text(const char *path)
{
	FILE *f = fopen(path, "rb");
	json_t *j = NULL;
	long n;
	char *buf;

	if (!f)
		return NULL;
	if (fseek(f, 0, SEEK_END) == 0 && (n = ftell(f)) >= 0 &&
	    fseek(f, 0, SEEK_SET) == 0 && (buf = malloc((size_t)n + 1))) {
		if (fread(buf, 1, (size_t)n, f) == (size_t)n)
			j = json_stringn(buf,
			                 (size_t)n); /* NULL if not UTF-8 */
		free(buf);
	}
	fclose(f);
	return j;
}

/* data/meta.js: everything the script draws that is not an image. */
static int write_meta(struct rctx *c)
{
	char p[PATH_MAX + 64];
	json_t *fig7;

	path_join(p, sizeof(p), c->o->analysis, "fig7.csv", NULL);
	fig7 = read_text(p);
	json_object_set(c->meta, "analysis", c->analysis);
	json_object_set_new(c->meta, "fig7_csv", fig7 ? fig7 : json_null());
	json_object_set(c->meta, "evaluation",
	                c->evaluation ? c->evaluation : json_null());
	json_object_set(c->meta, "summary_mean",
	                json_object_get(c->summary, "mean"));
	snprintf(p, sizeof(p), "%s/data/meta.js", c->tmp);
	return report_data_json(p, "meta", c->meta, c->msg, c->len);
}

/* The Content-Security-Policy: scripts and styles only from the report's
 * own files ('self'; no inline script, no handlers), nothing fetched from
 * elsewhere, no forms, no plugins. Any markup a name could smuggle past
 * the escaping still could not run. */
static void write_head(FILE *f)
{
	fprintf(f, "<!DOCTYPE html>\n<html lang=\"en\"><head><meta "
	           "charset=\"utf-8\">\n"
	           "<meta http-equiv=\"Content-Security-Policy\" content=\""
	           "default-src 'none'; script-src 'self'; style-src 'self'; "
	           "img-src 'self' data: blob:; base-uri 'none'; "
	           "form-action 'none'\">\n"
	           "<meta name=\"viewport\" content=\"width=device-width\">\n"
	           "<title>OGM reflectance separation report</title>\n"
	           "<link rel=\"stylesheet\" href=\"report.css\">\n"
	           "</head><body>\n");
}

static const char *const static_data[] = {"meta",
                                          "full_body_diffuse",
                                          "full_light_diffuse",
                                          "full_body_specular",
                                          "full_light_specular",
                                          "relight_diffuse",
                                          "hemi",
                                          "hemi_diffuse",
                                          NULL};

static int write_page(struct rctx *c)
{
	char p[PATH_MAX + 32];
	int err;

	path_join(p, sizeof(p), c->tmp, "index.html", NULL);
	c->html = fopen(p, "w");
	if (!c->html)
		return rfail(c, OGM_ERR_IO, "%s: %s", p, strerror(errno));
	write_head(c->html);
	fprintf(c->html, "<header id=\"top\"><h1>Reflectance separation: ");
	ogm_text_put_html(c->html, str_at(c->manifest, "sample")
	                                   ? str_at(c->manifest, "sample")
	                                   : "report");
	fprintf(c->html, "</h1>\n<p>Four components of the generalized "
	                 "dichromatic model (light/body colour × "
	                 "diffuse/specular) as white-normalized reflectance "
	                 "factors (white standard = 1).</p>\n");
	header(c);
	fprintf(c->html, "<p id=\"report-status\" class=\"status\">Drawing "
	                 "the figures (they need JavaScript) …</p>\n");
	if ((err = data_links(c))) {
		fclose(c->html);
		return err;
	}
	fprintf(c->html, "</header>\n");
	sections(c);
	table2(c);
	table3(c);
	if (json_array_size(json_object_get(c->meta, "maps")))
		fprintf(c->html,
		        "<section id=\"maps\"><h2>Polarization and truth: "
		        "error "
		        "maps</h2>\n<p class=\"note\">From <code>ogm evaluate"
		        "</code>: per pixel, (R+G+B)/3 of the mean over the "
		        "directions of ours − reference (polarized, or the "
		        "simulator's truth), and the RMSE over the directions. "
		        "Red: ours higher.</p>\n<div class=\"controls\" "
		        "id=\"map-controls\"></div><div class=\"panels\" "
		        "id=\"map-panels\"></div></section>\n");
	metadata(c);
	fprintf(c->html, "<script src=\"lib/chart.min.js\"></script>\n");
	fprintf(c->html, "<script src=\"report.js\"></script>\n");
	for (int i = 0; static_data[i]; i++)
		fprintf(c->html, "<script src=\"data/%s.js\"></script>\n",
		        static_data[i]);
	if (c->o->input)
		fprintf(c->html,
		        "<script src=\"data/full_input.js\"></script>\n");
	static const char *const comps[] = {"body_diffuse", "light_diffuse",
	                                    "body_specular", "light_specular"};
	for (int i = 0; c->o->truth && i < 4; i++)
		fprintf(c->html,
		        "<script src=\"data/full_truth_%s.js\"></script>\n",
		        comps[i]);
	json_t *maps = json_object_get(c->meta, "maps"), *m;
	size_t i;
	json_array_foreach(maps, i, m)
	{
		fprintf(c->html,
		        "<script src=\"data/full_map_%s.js\"></script>\n",
		        json_string_value(json_object_get(m, "name")));
	}
	fprintf(c->html, "</body></html>\n");
	if (fclose(c->html))
		return rfail(c, OGM_ERR_IO, "%s: %s", p, strerror(errno));
	return OGM_OK;
}
/* The error maps `ogm evaluate` wrote (those present), for the page's
 * polarization and truth panels. */
static int eval_maps(struct rctx *c, const char *data)
{
	static const char *const names[] = {
	        "diffuse_error", "specular_error", "specular_rmse",
	        "truth_diffuse_error_ours", "truth_diffuse_error_pol"};
	json_t *maps = json_array();
	char p[PATH_MAX + 64];
	int err = OGM_OK;

	json_object_set_new(c->meta, "maps", maps);
	for (size_t i = 0;
	     c->o->evaluation && !err && i < sizeof(names) / sizeof(*names);
	     i++) {
		snprintf(p, sizeof(p), "%s/maps/%s.exr", c->o->evaluation,
		         names[i]);
		if (access(p, F_OK) == 0)
			err = report_images_map(p, data, names[i], maps, c->msg,
			                        c->len);
	}
	return err;
}

/* The manifest of a capture dataset given as --input (NULL otherwise). */
static json_t *load_manifest(const char *input)
{
	char p[PATH_MAX];

	if (!input)
		return NULL;
	path_join(p, sizeof(p), input, "manifest.json", NULL);
	return json_load_file(p, 0, NULL);
}

/* The report's stages for the progress line: the images, the evaluation
 * maps, the rest (assets, data, page). */
#define REPORT_STAGES 3

static int stage_done(const struct rctx *c, unsigned k)
{
	if (c->o->progress)
		c->o->progress(c->o->progress_ctx, k, REPORT_STAGES);
	return OGM_OK;
}

static int write_all(struct rctx *c)
{
	struct report_images_in in = {
	        .separated = c->o->separated,
	        .summary = c->summary,
	        .input = c->o->input,
	        .pass = c->o->pass,
	        .no_verify = c->o->no_verify,
	        .truth = c->o->truth,
	        .panel = c->panel,
	        .relight_max = c->o->relight_max,
	        .relight_budget_mb = c->o->relight_budget_mb > 0
	                                     ? c->o->relight_budget_mb
	                                     : REPORT_RELIGHT_BUDGET_MB,
	};
	char data[PATH_MAX + 8];
	int err;

	c->manifest = load_manifest(c->o->input);
	c->meta = json_object();
	snprintf(data, sizeof(data), "%s/data", c->tmp);
	if ((err = report_images_write(&in, data, c->meta, c->msg, c->len)) ||
	    (err = stage_done(c, 1)) || (err = eval_maps(c, data)) ||
	    (err = stage_done(c, 2)) || (err = assets(c)) ||
	    (err = write_meta(c)) || (err = write_page(c)))
		return err;
	return stage_done(c, REPORT_STAGES);
}

int report_run(const struct report_opts *o, const char *out, char *msg,
               size_t len)
{
	static const char *const subdirs[] = {"lib", "data", "data/relight",
	                                      "files", NULL};
	char dummy[8];
	struct rctx c = {.o = o,
	                 .msg = msg ? msg : dummy,
	                 .len = msg ? len : sizeof(dummy)};
	struct ogm_outdir od;
	int err = OGM_OK;

	c.msg[0] = 0;
	if (!o->separated || !o->analysis)
		return rfail(&c, OGM_ERR_INVAL,
		             "need --separated and --analysis");
	const char *const inputs[] = {o->separated, o->analysis, o->evaluation,
	                              o->input, o->truth};
	if ((err = ogm_outdir_check(&od, "report", out, inputs, 5, o->overwrite,
	                            c.msg, c.len)))
		return err;
	if (!(c.summary = load_json(&c, o->separated, "summary.json", &err)) ||
	    !(c.analysis = load_json(&c, o->analysis, "analysis.json", &err)) ||
	    (o->evaluation &&
	     !(c.evaluation =
	               load_json(&c, o->evaluation, "evaluation.json", &err))))
		goto out;
	if (o->have_direction) {
		c.theta = o->theta_deg;
		c.phi = o->phi_deg;
	} else {
		json_t *t2 = json_object_get(c.analysis, "table2");
		c.theta = num(t2, "theta_deg");
		c.phi = num(t2, "phi_deg");
		if (!isfinite(c.theta) || !isfinite(c.phi)) {
			err = rfail(&c, OGM_ERR_FORMAT,
			            "%s/analysis.json: no Table 2 direction",
			            o->analysis);
			goto out;
		}
	}
	/* the file of that direction, as named in summary.json */
	{
		json_t *dirs = json_object_get(c.summary, "directions"), *d;
		size_t i;
		json_array_foreach(dirs, i, d)
		{
			if (fabs(num(d, "theta_deg") - c.theta) < 1e-6 &&
			    fabs(num(d, "phi_deg") - c.phi) < 1e-6 &&
			    json_string_value(json_object_get(d, "file"))) {
				snprintf(c.base, sizeof(c.base), "%s",
				         json_string_value(
				                 json_object_get(d, "file")));
				c.panel = (int)i;
				break;
			}
		}
		if (!c.base[0]) {
			err = rfail(
			        &c, OGM_ERR_NOT_FOUND,
			        "direction (%g, %g) is not in %s/summary.json",
			        c.theta, c.phi, o->separated);
			goto out;
		}
	}
	if ((err = ogm_outdir_create(&od, subdirs, c.msg, c.len)))
		goto out;
	c.tmp = od.tmp;
	if ((err = write_all(&c)) ||
	    (err = ogm_outdir_commit(&od, c.msg, c.len)))
		goto out;
	log_info("report: wrote %s/index.html", out);
out:
	ogm_outdir_abort(&od);
	json_decref(c.summary);
	json_decref(c.analysis);
	json_decref(c.evaluation);
	json_decref(c.manifest);
	json_decref(c.meta);
	return err;
}
