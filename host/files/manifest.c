/* manifest.c - manifest.json read/write on jansson, SHA-256 in common/digest.c */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "common/digest.h" // ogm_digest_*
#include "common/outdir.h" // ogm_outdir_durable
#include "files/manifest.h"
#include "common/errmsg.h" // ogm_errmsg_set
#include "ogm_err.h"
#include "common/version.h" // OGM_VERSION, OGM_VERSION_BUILD

struct manifest {
	json_t *sections; /* object: every top-level key but captures */
	int n, cap;
	struct manifest_entry *entries;
	int ndark; /* "dark_frames", in exposure order of their puts */
	struct manifest_dark dark[MANIFEST_MAX_EXPOSURES];
	int has_profile; /* "camera_profile" */
	struct manifest_file profile;
	int flat_field;               /* "camera_profile": "flat_field" */
	struct manifest_file maps[2]; /* its "maps": dark, PRNU */
};

static const char *const reserved[] = {"format",      "format_version",
                                       "software",    "captures",
                                       "dark_frames", "camera_profile"};

static int is_reserved(const char *name)
{
	for (size_t i = 0; i < sizeof(reserved) / sizeof(*reserved); i++)
		if (!strcmp(name, reserved[i]))
			return 1;
	return 0;
}

static void utc_now(char *buf, size_t len)
{
	time_t t = time(NULL);
	struct tm tm;

	gmtime_r(&t, &tm);
	strftime(buf, len, "%Y-%m-%dT%H:%M:%SZ", &tm);
}

struct manifest *manifest_new(void)
{
	struct manifest *m = calloc(1, sizeof(*m));
	char now[32];
	json_t *sw;

	if (!m)
		return NULL;
	utc_now(now, sizeof(now));
	m->sections = json_object();
	sw = json_pack("{s:s, s:s, s:s}", "name", "ogm", "version", OGM_VERSION,
	               "build", OGM_VERSION_BUILD);
	if (!m->sections || !sw ||
	    json_object_set_new(m->sections, "software", sw) ||
	    json_object_set_new(m->sections, "created", json_string(now))) {
		manifest_free(m);
		return NULL;
	}
	return m;
}

void manifest_free(struct manifest *m)
{
	if (!m)
		return;
	json_decref(m->sections);
	free(m->entries);
	free(m);
}

int manifest_set(struct manifest *m, const char *name, json_t *value, char *msg,
                 size_t len)
{
	if (!name || !*name || is_reserved(name) || !value) {
		json_decref(value);
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "manifest: section name '%s' reserved",
		                      name ? name : "(null)");
	}
	if (json_object_set_new(m->sections, name, value))
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "manifest: out of memory");
	return OGM_OK;
}

json_t *manifest_get(const struct manifest *m, const char *name)
{
	if (is_reserved(name) && strcmp(name, "software"))
		return NULL;
	return json_object_get(m->sections, name);
}

const char *manifest_software(const struct manifest *m, char *buf, size_t len)
{
	json_t *sw = json_object_get(m->sections, "software");
	const char *v = json_string_value(json_object_get(sw, "version"));
	const char *b = json_string_value(json_object_get(sw, "build"));

	snprintf(buf, len, "%s (build %s)", v ? v : "?", b ? b : "?");
	return buf;
}

/* ---- entries ---- */

void manifest_entry_init(struct manifest_entry *e)
{
	memset(e, 0, sizeof(*e));
	e->light_polarizer_deg = NAN;
	for (int i = 0; i < MANIFEST_MAX_FILES; i++)
		e->files[i].size = -1;
}

static int is_hex64(const char *s)
{
	size_t n = strlen(s);
	if (n != 64)
		return 0;
	for (size_t i = 0; i < n; i++)
		if (!((s[i] >= '0' && s[i] <= '9') ||
		      (s[i] >= 'a' && s[i] <= 'f')))
			return 0;
	return 1;
}

/* A path inside the dataset: relative, no "..", no empty components. */
static int is_safe_rel(const char *p)
{
	const char *c = p;

	if (!*p || *p == '/')
		return 0;
	while (*c) {
		const char *slash = strchr(c, '/');
		size_t len = slash ? (size_t)(slash - c) : strlen(c);
		if (len == 0 || (len == 2 && !strncmp(c, "..", 2)) ||
		    (len == 1 && *c == '.'))
			return 0;
		c += len;
		if (*c == '/' && !*++c)
			return 0; /* trailing slash: a directory */
	}
	return 1;
}

