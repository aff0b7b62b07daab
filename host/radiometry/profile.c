/* profile.c - camera profile JSON (profile.h), with jansson */
#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "common/digest.h" // ogm_digest_file
#include "common/errmsg.h" // ogm_errmsg_set
#include "ogm_err.h"
#include "radiometry/fpnmap.h"
#include "radiometry/profile.h"

#define FORMAT "ogm-camera-profile"

void profile_from_result(const struct characterize_result *r, struct profile *p)
{
	memset(p, 0, sizeof(*p));
	p->gain = 1;
	p->temperature_c = NAN;
	p->width = r->width;
	p->height = r->height;
	p->bit_depth = r->bit_depth;
	p->channels = r->channels;
	memcpy(p->ch, r->ch, sizeof(p->ch));
}

void profile_stamp(struct profile *p)
{
	time_t now = time(NULL);
	struct tm tm;
	gmtime_r(&now, &tm);
	strftime(p->date, sizeof p->date, "%Y-%m-%dT%H:%M:%SZ", &tm);
}

void profile_from_response(const struct response *r, uint32_t width,
                           uint32_t height, struct profile *p)
{
	memset(p, 0, sizeof(*p));
	p->gain = 1;
	p->temperature_c = NAN;
	p->width = width;
	p->height = height;
	p->bit_depth = 8;
	p->channels = r->channels;
	p->has_response = 1;
	p->response = *r;
}

int profile_has_sensor(const struct profile *p)
{
	return p->ch[0].k_dn_per_e > 0;
}

void profile_sensor(const struct profile *p, struct camera_sensor *s)
{
	unsigned n = p->channels ? p->channels : 1;
	double k = 0, rn = 0, bl = 0, dc = 0, fw = 0, white = INFINITY;
	for (unsigned c = 0; c < n; c++) {
		const struct characterize_channel *h = &p->ch[c];
		k += h->k_dn_per_e / n;
		rn += h->read_noise_e * h->k_dn_per_e / n;
		bl += h->black_dn / n;
		dc += h->dark_current_e_s / n;
		fw += h->full_well_e / n;
		/* where single pixels clip: the full well's level */
		double top = h->black_dn + h->full_well_e * h->k_dn_per_e;
		if (top < white)
			white = top;
	}
	memset(s, 0, sizeof(*s));
	s->gain_e_per_dn = k > 0 ? 1 / k : 1;
	s->read_noise_dn = rn;
	s->black_level_dn = bl;
	s->white_level_dn = white;
	s->full_well_e = fw;
	s->dark_current_e_s = dc > 0 ? dc : 0;
	s->bit_depth = p->bit_depth;
	s->measured = 1;
}

static json_t *numbers(const double *v, size_t n)
{
	json_t *a = json_array();
	for (size_t i = 0; i < n; i++)
		json_array_append_new(a, json_real(v[i]));
	return a;
}

static json_t *channel_json(const struct characterize_channel *h)
{
	return json_pack(
	        "{s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f}",
	        "K_dn_per_e", h->k_dn_per_e, "read_noise_e", h->read_noise_e,
	        "dark_current_e_s", h->dark_current_e_s, "black_level_dn",
	        h->black_dn, "saturation_e", h->sat_e, "saturation_dn",
	        h->sat_dn, "full_well_e", h->full_well_e, "linearity_error_pct",
	        h->linearity_pct, "dsnu_e", h->dsnu_e, "prnu_pct", h->prnu_pct,
	        "snr_max", h->snr_max, "dynamic_range_db", h->dynamic_range_db);
}

