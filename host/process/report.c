/* report.c - the HTML report (see report.h) */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <jansson.h>
#include <openssl/evp.h> // EVP_EncodeBlock
#include <openssl/sha.h> // SHA256: the script's hash for the CSP

#include "files/dataset.h"  // dataset_*
#include "common/errmsg.h"  // ogm_errmsg_set
#include "common/digest.h"  // ogm_digest_*
#include "common/exr.h"     // ogm_exr_*
#include "files/manifest.h" // manifest_check_new
#include "common/text.h"    // ogm_text_put_html
#include "util/log.h"       // log_info
#include "ogm_err.h"
#include "common/outdir.h" // ogm_outdir_*
#include "util/path.h"     // path_join
#include "process/plot.h"  // plot_image, plot_quantile
#include "process/report.h"
#include "common/version.h" // OGM_VERSION

struct rctx {
	const struct report_opts *o;
	FILE *html;
	char *msg;
	size_t len;
	const char *tmp;
	json_t *summary, *analysis, *evaluation;
	double theta, phi;
	char base[64]; /* the direction's file name */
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

/* Reads EXR whole; a file inside a capture dataset (the --input panel) is
 * checked against the dataset's manifest as it is read. */
static int read_checked(struct rctx *c, const char *exr, struct ogm_exr **img)
{
	struct ogm_digest *check = NULL;
	int err = c->o->no_verify
	                  ? OGM_OK
	                  : manifest_check_new(exr, &check, c->msg, c->len);

	if (!err)
		err = ogm_exr_read_checked(exr, 0, -1, check, img, c->msg,
		                           c->len);
	if (!err && check &&
	    (err = ogm_digest_finish(check, exr, c->msg, c->len))) {
		ogm_exr_free(*img);
		*img = NULL;
	}
	ogm_digest_free(check);
	return err;
}

/* One Fig. 5 panel: an EXR (RGB or Y) tone-mapped to img/NAME.png. */
static int panel(struct rctx *c, const char *exr, const char *name,
                 const char *caption)
{
	struct ogm_exr *img = NULL;
	char png[PATH_MAX + 64], rel[96];
	const float *pl[3];
	int err, grey, w, h;
	double scale;

	if ((err = read_checked(c, exr, &img)))
		return err;
	grey = ogm_exr_plane(img, "R") == NULL;
	for (int k = 0; k < 3; k++)
		pl[k] = ogm_exr_plane(img, grey     ? "Y"
		                           : k == 0 ? "R"
		                           : k == 1 ? "G"
		                                    : "B");
	if (!pl[0] || !pl[1] || !pl[2]) {
		ogm_exr_free(img);
		return rfail(c, OGM_ERR_FORMAT, "%s: neither RGB nor Y", exr);
	}
	w = ogm_exr_width(img);
	h = ogm_exr_height(img);
	scale = plot_quantile(pl, grey ? 1 : 3, (long)w * h, 0.995);
	if (!(scale > 0))
		scale = 1;
	snprintf(rel, sizeof(rel), "img/%s.png", name);
	path_join(png, sizeof(png), c->tmp, rel, NULL);
	err = plot_image(png, pl[0], pl[1], pl[2], w, h, scale);
	ogm_exr_free(img);
	if (err)
		return rfail(c, err, "%s: cannot write: %s", png,
		             strerror(errno));
	fprintf(c->html,
	        "<figure><img src=\"%s\" alt=\"%s\" width=\"%d\" "
	        "height=\"%d\"><figcaption>",
	        rel, name, w < 256 ? 256 : w, w < 256 ? 256 * h / w : h);
	ogm_text_put_html(c->html, caption);
	fprintf(c->html,
	        "<br><small>white = %.4g (99.5th percentile)</small>"
	        "</figcaption></figure>\n",
	        scale);
	return OGM_OK;
}

static int panels(struct rctx *c)
{
	char p[PATH_MAX], cap[160];
	int err;

	fprintf(c->html,
	        "<h2>Components (Fig. 5)</h2>\n<p>Light direction θi = %g°, "
	        "φi = %g° (<code>",
	        c->theta, c->phi);
	ogm_text_put_html(c->html,
	                  c->base); /* a file name of the input: any text */
	fprintf(c->html, "</code>); diffuse components do not depend on "
	                 "it.</p>\n<div class=\"panels\">\n");
	if (c->o->input) {
		struct dataset *ds = NULL;
		int d;
		if ((err = dataset_open(c->o->input, c->o->pass, &ds, c->msg,
		                        c->len)))
			return err;
		d = dataset_find(ds, c->theta, c->phi);
		if (d < 0) {
			dataset_free(ds);
			return rfail(c, OGM_ERR_NOT_FOUND,
			             "direction (%g, %g) not in %s", c->theta,
			             c->phi, c->o->input);
		}
		err = panel(c, dataset_at(ds, d)->path, "input",
		            "input reflectance");
		dataset_free(ds);
		if (err)
			return err;
	}
	path_join(p, sizeof(p), c->o->separated, "body_diffuse.exr", NULL);
	if ((err = panel(c, p, "body_diffuse", "body-colour diffuse")))
		return err;
	path_join(p, sizeof(p), c->o->separated, "light_diffuse.exr", NULL);
	if ((err = panel(c, p, "light_diffuse", "light-colour diffuse")))
		return err;
	path_join(p, sizeof(p), c->o->separated, "body_specular", c->base);
	snprintf(cap, sizeof(cap), "body-colour specular");
	if ((err = panel(c, p, "body_specular", cap)))
		return err;
	path_join(p, sizeof(p), c->o->separated, "light_specular", c->base);
	if ((err = panel(c, p, "light_specular", "light-colour specular")))
		return err;
	path_join(p, sizeof(p), c->o->separated, "body_color.exr", NULL);
	if (access(p, F_OK) == 0 &&
	    (err = panel(c, p, "body_color",
	                 "estimated body colour (dichromatic split)")))
		return err;
	fprintf(c->html, "</div>\n");
	return OGM_OK;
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

static void val(FILE *f, double v)
{
	if (isfinite(v))
		fprintf(f, "<td>%.6g</td>", v);
	else
		fprintf(f, "<td>–</td>");
}

static int figures(struct rctx *c)
{
	static const char *const figs[][2] = {
	        {"fig6.png", "Fig. 6: light- and body-colour specular over θi "
	                     "(region mean)"},
	        {"fig7.png", "Fig. 7: the same per pixel of the region"},
	        {"fig3_body.png", "Fig. 3: one pixel's values, body-colour "
	                          "part, with µ and the threshold"},
	        {"fig3_light.png", "Fig. 3: the same, light-colour part"},
	};
	json_t *t2 = json_object_get(c->analysis, "table2");
	char from[PATH_MAX], to[PATH_MAX + 64];
	int err;

	fprintf(c->html, "<h2>Table 2: specular shares</h2>\n");
	fprintf(c->html,
	        "<p>At θi = %g°, φi = %g°, region %g×%g at (%g, %g): share of "
	        "each component in the total reflectance (sums of channel "
	        "sums).</p>\n<table><tr><th></th><th>light-colour "
	        "specular</th><th>body-colour specular</th><th>light-colour "
	        "diffuse</th><th>body-colour diffuse</th></tr>\n",
	        num(t2, "theta_deg"), num(t2, "phi_deg"), num(t2, "region.w"),
	        num(t2, "region.h"), num(t2, "region.x"), num(t2, "region.y"));
	for (int k = 0; k < 2; k++) {
		const char *who = k ? "truth" : "ours";
		json_t *r = json_object_get(t2, who);
		if (!r)
			continue;
		fprintf(c->html, "<tr><th>%s</th>",
		        k ? "ground truth" : "ours");
		pct(c->html, num(r, "light_specular"));
		pct(c->html, num(r, "body_specular"));
		pct(c->html, num(r, "light_diffuse"));
		pct(c->html, num(r, "body_diffuse"));
		fprintf(c->html, "</tr>\n");
	}
	fprintf(c->html, "</table>\n<h2>Figures</h2>\n<div class=\"figs\">\n");
	for (size_t i = 0; i < sizeof(figs) / sizeof(*figs); i++) {
		snprintf(to, sizeof(to), "%s/img/%s", c->tmp, figs[i][0]);
		path_join(from, sizeof(from), c->o->analysis, figs[i][0], NULL);
		if ((err = copy_file(c, from, to)))
			return err;
		fprintf(c->html,
		        "<figure><img src=\"img/%s\" alt=\"%s\" "
		        "width=\"800\" height=\"500\"><figcaption>%s"
		        "</figcaption></figure>\n",
		        figs[i][0], figs[i][0], figs[i][1]);
	}
	fprintf(c->html, "</div>\n<p>Data: <code>fig3.csv</code>, "
	                 "<code>fig6.csv</code>, <code>fig7.csv</code>, "
	                 "<code>table2.csv</code>, <code>analysis.json</code> "
	                 "in the analysis directory.</p>\n");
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

static void table3(struct rctx *c)
{
	json_t *e = c->evaluation, *t3 = json_object_get(e, "table3");
	json_t *tr = json_object_get(e, "truth");
	FILE *f = c->html;

	fprintf(f, "<h2>Table 3: against the polarization method</h2>\n");
	if (!e) {
		fprintf(f, "<p>No evaluation was given (<code>ogm evaluate"
		           "</code>).</p>\n");
		return;
	}
	fprintf(f, "<p>Mean reflectance over all pixels and directions, "
	           "(R+G+B)/3. Polarized specular: ");
	ogm_text_put_html(
	        f, json_string_value(json_object_get(
	                   json_object_get(e, "input"), "specular_pol")));
	fprintf(f, ".</p>\n<table><tr><th>method</th><th>diffuse</th>"
	           "<th>specular</th></tr>\n<tr><th>ours</th>");
	val(f, num(t3, "ours.diffuse"));
	val(f, num(t3, "ours.specular"));
	fprintf(f, "</tr>\n<tr><th>polarized</th>");
	val(f, num(t3, "polarized.diffuse"));
	val(f, num(t3, "polarized.specular"));
	fprintf(f, "</tr>\n");
	if (tr) {
		fprintf(f, "<tr><th>ground truth</th>");
		val(f, num(tr, "table3.diffuse"));
		val(f, num(tr, "table3.specular"));
		fprintf(f, "</tr>\n");
	}
	fprintf(f, "</table>\n<h3>Per-sample comparison</h3>\n<table><tr>"
	           "<th>quantity</th><th>mean</th><th>reference mean</th>"
	           "<th>bias</th><th>RMSE</th><th>correlation</th></tr>\n");
	stats_row(f, "diffuse: ours vs polarized",
	          json_object_get(e, "diffuse"));
	stats_row(f, "specular: ours vs polarized",
	          json_object_get(e, "specular"));
	if (tr) {
		static const char *const comps[] = {
		        "body_diffuse",   "light_diffuse", "body_specular",
		        "light_specular", "diffuse",       "specular"};
		json_t *to = json_object_get(tr, "ours"),
		       *tp = json_object_get(tr, "polarized");
		char name[96];
		for (size_t i = 0; i < sizeof(comps) / sizeof(*comps); i++) {
			snprintf(name, sizeof(name), "%s: ours vs truth",
			         comps[i]);
			stats_row(f, name, json_object_get(to, comps[i]));
		}
		stats_row(f, "diffuse: polarized vs truth",
		          json_object_get(tp, "diffuse"));
		stats_row(f, "specular: polarized vs truth",
		          json_object_get(tp, "specular"));
	}
	fprintf(f, "</table>\n");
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

/* The page's one script: it lists the images with their loaded widths
 * (the browser test reads it). */
static const char page_script[] =
        "\nwindow.addEventListener('load', function () {\n"
        "  var out = [];\n"
        "  var imgs = document.getElementsByTagName('img');\n"
        "  for (var i = 0; i < imgs.length; i++)\n"
        "    out.push(imgs[i].getAttribute('src') + '=' + "
        "imgs[i].naturalWidth);\n"
        "  document.getElementById('imgcheck').textContent =\n"
        "    'images ' + imgs.length + ': ' + out.join(' ');\n"
        "});\n";

/* The Content-Security-Policy: no script but page_script (by its hash),
 * nothing fetched from elsewhere, no forms, no plugins. Any markup a name
 * could smuggle past the escaping still could not run. */
static void write_csp(FILE *f)
{
	unsigned char md[SHA256_DIGEST_LENGTH];
	unsigned char b64[4 * ((SHA256_DIGEST_LENGTH + 2) / 3) + 1];

	SHA256((const unsigned char *)page_script, strlen(page_script), md);
	EVP_EncodeBlock(b64, md, SHA256_DIGEST_LENGTH);
	fprintf(f,
	        "<meta http-equiv=\"Content-Security-Policy\" content=\""
	        "default-src 'none'; img-src 'self' file: data:; "
	        "style-src 'unsafe-inline'; script-src 'sha256-%s'; "
	        "base-uri 'none'; form-action 'none'\">\n",
	        b64);
}

static int write_page(struct rctx *c)
{
	char p[PATH_MAX + 32];
	int err;

	path_join(p, sizeof(p), c->tmp, "index.html", NULL);
	c->html = fopen(p, "w");
	if (!c->html)
		return rfail(c, OGM_ERR_IO, "%s: %s", p, strerror(errno));
	fprintf(c->html, "<!DOCTYPE html>\n<html lang=\"en\"><head><meta "
	                 "charset=\"utf-8\">\n");
	write_csp(c->html);
	fprintf(c->html,
	        "<title>OGM reflectance separation "
	        "report</title>\n<style>\nbody{font-family:sans-serif;"
	        "margin:2em;max-width:1700px}\n"
	        "table{border-collapse:collapse;margin:1em 0}\n"
	        "td,th{border:1px solid #bbb;padding:4px 10px;text-align:"
	        "right}\nth{background:#f2f2f2}\n"
	        ".panels,.figs{display:flex;flex-wrap:wrap;gap:1em}\n"
	        "figure{margin:0}\nfigcaption{font-size:90%%;max-width:"
	        "800px}\n</style></head><body>\n"
	        "<h1>OGM reflectance separation report</h1>\n"
	        "<p>Four components of the generalized dichromatic model "
	        "(light/body colour × diffuse/specular), "
	        "white-normalized reflectance factors.</p>\n");
	if ((err = panels(c)) || (err = figures(c))) {
		fclose(c->html);
		return err;
	}
	table3(c);
	metadata(c);
	fprintf(c->html,
	        "<pre id=\"imgcheck\">loading</pre>\n<script>%s</script>\n"
	        "</body></html>\n",
	        page_script);
	if (fclose(c->html))
		return rfail(c, OGM_ERR_IO, "%s: %s", p, strerror(errno));
	return OGM_OK;
}

int report_run(const struct report_opts *o, const char *out, char *msg,
               size_t len)
{
	static const char *const subdirs[] = {"img", NULL};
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
	                              o->input};
	if ((err = ogm_outdir_check(&od, "report", out, inputs, 4, o->overwrite,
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
	if ((err = write_page(&c)) ||
	    (err = ogm_outdir_commit(&od, c.msg, c.len)))
		goto out;
	log_info("report: wrote %s/index.html", out);
out:
	ogm_outdir_abort(&od);
	json_decref(c.summary);
	json_decref(c.analysis);
	json_decref(c.evaluation);
	plot_cleanup();
	return err;
}