static int validate(const struct manifest_entry *e, const char *where,
                    char *msg, size_t len)
{
	if (!e->pass[0] || memchr(e->pass, 0, sizeof(e->pass)) == NULL)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: pass name missing", where);
	if (!isfinite(e->theta_deg) || !isfinite(e->phi_deg) ||
	    e->theta_deg < 0 || e->theta_deg > 90 || e->phi_deg < -360 ||
	    e->phi_deg > 360)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: light direction out of range",
		                      where);
	if (e->nexposures < 0 || e->nexposures > MANIFEST_MAX_EXPOSURES)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: %d exposures (max %d)", where,
		                      e->nexposures, MANIFEST_MAX_EXPOSURES);
	for (int i = 0; i < e->nexposures; i++)
		if (!isfinite(e->exposure_s[i]) || e->exposure_s[i] <= 0)
			return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
			                      "%s: exposure %d not > 0", where,
			                      i);
	if (e->nfiles < 0 || e->nfiles > MANIFEST_MAX_FILES)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: %d files (max %d)", where, e->nfiles,
		                      MANIFEST_MAX_FILES);
	for (int i = 0; i < e->nfiles; i++) {
		const struct manifest_file *f = &e->files[i];
		if (!memchr(f->path, 0, sizeof(f->path)) ||
		    !is_safe_rel(f->path))
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_FORMAT,
			        "%s: file %d: path must be relative and "
			        "inside the dataset",
			        where, i);
		if (!memchr(f->sha256, 0, sizeof(f->sha256)) ||
		    !is_hex64(f->sha256))
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_FORMAT,
			        "%s: file %d: sha256 must be 64 lowercase hex "
			        "digits",
			        where, i);
	}
	return OGM_OK;
}

static int same_key(const struct manifest_entry *a, const char *pass,
                    double theta, double phi)
{
	return !strcmp(a->pass, pass) && fabs(a->theta_deg - theta) < 1e-6 &&
	       fabs(a->phi_deg - phi) < 1e-6;
}

const struct manifest_entry *manifest_find(const struct manifest *m,
                                           const char *pass, double theta_deg,
                                           double phi_deg)
{
	for (int i = 0; i < m->n; i++)
		if (same_key(&m->entries[i], pass, theta_deg, phi_deg))
			return &m->entries[i];
	return NULL;
}

const struct manifest_file *manifest_find_file(const struct manifest *m,
                                               const char *rel)
{
	for (int i = 0; i < m->n; i++)
		for (int k = 0; k < m->entries[i].nfiles; k++)
			if (!strcmp(m->entries[i].files[k].path, rel))
				return &m->entries[i].files[k];
	for (int j = 0; j < m->ndark; j++)
		if (!strcmp(m->dark[j].file.path, rel))
			return &m->dark[j].file;
	if (m->has_profile && !strcmp(m->profile.path, rel))
		return &m->profile;
	return NULL;
}

int manifest_set_flat_field(struct manifest *m, const char *dir,
                            const char *dark_rel, const char *prnu_rel,
                            char *msg, size_t len)
{
	struct manifest_entry e;

	manifest_entry_init(&e);
	int err = manifest_entry_add_file(&e, dir, dark_rel, msg, len);
	if (!err)
		err = manifest_entry_add_file(&e, dir, prnu_rel, msg, len);
	if (err)
		return err;
	m->maps[0] = e.files[0];
	m->maps[1] = e.files[1];
	m->flat_field = 1;
	return OGM_OK;
}

int manifest_flat_field(const struct manifest *m)
{
	return m->has_profile && m->flat_field;
}

const struct manifest_file *manifest_flat_field_map(const struct manifest *m,
                                                    int i)
{
	return manifest_flat_field(m) && (i == 0 || i == 1) ? &m->maps[i]
	                                                    : NULL;
}

int manifest_set_profile(struct manifest *m, const char *dir, const char *rel,
                         char *msg, size_t len)
{
	struct manifest_entry e;

	manifest_entry_init(&e);
	int err = manifest_entry_add_file(&e, dir, rel, msg, len);
	if (err)
		return err;
	m->profile = e.files[0];
	m->has_profile = 1;
	return OGM_OK;
}

const struct manifest_file *manifest_profile(const struct manifest *m)
{
	return m->has_profile ? &m->profile : NULL;
}

int manifest_put_dark(struct manifest *m, const struct manifest_dark *d,
                      char *msg, size_t len)
{
	int j = 0;

	if (!(d->exposure_s > 0) || !is_safe_rel(d->file.path) ||
	    !memchr(d->file.sha256, 0, sizeof(d->file.sha256)) ||
	    !is_hex64(d->file.sha256) || d->file.size < -1)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "manifest: bad dark frame record '%s'",
		                      d->file.path);
	while (j < m->ndark && m->dark[j].exposure_s != d->exposure_s)
		j++;
	if (j == MANIFEST_MAX_EXPOSURES)
		return ogm_errmsg_set(msg, len, OGM_ERR_OVERFLOW,
		                      "manifest: more than %d dark frames",
		                      MANIFEST_MAX_EXPOSURES);
	m->dark[j] = *d;
	if (j == m->ndark)
		m->ndark++;
	return OGM_OK;
}