static json_t *to_json(const struct profile *p)
{
	json_t *o = json_pack(
	        "{s:s,s:i,s:s,s:s,s:s,s:s,s:f,s:s,s:i,s:i,s:i,s:i}", "format",
	        FORMAT, "version", PROFILE_VERSION, "camera", p->camera, "name",
	        p->name, "mode", p->mode, "format_name", p->format, "gain",
	        p->gain, "date", p->date, "width", (int)p->width, "height",
	        (int)p->height, "bit_depth", (int)p->bit_depth, "channels",
	        (int)p->channels);
	if (!o)
		return NULL;
	json_object_set_new(o, "temperature_c",
	                    isfinite(p->temperature_c)
	                            ? json_real(p->temperature_c)
	                            : json_null());
	json_t *ch = json_array();
	/* an 8-bit camera's profile from `ogm calibrate` has no linear-model
	 * numbers: an empty list */
	for (unsigned c = 0; c < p->channels && c < 3 && profile_has_sensor(p);
	     c++)
		json_array_append_new(ch, channel_json(&p->ch[c]));
	json_object_set_new(o, "channel", ch);
	if (p->has_colour) {
		json_t *m = json_array();
		for (int i = 0; i < 3; i++)
			json_array_append_new(m, numbers(p->colour[i], 3));
		json_object_set_new(o, "colour_matrix", m);
		json_object_set_new(
		        o, "chart_delta_e2000",
		        json_pack("{s:o,s:o}", "before",
		                  numbers(p->de_before, PROFILE_PATCHES),
		                  "after",
		                  numbers(p->de_after, PROFILE_PATCHES)));
	}
	if (p->has_response) {
		json_t *r = json_array();
		for (unsigned c = 0; c < p->response.channels; c++)
			json_array_append_new(
			        r, numbers(p->response.g[c], RESPONSE_LEVELS));
		json_object_set_new(o, "response", r);
	}
	if (p->has_maps)
		json_object_set_new(o, "maps",
		                    json_pack("{s:{s:s,s:s},s:{s:s,s:s},s:i}",
		                              "dark", "file", p->dark_file,
		                              "sha256", p->dark_sha256, "prnu",
		                              "file", p->prnu_file, "sha256",
		                              p->prnu_sha256, "frames",
		                              (int)p->map_frames));
	return o;
}

int profile_save(const struct profile *p, const char *path, char *msg,
                 size_t len)
{
	char tmp[4096];
	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!p || !path ||
	    snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp)
		return OGM_ERR_INVAL;
	json_t *o = to_json(p);
	if (!o)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "profile: a text field is not UTF-8");
	int err =
	        json_dump_file(o, tmp, JSON_INDENT(2) | JSON_REAL_PRECISION(17))
	                ? OGM_ERR_IO
	                : OGM_OK;
	json_decref(o);
	if (err || rename(tmp, path)) {
		remove(tmp);
		return ogm_errmsg_set(msg, len, OGM_ERR_IO,
		                      "profile: writing %s: %s", path,
		                      strerror(errno));
	}
	return OGM_OK;
}

/* n numbers of array a into v; -1 when a is not that. */
static int get_numbers(const json_t *a, double *v, size_t n)
{
	if (!json_is_array(a) || json_array_size(a) != n)
		return -1;
	for (size_t i = 0; i < n; i++) {
		json_t *x = json_array_get(a, i);
		if (!json_is_number(x))
			return -1;
		v[i] = json_number_value(x);
	}
	return 0;
}

static int get_channel(const json_t *o, struct characterize_channel *h)
{
	static const char *const key[] = {"K_dn_per_e",
	                                  "read_noise_e",
	                                  "dark_current_e_s",
	                                  "black_level_dn",
	                                  "saturation_e",
	                                  "saturation_dn",
	                                  "linearity_error_pct",
	                                  "dsnu_e",
	                                  "prnu_pct",
	                                  "snr_max",
	                                  "dynamic_range_db",
	                                  "full_well_e"};
	double *dst[] = {&h->k_dn_per_e,
	                 &h->read_noise_e,
	                 &h->dark_current_e_s,
	                 &h->black_dn,
	                 &h->sat_e,
	                 &h->sat_dn,
	                 &h->linearity_pct,
	                 &h->dsnu_e,
	                 &h->prnu_pct,
	                 &h->snr_max,
	                 &h->dynamic_range_db,
	                 &h->full_well_e};
	for (size_t i = 0; i < sizeof(key) / sizeof(key[0]); i++) {
		json_t *x = json_object_get(o, key[i]);
		if (!json_is_number(x))
			return -1;
		*dst[i] = json_number_value(x);
	}
	return h->k_dn_per_e > 0 && h->sat_dn > h->black_dn ? 0 : -1;
}

static void get_text(const json_t *o, const char *key, char *buf, size_t cap)
{
	const char *s = json_string_value(json_object_get(o, key));
	snprintf(buf, cap, "%s", s ? s : "");
}