int manifest_dark_count(const struct manifest *m)
{
	return m->ndark;
}

const struct manifest_dark *manifest_dark_at(const struct manifest *m, int i)
{
	return i >= 0 && i < m->ndark ? &m->dark[i] : NULL;
}

/* The nearest of DIR and its ancestors with a manifest.json into ROOT
 * (resolved), *found = 1; *found = 0 if there is none. */
static int locate(const char *dir, char *root, size_t rootlen, int *found,
                  char *msg, size_t len)
{
	char path[PATH_MAX + 16];
	struct stat st;

	*found = 0;
	if (!realpath(dir, path))
		return ogm_errmsg_set(msg, len,
		                      errno == ENOENT ? OGM_ERR_NOT_FOUND
		                                      : OGM_ERR_IO,
		                      "%s: %s", dir, strerror(errno));
	for (int up = 0; up <= MANIFEST_SEARCH_UP; up++) {
		size_t n = strlen(path);
		char *slash;

		snprintf(path + n, sizeof(path) - n, "/manifest.json");
		if (lstat(path, &st) == 0) {
			path[n] = 0;
			if (n >= rootlen)
				return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
				                      "%s: path too long",
				                      path);
			memcpy(root, path, n + 1);
			*found = 1;
			return OGM_OK;
		}
		path[n] = 0;
		slash = strrchr(path, '/');
		if (!slash || slash == path) /* at the filesystem's root */
			break;
		*slash = 0;
	}
	return OGM_OK;
}

int manifest_read_enclosing(const char *dir, struct manifest **out, char *root,
                            size_t rootlen, char *rel, size_t rellen, char *msg,
                            size_t len)
{
	char real[PATH_MAX], path[PATH_MAX + 16];
	const char *r;
	int found, err;

	*out = NULL;
	if ((err = locate(dir, root, rootlen, &found, msg, len)) || !found)
		return err;
	if (!realpath(dir, real))
		return ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: %s", dir,
		                      strerror(errno));
	/* locate found ROOT among REAL's ancestors (or REAL) */
	r = real + strlen(root);
	r += *r == '/';
	if ((size_t)snprintf(rel, rellen, "%s", r) >= rellen)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "%s: path too long", dir);
	snprintf(path, sizeof(path), "%s/manifest.json", root);
	return manifest_read(path, out, msg, len);
}

int manifest_check_new(const char *path, struct ogm_digest **out, char *msg,
                       size_t len)
{
	char dir[PATH_MAX], root[PATH_MAX], rel[PATH_MAX], file[PATH_MAX];
	const struct manifest_file *f;
	const char *slash = strrchr(path, '/');
	const char *base = slash ? slash + 1 : path;
	struct manifest *m;
	int err;

	*out = NULL;
	if (!slash || slash == path) {
		snprintf(dir, sizeof(dir), "%s", slash ? "/" : ".");
	} else {
		if ((size_t)(slash - path) >= sizeof(dir))
			return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
			                      "%s: path too long", path);
		memcpy(dir, path, (size_t)(slash - path));
		dir[slash - path] = 0;
	}
	if ((err = manifest_read_enclosing(dir, &m, root, sizeof(root), rel,
	                                   sizeof(rel), msg, len)) ||
	    !m)
		return err;
	if (snprintf(file, sizeof(file), "%s%s%s", rel, rel[0] ? "/" : "",
	             base) >= (int)sizeof(file))
		err = ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                     "%s: path too long", path);
	else if (!(f = manifest_find_file(m, file)))
		err = ogm_errmsg_set(msg, len, OGM_ERR_CRC,
		                     "%s: not recorded in %s/manifest.json "
		                     "(added or renamed after the capture?)",
		                     path, root);
	else
		err = ogm_digest_new(f->size, f->sha256, out, msg, len);
	manifest_free(m);
	return err;
}

int manifest_put(struct manifest *m, const struct manifest_entry *e, char *msg,
                 size_t len)
{
	int err = validate(e, "manifest entry", msg, len);

	if (err)
		return err;
	for (int i = 0; i < m->n; i++) {
		if (same_key(&m->entries[i], e->pass, e->theta_deg,
		             e->phi_deg)) {
			m->entries[i] = *e;
			return OGM_OK;
		}
	}
	if (m->n == m->cap) {
		int cap = m->cap ? 2 * m->cap : 64;
		struct manifest_entry *n =
		        realloc(m->entries, (size_t)cap * sizeof(*n));
		if (!n)
			return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
			                      "manifest: out of memory");
		m->entries = n;
		m->cap = cap;
	}
	m->entries[m->n++] = *e;
	return OGM_OK;
}

int manifest_count(const struct manifest *m)
{
	return m->n;
}

const struct manifest_entry *manifest_at(const struct manifest *m, int i)
{
	return (i >= 0 && i < m->n) ? &m->entries[i] : NULL;
}

/* ---- JSON <-> entry ---- */

static json_t *entry_to_json(const struct manifest_entry *e)
{
	json_t *o = json_object(), *ex = json_array(), *files = json_array();
	json_t *pol;

	if (!o || !ex || !files)
		goto nomem;
	json_object_set_new(o, "pass", json_string(e->pass));
	json_object_set_new(o, "theta_deg", json_real(e->theta_deg));
	json_object_set_new(o, "phi_deg", json_real(e->phi_deg));
	if (e->has_positions) {
		json_t *p = json_array();
		for (int i = 0; p && i < MANIFEST_AXES; i++)
			json_array_append_new(
			        p, json_integer(e->position_steps[i]));
		json_object_set_new(o, "position_steps", p);
	}
	for (int i = 0; i < e->nexposures; i++)
		json_array_append_new(ex, json_real(e->exposure_s[i]));
	json_object_set_new(o, "exposures_s", ex);
	ex = NULL;
	json_object_set_new(o, "rig_time_us",
	                    json_pack("[I,I]", (json_int_t)e->rig_time_us_start,
	                              (json_int_t)e->rig_time_us_end));
	if (e->utc[0])
		json_object_set_new(o, "utc", json_string(e->utc));
	pol = json_pack("{s:o, s:s, s:f}", "light_deg",
	                isfinite(e->light_polarizer_deg)
	                        ? json_real(e->light_polarizer_deg)
	                        : json_null(),
	                "analyzer", e->analyzer_in ? "in" : "out",
	                "analyzer_deg", e->analyzer_deg);
	json_object_set_new(o, "polarizer", pol);
	for (int i = 0; i < e->nfiles; i++) {
		json_t *f = json_pack("{s:s, s:s}", "path", e->files[i].path,
		                      "sha256", e->files[i].sha256);
		if (f && e->files[i].size >= 0)
			json_object_set_new(f, "size",
			                    json_integer(e->files[i].size));
		json_array_append_new(files, f);
	}
	json_object_set_new(o, "files", files);
	return o;
nomem:
	json_decref(o);
	json_decref(ex);
	json_decref(files);
	return NULL;
}

static int get_number(json_t *o, const char *key, double *out, int required,
                      const char *where, char *msg, size_t len)
{
	json_t *v = json_object_get(o, key);

	if (!v) {
		if (required)
			return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
			                      "%s: missing \"%s\"", where, key);
		return OGM_OK;
	}
	if (!json_is_number(v))
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: \"%s\" must be a number", where,
		                      key);
	*out = json_number_value(v);
	return OGM_OK;
}

static int get_str(json_t *o, const char *key, char *out, size_t size,
                   int required, const char *where, char *msg, size_t len)
{
	json_t *v = json_object_get(o, key);
	const char *s;

	if (!v) {
		if (required)
			return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
			                      "%s: missing \"%s\"", where, key);
		return OGM_OK;
	}
	s = json_string_value(v);
	if (!s)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: \"%s\" must be a string", where,
		                      key);
	if (strlen(s) >= size)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: \"%s\" too long (max %zu)", where,
		                      key, size - 1);
	memcpy(out, s, strlen(s) + 1);
	return OGM_OK;
}

/* One of "files": path, sha256, and size (optional: older datasets). */
static int file_from_json(json_t *x, struct manifest_file *f, const char *where,
                          char *msg, size_t len)
{
	json_t *sz = json_object_get(x, "size");
	int err;

	if (!json_is_object(x))
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: not an object", where);
	if ((err = get_str(x, "path", f->path, sizeof(f->path), 1, where, msg,
	                   len)) ||
	    (err = get_str(x, "sha256", f->sha256, sizeof(f->sha256), 1, where,
	                   msg, len)))
		return err;
	if (sz && (!json_is_integer(sz) || json_integer_value(sz) < 0))
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: \"size\" must be an integer >= 0",
		                      where);
	if (sz)
		f->size = json_integer_value(sz);
	return OGM_OK;
}

/* An entry's "polarizer" object (V) into e. */
static int polarizer_from_json(json_t *v, struct manifest_entry *e,
                               const char *where, char *msg, size_t len)
{
	const char *an;
	char w2[160];
	json_t *x;
	int err;

	snprintf(w2, sizeof(w2), "%s.polarizer", where);
	if (!json_is_object(v))
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: not an object", w2);
	x = json_object_get(v, "light_deg");
	if (x && !json_is_null(x) &&
	    (err = get_number(v, "light_deg", &e->light_polarizer_deg, 0, w2,
	                      msg, len)))
		return err;
	x = json_object_get(v, "analyzer");
	an = json_string_value(x);
	if (x && (!an || (strcmp(an, "in") && strcmp(an, "out"))))
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_FORMAT,
		        "%s: \"analyzer\" must be \"in\" or \"out\"", w2);
	e->analyzer_in = an && !strcmp(an, "in");
	return get_number(v, "analyzer_deg", &e->analyzer_deg, 0, w2, msg, len);
}