/* A map's file name (no folder: the profile's own) and 64-hex SHA-256. */
static int get_map(const json_t *o, char *file, size_t cap, char *sha)
{
	const char *f = json_string_value(json_object_get(o, "file"));
	const char *h = json_string_value(json_object_get(o, "sha256"));
	if (!f || !*f || strchr(f, '/') || !strcmp(f, "..") ||
	    strlen(f) >= cap || !h || strlen(h) != 64 ||
	    strspn(h, "0123456789abcdef") != 64)
		return -1;
	snprintf(file, cap, "%s", f);
	snprintf(sha, 65, "%s", h);
	return 0;
}

static int get_maps(const json_t *o, struct profile *p)
{
	json_t *m = json_object_get(o, "maps");
	json_t *n = json_object_get(m, "frames");
	if (!m)
		return 0;
	if (get_map(json_object_get(m, "dark"), p->dark_file,
	            sizeof p->dark_file, p->dark_sha256) ||
	    get_map(json_object_get(m, "prnu"), p->prnu_file,
	            sizeof p->prnu_file, p->prnu_sha256) ||
	    !json_is_integer(n) || json_integer_value(n) < 1)
		return -1;
	p->map_frames = (unsigned)json_integer_value(n);
	p->has_maps = 1;
	return 0;
}

/* The optional parts: colour matrix, chart differences, response, maps. */
static int get_optional(const json_t *o, struct profile *p)
{
	if (get_maps(o, p))
		return -1;
	json_t *m = json_object_get(o, "colour_matrix");
	if (m) {
		if (!json_is_array(m) || json_array_size(m) != 3)
			return -1;
		for (int i = 0; i < 3; i++)
			if (get_numbers(json_array_get(m, i), p->colour[i], 3))
				return -1;
		p->has_colour = 1;
		json_t *de = json_object_get(o, "chart_delta_e2000");
		if (de && (get_numbers(json_object_get(de, "before"),
		                       p->de_before, PROFILE_PATCHES) ||
		           get_numbers(json_object_get(de, "after"),
		                       p->de_after, PROFILE_PATCHES)))
			return -1;
	}
	json_t *r = json_object_get(o, "response");
	if (r) {
		size_t n = json_array_size(r);
		if (n != 1 && n != 3)
			return -1;
		p->response.channels = (unsigned)n;
		for (size_t c = 0; c < n; c++)
			if (get_numbers(json_array_get(r, c), p->response.g[c],
			                RESPONSE_LEVELS))
				return -1;
		p->has_response = 1;
	}
	return 0;
}

static int from_json(const json_t *o, struct profile *p)
{
	json_t *ch = json_object_get(o, "channel");
	json_int_t w, h, bits, n;
	double gain = 1;
	json_t *temp = json_object_get(o, "temperature_c");
	memset(p, 0, sizeof(*p));
	if (json_unpack((json_t *)o, "{s:I,s:I,s:I,s:I,s?F}", "width", &w,
	                "height", &h, "bit_depth", &bits, "channels", &n,
	                "gain", &gain) ||
	    (n != 1 && n != 3) || bits < 8 || bits > 16 || w < 0 || h < 0 ||
	    !json_is_array(ch) ||
	    (json_array_size(ch) != (size_t)n &&
	     !(json_array_size(ch) == 0 && json_object_get(o, "response"))))
		return -1;
	p->width = (uint32_t)w;
	p->height = (uint32_t)h;
	p->bit_depth = (unsigned)bits;
	p->channels = (unsigned)n;
	p->gain = gain;
	p->temperature_c = json_is_number(temp) ? json_number_value(temp) : NAN;
	get_text(o, "camera", p->camera, sizeof p->camera);
	get_text(o, "name", p->name, sizeof p->name);
	get_text(o, "mode", p->mode, sizeof p->mode);
	get_text(o, "format_name", p->format, sizeof p->format);
	get_text(o, "date", p->date, sizeof p->date);
	for (size_t c = 0; c < json_array_size(ch); c++)
		if (get_channel(json_array_get(ch, c), &p->ch[c]))
			return -1;
	return get_optional(o, p);
}