/* An entry's "files" array (V) into e. */
static int files_from_json(json_t *v, struct manifest_entry *e,
                           const char *where, char *msg, size_t len)
{
	json_t *x;
	size_t i;
	int err;

	if (!json_is_array(v) || json_array_size(v) > MANIFEST_MAX_FILES)
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_FORMAT,
		        "%s: \"files\" must be an array of at most %d", where,
		        MANIFEST_MAX_FILES);
	json_array_foreach(v, i, x)
	{
		char w2[160];
		snprintf(w2, sizeof(w2), "%s.files[%zu]", where, i);
		if ((err = file_from_json(x, &e->files[i], w2, msg, len)))
			return err;
	}
	e->nfiles = (int)json_array_size(v);
	return OGM_OK;
}

static int entry_from_json(json_t *o, struct manifest_entry *e,
                           const char *where, char *msg, size_t len)
{
	json_t *v, *x;
	size_t i;
	int err;

	manifest_entry_init(e);
	if (!json_is_object(o))
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: not an object", where);
	if ((err = get_str(o, "pass", e->pass, sizeof(e->pass), 1, where, msg,
	                   len)) ||
	    (err = get_number(o, "theta_deg", &e->theta_deg, 1, where, msg,
	                      len)) ||
	    (err = get_number(o, "phi_deg", &e->phi_deg, 1, where, msg, len)) ||
	    (err = get_str(o, "utc", e->utc, sizeof(e->utc), 0, where, msg,
	                   len)))
		return err;
	v = json_object_get(o, "position_steps");
	if (v) {
		if (!json_is_array(v) || json_array_size(v) != MANIFEST_AXES)
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_FORMAT,
			        "%s: \"position_steps\" must be %d integers",
			        where, MANIFEST_AXES);
		json_array_foreach(v, i, x)
		{
			json_int_t s = json_integer_value(x);
			if (!json_is_integer(x) || s < INT32_MIN ||
			    s > INT32_MAX)
				return ogm_errmsg_set(
				        msg, len, OGM_ERR_FORMAT,
				        "%s: \"position_steps\"[%zu] not a "
				        "32-bit integer",
				        where, i);
			e->position_steps[i] = (int32_t)s;
		}
		e->has_positions = 1;
	}
	v = json_object_get(o, "exposures_s");
	if (v) {
		if (!json_is_array(v) ||
		    json_array_size(v) > MANIFEST_MAX_EXPOSURES)
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_FORMAT,
			        "%s: \"exposures_s\" must be an array of at "
			        "most %d numbers",
			        where, MANIFEST_MAX_EXPOSURES);
		json_array_foreach(v, i, x)
		{
			if (!json_is_number(x))
				return ogm_errmsg_set(
				        msg, len, OGM_ERR_FORMAT,
				        "%s: \"exposures_s\"[%zu] not a "
				        "number",
				        where, i);
			e->exposure_s[i] = json_number_value(x);
		}
		e->nexposures = (int)json_array_size(v);
	}
	v = json_object_get(o, "rig_time_us");
	if (v) {
		json_t *a = json_array_get(v, 0), *b = json_array_get(v, 1);
		if (!json_is_array(v) || json_array_size(v) != 2 ||
		    !json_is_integer(a) || !json_is_integer(b))
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_FORMAT,
			        "%s: \"rig_time_us\" must be [start, end] "
			        "integers",
			        where);
		e->rig_time_us_start = json_integer_value(a);
		e->rig_time_us_end = json_integer_value(b);
	}
	v = json_object_get(o, "polarizer");
	if (v && (err = polarizer_from_json(v, e, where, msg, len)))
		return err;
	v = json_object_get(o, "files");
	if (v && (err = files_from_json(v, e, where, msg, len)))
		return err;
	return validate(e, where, msg, len);
}

/* "dark_frames": [{"exposure_s", "path", "sha256", "size"}, ...] */
static int darks_from_json(json_t *v, struct manifest *m, char *msg, size_t len)
{
	json_t *x;
	size_t i;

	if (!json_is_array(v))
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "manifest: \"dark_frames\" must be an "
		                      "array");
	json_array_foreach(v, i, x)
	{
		struct manifest_dark d = {0};
		char where[64];
		int err;
		snprintf(where, sizeof(where), "manifest: dark_frames[%zu]", i);
		if (!json_is_object(x))
			return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
			                      "%s: must be an object", where);
		if ((err = get_number(x, "exposure_s", &d.exposure_s, 1, where,
		                      msg, len)) ||
		    (err = file_from_json(x, &d.file, where, msg, len)) ||
		    (err = manifest_put_dark(m, &d, msg, len)))
			return err;
	}
	return OGM_OK;
}

/* "camera_profile": {"path", "sha256", "size"} */
static int profile_from_json(json_t *v, struct manifest *m, char *msg,
                             size_t len)
{
	static const char where[] = "manifest: camera_profile";
	struct manifest_file f = {.size = -1};
	int err = file_from_json(v, &f, where, msg, len);

	if (err)
		return err;
	if (!is_safe_rel(f.path) || !is_hex64(f.sha256))
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: bad path or sha256", where);
	m->profile = f;
	m->has_profile = 1;
	json_t *ff = json_object_get(v, "flat_field"),
	       *maps = json_object_get(v, "maps");
	if (!ff) /* datasets of an earlier ogm */
		return OGM_OK;
	if (!json_is_boolean(ff) || !json_is_array(maps) ||
	    json_array_size(maps) != 2)
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "%s: flat_field is true or false, with "
		                      "the two maps",
		                      where);
	for (int i = 0; i < 2; i++) {
		struct manifest_file g = {.size = -1};
		if ((err = file_from_json(json_array_get(maps, (size_t)i), &g,
		                          where, msg, len)))
			return err;
		if (!is_safe_rel(g.path) || !is_hex64(g.sha256))
			return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
			                      "%s: bad map path or sha256",
			                      where);
		m->maps[i] = g;
	}
	m->flat_field = json_is_true(ff);
	return OGM_OK;
}

static json_t *darks_to_json(const struct manifest *m)
{
	json_t *a = json_array();

	for (int j = 0; a && j < m->ndark; j++) {
		const struct manifest_dark *d = &m->dark[j];
		json_t *o = json_pack("{s:f, s:s, s:s}", "exposure_s",
		                      d->exposure_s, "path", d->file.path,
		                      "sha256", d->file.sha256);
		if (o && d->file.size >= 0)
			json_object_set_new(o, "size",
			                    json_integer(d->file.size));
		if (!o || json_array_append_new(a, o)) {
			json_decref(a);
			return NULL;
		}
	}
	return a;
}

int manifest_parse(const char *buf, size_t size, struct manifest **out,
                   char *msg, size_t len)
{
	json_error_t jerr;
	json_t *root, *caps, *v;
	struct manifest *m;
	const char *key;
	size_t i;
	int err = OGM_OK;

	*out = NULL;
	root = json_loadb(buf, size, JSON_REJECT_DUPLICATES, &jerr);
	if (!root)
		return ogm_errmsg_set(msg, len, OGM_ERR_PARSE,
		                      "manifest: line %d column %d: %s",
		                      jerr.line, jerr.column, jerr.text);
	if (!json_is_object(root)) {
		json_decref(root);
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "manifest: top level must be an "
		                      "object");
	}
	v = json_object_get(root, "format");
	if (!json_is_string(v) ||
	    strcmp(json_string_value(v), MANIFEST_FORMAT)) {
		json_decref(root);
		return ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                      "manifest: \"format\" must be \"%s\"",
		                      MANIFEST_FORMAT);
	}
	v = json_object_get(root, "format_version");
	if (!json_is_integer(v) ||
	    json_integer_value(v) < MANIFEST_VERSION_MIN ||
	    json_integer_value(v) > MANIFEST_VERSION) {
		json_decref(root);
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_VERSION,
		        "manifest: \"format_version\" must be "
		        "%d..%d (this ogm reads datasets of those "
		        "versions; a newer one needs a newer ogm)",
		        MANIFEST_VERSION_MIN, MANIFEST_VERSION);
	}
	m = calloc(1, sizeof(*m));
	if (!m || !(m->sections = json_object())) {
		free(m);
		json_decref(root);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "manifest: out of memory");
	}
	json_object_foreach(root, key, v)
	{
		if (!strcmp(key, "format") || !strcmp(key, "format_version") ||
		    !strcmp(key, "captures") || !strcmp(key, "dark_frames") ||
		    !strcmp(key, "camera_profile"))
			continue;
		if (!strcmp(key, "software") && !json_is_object(v)) {
			err = ogm_errmsg_set(
			        msg, len, OGM_ERR_FORMAT,
			        "manifest: \"software\" must be an object");
			break;
		}
		json_object_set(m->sections, key, v);
	}
	v = json_object_get(root, "dark_frames");
	if (!err && v) /* absent in datasets of an earlier ogm */
		err = darks_from_json(v, m, msg, len);
	v = json_object_get(root, "camera_profile");
	if (!err && v) /* a capture without a profile has none */
		err = profile_from_json(v, m, msg, len);
	caps = json_object_get(root, "captures");
	if (!err && caps && !json_is_array(caps))
		err = ogm_errmsg_set(msg, len, OGM_ERR_FORMAT,
		                     "manifest: \"captures\" must be an array");
	if (!err && caps) {
		json_array_foreach(caps, i, v)
		{
			struct manifest_entry e;
			char where[64];
			snprintf(where, sizeof(where),
			         "manifest: captures[%zu]", i);
			if ((err = entry_from_json(v, &e, where, msg, len)))
				break;
			if (manifest_find(m, e.pass, e.theta_deg, e.phi_deg)) {
				err = ogm_errmsg_set(
				        msg, len, OGM_ERR_FORMAT,
				        "%s: duplicate of an earlier entry",
				        where);
				break;
			}
			if ((err = manifest_put(m, &e, msg, len)))
				break;
		}
	}
	json_decref(root);
	if (err) {
		manifest_free(m);
		return err;
	}
	*out = m;
	return OGM_OK;
}