int profile_load(const char *path, struct profile *p, char *msg, size_t len)
{
	json_error_t je;
	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!path || !p)
		return OGM_ERR_INVAL;
	FILE *f = fopen(path, "rb");
	if (!f)
		return ogm_errmsg_set(msg, len,
		                      errno == ENOENT ? OGM_ERR_NOT_FOUND
		                                      : OGM_ERR_IO,
		                      "profile: %s: %s", path, strerror(errno));
	json_t *o = json_loadf(f, JSON_REJECT_DUPLICATES, &je);
	fclose(f);
	if (!o)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "profile: %s: line %d: %s", path, je.line,
		                      je.text);
	const char *fmt = json_string_value(json_object_get(o, "format"));
	json_t *ver = json_object_get(o, "version");
	int err = OGM_OK;
	if (!fmt || strcmp(fmt, FORMAT) || !json_is_integer(ver))
		err = ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                     "profile: %s is not an %s file", path,
		                     FORMAT);
	else if (json_integer_value(ver) < 1 ||
	         json_integer_value(ver) > PROFILE_VERSION)
		err = ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                     "profile: %s has version %lld, this ogm "
		                     "reads versions 1 to %d",
		                     path, (long long)json_integer_value(ver),
		                     PROFILE_VERSION);
	else if (json_integer_value(ver) == 1 && json_object_get(o, "maps"))
		err = ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                     "profile: %s: version 1 has no \"maps\"",
		                     path);
	else if (from_json(o, p))
		err = ogm_errmsg_set(
		        msg, len, OGM_ERR_FORMAT,
		        "profile: %s: a field is missing or out of "
		        "range (width, height, bit_depth 8..16, "
		        "channels 1 or 3, per channel K > 0, "
		        "saturation above black, colour_matrix 3x3, "
		        "response 256 per channel, maps: file names "
		        "without a folder, sha256 64 hex digits, frames "
		        "> 0)",
		        path);
	json_decref(o);
	return err;
}

/* DIR/name of the folder of profile_path into out. */
static int beside(const char *profile_path, const char *name, char *out,
                  size_t cap)
{
	const char *slash = strrchr(profile_path, '/');
	int n = slash ? snprintf(out, cap, "%.*s/%s",
	                         (int)(slash - profile_path), profile_path,
	                         name)
	              : snprintf(out, cap, "%s", name);
	return n < 0 || (size_t)n >= cap ? -1 : 0;
}

int profile_maps_save(struct profile *p, const char *profile_path,
                      const struct fpnmap *m, char *msg, size_t len)
{
	char dark[4096], prnu[4096];
	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!p || !profile_path || !m ||
	    beside(profile_path, "dark_map.exr", dark, sizeof dark) ||
	    beside(profile_path, "prnu_map.exr", prnu, sizeof prnu))
		return OGM_ERR_INVAL;
	int err = fpnmap_save(m, dark, prnu, msg, len);
	if (!err)
		err = ogm_digest_file(dark, p->dark_sha256, msg, len);
	if (!err)
		err = ogm_digest_file(prnu, p->prnu_sha256, msg, len);
	if (err)
		return err;
	snprintf(p->dark_file, sizeof p->dark_file, "dark_map.exr");
	snprintf(p->prnu_file, sizeof p->prnu_file, "prnu_map.exr");
	p->map_frames = m->frames;
	p->has_maps = 1;
	return OGM_OK;
}

int profile_maps_load(const struct profile *p, const char *profile_path,
                      struct fpnmap *m, char *msg, size_t len)
{
	char dark[4096], prnu[4096];
	ogm_errmsg_set(msg, len, OGM_OK, "%s", "");
	if (!p || !profile_path || !m)
		return OGM_ERR_INVAL;
	if (!p->has_maps)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOT_FOUND,
		                      "profile: %s has no per-pixel maps "
		                      "(ogm characterize writes them)",
		                      profile_path);
	if (beside(profile_path, p->dark_file, dark, sizeof dark) ||
	    beside(profile_path, p->prnu_file, prnu, sizeof prnu))
		return OGM_ERR_INVAL;
	int err = fpnmap_load(dark, p->dark_sha256, prnu, p->prnu_sha256,
	                      p->width, p->height, p->channels, m, msg, len);
	for (unsigned c = 0; !err && c < p->channels && c < 3; c++) {
		double dc = p->ch[c].dark_current_e_s * p->ch[c].k_dn_per_e;
		m->dark_current_dn_s[c] = dc > 0 ? dc : 0;
	}
	return err;
}