int manifest_read(const char *path, struct manifest **out, char *msg,
                  size_t len)
{
	FILE *f = fopen(path, "rb");
	char *buf = NULL, why[512];
	size_t size = 0, cap = 0;
	int err;

	*out = NULL;
	if (!f)
		return ogm_errmsg_set(msg, len,
		                      errno == ENOENT ? OGM_ERR_NOT_FOUND
		                                      : OGM_ERR_IO,
		                      "%s: %s", path, strerror(errno));
	for (;;) {
		size_t r;
		if (size == cap) {
			char *n = realloc(buf, cap ? 2 * cap : 65536);
			if (!n) {
				free(buf);
				fclose(f);
				return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
				                      "%s: out of memory",
				                      path);
			}
			buf = n;
			cap = cap ? 2 * cap : 65536;
		}
		r = fread(buf + size, 1, cap - size, f);
		size += r;
		if (r == 0)
			break;
	}
	if (ferror(f)) {
		free(buf);
		fclose(f);
		return ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: read error",
		                      path);
	}
	fclose(f);
	err = manifest_parse(buf, size, out, why, sizeof(why));
	free(buf);
	if (err)
		return ogm_errmsg_set(msg, len, err, "%s: %s", path, why);
	return OGM_OK;
}

/* Writes any JSON value atomically; shared with summary.json writers. */
int manifest_json_write(const json_t *root, const char *path, char *msg,
                        size_t len)
{
	char tmp[PATH_MAX];
	int fd, err = OGM_OK;

	if (snprintf(tmp, sizeof(tmp), "%s.tmp.XXXXXX", path) >=
	    (int)sizeof(tmp))
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "%s: path too long", path);
	fd = mkostemp(tmp, O_CLOEXEC);
	if (fd < 0)
		return ogm_errmsg_set(
		        msg, len,
		        errno == ENOENT ? OGM_ERR_NOT_FOUND : OGM_ERR_IO,
		        "%s: cannot create: %s", path, strerror(errno));
	fchmod(fd, 0644);
	/* One buffer, one write: json_dumpfd writes token by token (tens
	 * of thousands of syscalls for a capture's manifest). */
	char *text = json_dumps(root, JSON_INDENT(2) | JSON_SORT_KEYS |
	                                      JSON_REAL_PRECISION(17));
	size_t n = text ? strlen(text) : 0, done = 0;
	if (text)
		text[n] = '\n'; /* replaces the NUL; n + 1 bytes */
	while (text && done < n + 1) {
		ssize_t w = write(fd, text + done, n + 1 - done);
		if (w < 0 && errno == EINTR)
			continue;
		if (w <= 0)
			break;
		done += (size_t)w;
	}
	free(text);
	if (done != n + 1 || !n)
		err = ogm_errmsg_set(msg, len, OGM_ERR_IO,
		                     "%s: write failed: %s", path,
		                     strerror(errno));
	if (!err && ogm_outdir_durable() && fsync(fd))
		err = ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: fsync: %s",
		                     path, strerror(errno));
	if (close(fd) && !err)
		err = ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: close: %s",
		                     path, strerror(errno));
	if (!err && rename(tmp, path))
		err = ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: rename: %s",
		                     path, strerror(errno));
	if (err)
		unlink(tmp);
	return err;
}

/* The whole manifest as a new JSON object, or NULL (out of memory). */
static json_t *to_json(const struct manifest *m)
{
	json_t *root = json_deep_copy(m->sections), *caps = json_array();

	if (!root || !caps)
		goto nomem;
	json_object_set_new(root, "format", json_string(MANIFEST_FORMAT));
	json_object_set_new(root, "format_version",
	                    json_integer(MANIFEST_VERSION));
	for (int i = 0; i < m->n; i++) {
		json_t *e = entry_to_json(&m->entries[i]);
		if (!e || json_array_append_new(caps, e))
			goto nomem;
	}
	json_object_set_new(root, "captures", caps);
	if (m->ndark) {
		json_t *d = darks_to_json(m);
		if (!d || json_object_set_new(root, "dark_frames", d)) {
			json_decref(root);
			return NULL;
		}
	}
	if (m->has_profile) {
		json_t *o = json_pack("{s:s, s:s}", "path", m->profile.path,
		                      "sha256", m->profile.sha256);
		if (o && m->profile.size >= 0)
			json_object_set_new(o, "size",
			                    json_integer(m->profile.size));
		if (o && m->flat_field)
			json_object_set_new(o, "flat_field", json_true());
		for (int i = 0; o && m->flat_field && i < 2; i++) {
			json_t *f = json_pack("{s:s, s:s, s:I}", "path",
			                      m->maps[i].path, "sha256",
			                      m->maps[i].sha256, "size",
			                      (json_int_t)m->maps[i].size);
			json_t *a = json_object_get(o, "maps");
			if (!a) {
				a = json_array();
				json_object_set_new(o, "maps", a);
			}
			json_array_append_new(a, f);
		}
		if (!o || json_object_set_new(root, "camera_profile", o)) {
			json_decref(root);
			return NULL;
		}
	}
	return root;
nomem:
	json_decref(root);
	json_decref(caps);
	return NULL;
}

int manifest_write(const struct manifest *m, const char *path, char *msg,
                   size_t len)
{
	json_t *root = to_json(m);
	int err;

	if (!root)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "manifest: out of memory");
	err = manifest_json_write(root, path, msg, len);
	json_decref(root);
	return err;
}

char *manifest_dumps(const struct manifest *m)
{
	json_t *root = to_json(m);
	char *s = root ? json_dumps(root, JSON_INDENT(2) | JSON_SORT_KEYS |
	                                          JSON_REAL_PRECISION(17))
	               : NULL;

	json_decref(root);
	return s;
}

int manifest_entry_add_file(struct manifest_entry *e, const char *dir,
                            const char *rel, char *msg, size_t len)
{
	char path[PATH_MAX];
	struct manifest_file *f;
	int err;

	if (e->nfiles >= MANIFEST_MAX_FILES)
		return ogm_errmsg_set(msg, len, OGM_ERR_OVERFLOW,
		                      "manifest: too many files");
	if (!is_safe_rel(rel) || strlen(rel) >= sizeof(f->path))
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "manifest: bad relative path '%s'", rel);
	snprintf(path, sizeof(path), "%s/%s", dir, rel);
	f = &e->files[e->nfiles];
	if ((err = ogm_digest_file(path, f->sha256, msg, len)))
		return err;
	struct stat st;
	f->size = stat(path, &st) == 0 ? (int64_t)st.st_size : -1;
	snprintf(f->path, sizeof(f->path), "%s", rel);
	e->nfiles++;
	return OGM_OK;
}

int manifest_verify_file(const struct manifest_file *f, const char *dir,
                         char *msg, size_t len)
{
	char path[PATH_MAX];
	struct ogm_digest *d;
	struct stat st;
	int err;

	if (snprintf(path, sizeof(path), "%s/%s", dir, f->path) >=
	    (int)sizeof(path))
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "%s/%s: path too long", dir, f->path);
	if (lstat(path, &st) != 0 || !S_ISREG(st.st_mode))
		return ogm_errmsg_set(msg, len, OGM_ERR_NOT_FOUND,
		                      "%s: missing (or not a regular file)",
		                      path);
	if ((err = ogm_digest_new(f->size, f->sha256, &d, msg, len)))
		return err;
	err = ogm_digest_check_size(d, path, (int64_t)st.st_size, msg, len);
	if (!err)
		err = ogm_digest_finish(d, path, msg, len);
	ogm_digest_free(d);
	return err;
}

int manifest_verify(const struct manifest *m, const char *dir, char *msg,
                    size_t len)
{
	for (int j = 0; j < m->ndark; j++) {
		int err = manifest_verify_file(&m->dark[j].file, dir, msg, len);
		if (err)
			return err;
	}
	if (m->has_profile) {
		int err = manifest_verify_file(&m->profile, dir, msg, len);
		if (err)
			return err;
	}
	for (int i = 0; m->has_profile && m->flat_field && i < 2; i++) {
		int err = manifest_verify_file(&m->maps[i], dir, msg, len);
		if (err)
			return err;
	}
	for (int i = 0; i < m->n; i++)
		for (int k = 0; k < m->entries[i].nfiles; k++) {
			int err = manifest_verify_file(&m->entries[i].files[k],
			                               dir, msg, len);
			if (err)
				return err;
		}
	return OGM_OK;
}
