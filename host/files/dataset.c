/* dataset.c - directions.csv reader/writer and dataset detection */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "files/dataset.h"
#include "common/digest.h"  // ogm_digest_new
#include "files/manifest.h" // manifest_read_enclosing, _find_file
#include "common/errmsg.h"  // ogm_errmsg_set
#include "common/text.h"    // ogm_text_utf8: names go to JSON
#include "common/number.h"  // ogm_number_parse: CSV angles
#include "common/outdir.h"  // ogm_outdir_durable
#include "ogm_err.h"

struct dataset {
	char *dir;
	enum dataset_kind kind;
	int n, cap;
	struct ogm_direction *rows;
};

/* snprintf that reports truncation (paths too long are an error, told in
 * msg). */
static int fmt_path(char *buf, size_t size, char *msg, size_t len,
                    const char *fmt, ...) __attribute__((format(printf, 5, 6)));

static int fmt_path(char *buf, size_t size, char *msg, size_t len,
                    const char *fmt, ...)
{
	va_list ap;
	int n;

	va_start(ap, fmt);
	n = vsnprintf(buf, size, fmt, ap);
	va_end(ap);
	if (n < 0 || (size_t)n >= size)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL, "path too long");
	return OGM_OK;
}

void dataset_free(struct dataset *ds)
{
	if (!ds)
		return;
	for (int i = 0; i < ds->n; i++) {
		free((char *)ds->rows[i].file);
		free((char *)ds->rows[i].path);
	}
	free(ds->rows);
	free(ds->dir);
	free(ds);
}

int dataset_count(const struct dataset *ds)
{
	return ds->n;
}

const struct ogm_direction *dataset_at(const struct dataset *ds, int i)
{
	return (i >= 0 && i < ds->n) ? &ds->rows[i] : NULL;
}

const char *dataset_dir(const struct dataset *ds)
{
	return ds->dir;
}

enum dataset_kind dataset_kind(const struct dataset *ds)
{
	return ds->kind;
}

static double wrap360(double phi)
{
	double p = fmod(phi, 360.0);
	return p < 0 ? p + 360.0 : p;
}

/* A direction's identity: the angles in micro-degrees, phi modulo 360.
 * At the pole every azimuth gives the same light direction, but not the
 * same measurement: the light arm (and its polarizer) is turned, and the
 * paper's 648-direction grid has all eight. So (theta, phi) pairs are
 * keys as they are. Integer keys make the duplicate check a sort. */
struct dir_key {
	long long t, p;
	int row;
};

static void dir_key(double theta, double phi, struct dir_key *k)
{
	k->t = llround(theta * 1e6);
	k->p = llround(wrap360(phi) * 1e6) % 360000000LL;
}

static int same_dir(double t1, double p1, double t2, double p2)
{
	struct dir_key a, b;
	dir_key(t1, p1, &a);
	dir_key(t2, p2, &b);
	return a.t == b.t && a.p == b.p;
}

int dataset_find(const struct dataset *ds, double theta_deg, double phi_deg)
{
	for (int i = 0; i < ds->n; i++)
		if (same_dir(ds->rows[i].theta_deg, ds->rows[i].phi_deg,
		             theta_deg, phi_deg))
			return i;
	return -1;
}

int dataset_find_base(const struct dataset *ds, const char *base)
{
	for (int i = 0; i < ds->n; i++)
		if (!strcmp(ds->rows[i].base, base))
			return i;
	return -1;
}

void dataset_filename(char *buf, size_t len, double theta_deg, double phi_deg)
{
	long t = lround(theta_deg), p = lround(wrap360(phi_deg)) % 360;
	snprintf(buf, len, "t%03ld_p%03ld.exr", t, p);
}

/* ---- CSV ---- */

#define MAX_FIELD 1024

/* Splits one line (without its end) into up to 4 fields; RFC 4180 quotes.
 * Returns the field count, or -1 with *why set. */
static int split(const char *s, size_t n, char f[4][MAX_FIELD],
                 const char **why)
{
	size_t i = 0;
	int nf = 0;

	for (;;) {
		size_t k = 0;
		while (i < n && (s[i] == ' ' || s[i] == '\t'))
			i++;
		if (nf == 4) {
			*why = "too many fields (expected 3)";
			return -1;
		}
		if (i < n && s[i] == '"') {
			i++;
			for (;;) {
				if (i >= n) {
					*why = "unterminated quoted field";
					return -1;
				}
				if (s[i] == '"') {
					if (i + 1 < n && s[i + 1] == '"') {
						i++;
					} else {
						i++;
						break;
					}
				}
				if (k + 1 >= MAX_FIELD) {
					*why = "field too long";
					return -1;
				}
				f[nf][k++] = s[i++];
			}
			while (i < n && (s[i] == ' ' || s[i] == '\t'))
				i++;
			if (i < n && s[i] != ',') {
				*why = "text after a quoted field";
				return -1;
			}
		} else {
			while (i < n && s[i] != ',') {
				if (s[i] == '"') {
					*why = "quote inside an unquoted field";
					return -1;
				}
				if (k + 1 >= MAX_FIELD) {
					*why = "field too long";
					return -1;
				}
				f[nf][k++] = s[i++];
			}
			while (k > 0 &&
			       (f[nf][k - 1] == ' ' || f[nf][k - 1] == '\t'))
				k--;
		}
		f[nf][k] = 0;
		nf++;
		if (i >= n)
			return nf;
		i++; /* the comma */
	}
}

static int bad_rel(const char *p)
{
	const char *c = p;

	if (*p == '/')
		return 1;
	while (*c) {
		const char *slash = strchr(c, '/');
		size_t len = slash ? (size_t)(slash - c) : strlen(c);
		if (len == 0 || (len == 1 && c[0] == '.') ||
		    (len == 2 && c[0] == '.' && c[1] == '.'))
			return 1;
		c += len;
		if (*c == '/' && !*++c)
			return 1; /* trailing slash: a directory */
	}
	return 0;
}

static int add_row(struct dataset *ds, double t, double p, const char *file,
                   int line, char *msg, size_t len)
{
	struct ogm_direction *r;
	size_t plen;
	char *path, *copy;

	if (ds->n == ds->cap) {
		int cap = ds->cap ? 2 * ds->cap : 64;
		r = realloc(ds->rows, (size_t)cap * sizeof(*r));
		if (!r)
			return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
			                      "out of memory");
		ds->rows = r;
		ds->cap = cap;
	}
	plen = strlen(ds->dir) + strlen(file) + 2;
	path = malloc(plen);
	copy = strdup(file);
	if (!path || !copy) {
		free(path);
		free(copy);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM, "out of memory");
	}
	if (ds->dir[0])
		snprintf(path, plen, "%s/%s", ds->dir, file);
	else
		snprintf(path, plen, "%s", file);
	r = &ds->rows[ds->n++];
	r->theta_deg = t;
	r->phi_deg = p;
	r->file = copy;
	r->base = strrchr(copy, '/') ? strrchr(copy, '/') + 1 : copy;
	r->path = path;
	r->line = line;
	r->recorded = 0;
	r->size = -1;
	r->sha256[0] = 0;
	return OGM_OK;
}

static int cmp_key(const void *a, const void *b)
{
	const struct dir_key *x = a, *y = b;
	if (x->t != y->t)
		return x->t < y->t ? -1 : 1;
	if (x->p != y->p)
		return x->p < y->p ? -1 : 1;
	return x->row - y->row;
}

static int cmp_base(const void *a, const void *b, void *arg)
{
	const struct dataset *ds = arg;
	int x = *(const int *)a, y = *(const int *)b;
	int c = strcmp(ds->rows[x].base, ds->rows[y].base);
	return c ? c : x - y;
}

/* Duplicate directions and base names, in O(N log N): both lists are
 * sorted, equal neighbours are duplicates; the error names the earliest
 * line that repeats an earlier one, as a reader going down the file would
 * find it. */
static int check_duplicates(const struct dataset *ds, const char *name,
                            char *msg, size_t len)
{
	struct dir_key *k = malloc((size_t)ds->n * sizeof(*k));
	int *ix = malloc((size_t)ds->n * sizeof(*ix));
	int bad_line = 0, first = -1, again = -1, kind = 0;

	if (!k || !ix) {
		free(k);
		free(ix);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM, "out of memory");
	}
	for (int i = 0; i < ds->n; i++) {
		dir_key(ds->rows[i].theta_deg, ds->rows[i].phi_deg, &k[i]);
		k[i].row = i;
		ix[i] = i;
	}
	qsort(k, (size_t)ds->n, sizeof(*k), cmp_key);
	for (int i = 1; i < ds->n; i++)
		if (k[i].t == k[i - 1].t && k[i].p == k[i - 1].p) {
			/* k[i - 1] is the earliest row of this group */
			int j = i - 1;
			while (j > 0 && k[j - 1].t == k[i].t &&
			       k[j - 1].p == k[i].p)
				j--;
			if (!bad_line || ds->rows[k[i].row].line < bad_line) {
				bad_line = ds->rows[k[i].row].line;
				first = k[j].row;
				again = k[i].row;
				kind = 1;
			}
		}
	qsort_r(ix, (size_t)ds->n, sizeof(*ix), cmp_base, (void *)ds);
	for (int i = 1; i < ds->n; i++)
		if (!strcmp(ds->rows[ix[i]].base, ds->rows[ix[i - 1]].base)) {
			int j = i - 1;
			while (j > 0 && !strcmp(ds->rows[ix[j - 1]].base,
			                        ds->rows[ix[i]].base))
				j--;
			/* at the same line a repeated name is reported first */
			if (!bad_line || ds->rows[ix[i]].line <= bad_line) {
				bad_line = ds->rows[ix[i]].line;
				first = ix[j];
				again = ix[i];
				kind = 2;
			}
		}
	free(k);
	free(ix);
	if (kind == 2)
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_PARSE,
		        "%s:%d: file name \"%s\" already used at line %d", name,
		        bad_line, ds->rows[again].base, ds->rows[first].line);
	if (kind == 1)
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_PARSE,
		        "%s:%d: direction (%g, %g) already at line %d", name,
		        bad_line, ds->rows[again].theta_deg,
		        ds->rows[again].phi_deg, ds->rows[first].line);
	return OGM_OK;
}

/* One data row of directions.csv (nf fields) into ds, each field checked:
 * the angles in range, the file a relative UTF-8 path (outputs name it in
 * JSON, which holds only UTF-8). */
static int parse_row(struct dataset *ds, char (*fields)[MAX_FIELD], int nf,
                     int line, char *msg, size_t len)
{
	const char *name = "directions.csv";
	char shown[PATH_MAX];
	double t, p;

	if (nf != 3)
		return ogm_errmsg_set(msg, len, OGM_ERR_PARSE,
		                      "%s:%d: %d fields, expected 3 "
		                      "(theta_deg,phi_deg,file)",
		                      name, line, nf);
	if (ogm_number_parse(fields[0], &t) || t < 0 || t > 90)
		return ogm_errmsg_set(msg, len, OGM_ERR_PARSE,
		                      "%s:%d: theta_deg \"%s\" is not a number "
		                      "in 0..90",
		                      name, line, fields[0]);
	if (ogm_number_parse(fields[1], &p) || p < -360 || p > 360)
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_PARSE,
		        "%s:%d: phi_deg \"%s\" is not a number in "
		        "-360..360",
		        name, line, fields[1]);
	if (!fields[2][0] || bad_rel(fields[2]))
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_PARSE,
		        "%s:%d: file \"%s\" must be a relative path "
		        "without . or .. components",
		        name, line, fields[2]);
	if (!ogm_text_utf8(fields[2], strlen(fields[2]), NULL))
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_PARSE,
		        "%s:%d: file name \"%s\" is not valid UTF-8; rename "
		        "the file",
		        name, line,
		        ogm_text_terminal(shown, sizeof shown, fields[2]));
	if (ds->n >= DATASET_MAX_DIRECTIONS)
		return ogm_errmsg_set(msg, len, OGM_ERR_PARSE,
		                      "%s:%d: more than %d rows", name, line,
		                      DATASET_MAX_DIRECTIONS);
	return add_row(ds, t, p, fields[2], line, msg, len);
}

int dataset_parse_csv(const char *buf, size_t size, const char *dir,
                      struct dataset **out, char *msg, size_t len)
{
	char(*fields)[MAX_FIELD];
	struct dataset *ds;
	size_t pos = 0;
	int line = 0, have_header = 0, err = OGM_OK;
	const char *name = "directions.csv";

	*out = NULL;
	fields = malloc(4 * MAX_FIELD);
	ds = calloc(1, sizeof(*ds));
	if (!ds || !fields || !(ds->dir = strdup(dir ? dir : ""))) {
		free(fields);
		dataset_free(ds);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM, "out of memory");
	}
	ds->kind = DATASET_IMPORT;
	if (size >= 3 && !memcmp(buf, "\xef\xbb\xbf", 3))
		pos = 3;
	while (pos < size && !err) {
		const char *s = buf + pos, *why = NULL;
		const char *nl = memchr(s, '\n', size - pos);
		size_t n = nl ? (size_t)(nl - s) : size - pos;
		int nf;

		pos += n + (nl ? 1 : 0);
		line++;
		if (n > 0 && s[n - 1] == '\r')
			n--;
		if (memchr(s, 0, n)) {
			err = ogm_errmsg_set(msg, len, OGM_ERR_PARSE,
			                     "%s:%d: NUL byte in line", name,
			                     line);
			break;
		}
		{
			size_t k = 0;
			while (k < n && (s[k] == ' ' || s[k] == '\t'))
				k++;
			if (k == n)
				continue; /* blank line */
		}
		nf = split(s, n, fields, &why);
		if (nf < 0) {
			err = ogm_errmsg_set(msg, len, OGM_ERR_PARSE,
			                     "%s:%d: %s", name, line, why);
			break;
		}
		if (!have_header) {
			if (nf != 3 || strcmp(fields[0], "theta_deg") ||
			    strcmp(fields[1], "phi_deg") ||
			    strcmp(fields[2], "file")) {
				err = ogm_errmsg_set(
				        msg, len, OGM_ERR_PARSE,
				        "%s:%d: header must be "
				        "\"theta_deg,phi_deg,file\"",
				        name, line);
				break;
			}
			have_header = 1;
			continue;
		}
		err = parse_row(ds, fields, nf, line, msg, len);
	}
	free(fields);
	if (!err && !have_header)
		err = ogm_errmsg_set(msg, len, OGM_ERR_PARSE,
		                     "%s:%d: empty (no header)", name,
		                     line + (line == 0));
	else if (!err && ds->n == 0)
		err = ogm_errmsg_set(msg, len, OGM_ERR_PARSE,
		                     "%s:%d: no directions after the header",
		                     name, line);
	if (!err)
		err = check_duplicates(ds, name, msg, len);
	if (err) {
		dataset_free(ds);
		return err;
	}
	*out = ds;
	return OGM_OK;
}

static int read_file(const char *path, char **buf, size_t *size, char *msg,
                     size_t len)
{
	FILE *fp = fopen(path, "rb");
	size_t cap = 0;

	*buf = NULL;
	*size = 0;
	if (!fp)
		return ogm_errmsg_set(msg, len,
		                      errno == ENOENT ? OGM_ERR_NOT_FOUND
		                                      : OGM_ERR_IO,
		                      "%s: %s", path, strerror(errno));
	for (;;) {
		size_t r;
		if (*size == cap) {
			char *n;
			if (cap >= (size_t)256 << 20) {
				free(*buf);
				fclose(fp);
				return ogm_errmsg_set(msg, len, OGM_ERR_PARSE,
				                      "%s: too large", path);
			}
			n = realloc(*buf, cap ? 2 * cap : 16384);
			if (!n) {
				free(*buf);
				fclose(fp);
				return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
				                      "out of memory");
			}
			*buf = n;
			cap = cap ? 2 * cap : 16384;
		}
		r = fread(*buf + *size, 1, cap - *size, fp);
		*size += r;
		if (r == 0)
			break;
	}
	if (ferror(fp)) {
		free(*buf);
		fclose(fp);
		return ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: read error",
		                      path);
	}
	fclose(fp);
	return OGM_OK;
}

int dataset_read_dir(const char *dir, struct dataset **out, char *msg,
                     size_t len)
{
	char path[PATH_MAX], why[512];
	char *buf;
	size_t size;
	int err;

	*out = NULL;
	if ((err = fmt_path(path, sizeof(path), msg, len, "%s/%s", dir,
	                    DATASET_CSV)))
		return err;
	if ((err = read_file(path, &buf, &size, msg, len)))
		return err;
	err = dataset_parse_csv(buf, size, dir, out, why, sizeof(why));
	free(buf);
	if (err) /* put the directory in front of "directions.csv:LINE" */
		return ogm_errmsg_set(msg, len, err, "%s/%s", dir, why);
	return OGM_OK;
}

static int is_file(const char *path)
{
	struct stat st;
	return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

int dataset_open(const char *in, const char *pass, struct dataset **out,
                 char *msg, size_t len)
{
	char path[PATH_MAX], dir[PATH_MAX];
	struct stat st;
	int err;

	*out = NULL;
	if (stat(in, &st) != 0)
		return ogm_errmsg_set(msg, len,
		                      errno == ENOENT ? OGM_ERR_NOT_FOUND
		                                      : OGM_ERR_IO,
		                      "%s: %s", in, strerror(errno));
	if (!S_ISDIR(st.st_mode))
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "%s: not a directory", in);
	if (fmt_path(path, sizeof(path), msg, len, "%s/%s", in, DATASET_CSV))
		return OGM_ERR_INVAL;
	if (!pass && is_file(path))
		return dataset_read_dir(in, out, msg, len);
	if (fmt_path(dir, sizeof(dir), msg, len, "%s/reflectance/%s", in,
	             pass ? pass : "sample") ||
	    fmt_path(path, sizeof(path), msg, len, "%s/%s", dir, DATASET_CSV))
		return OGM_ERR_INVAL;
	if (!is_file(path))
		return ogm_errmsg_set(
		        msg, len, OGM_ERR_NOT_FOUND,
		        "%s: neither an import directory (%s/%s) nor a "
		        "capture dataset with pass '%s' (%s)",
		        in, in, DATASET_CSV, pass ? pass : "sample", path);
	err = dataset_read_dir(dir, out, msg, len);
	if (!err)
		(*out)->kind = DATASET_CAPTURE;
	return err;
}

int dataset_write_csv(const char *dir, const double *theta_deg,
                      const double *phi_deg, const char *const *files, int n,
                      char *msg, size_t len)
{
	char path[PATH_MAX], tmp[PATH_MAX];
	FILE *fp;
	int fd, err = OGM_OK;

	if (fmt_path(path, sizeof(path), msg, len, "%s/%s", dir, DATASET_CSV) ||
	    fmt_path(tmp, sizeof(tmp), msg, len, "%s.tmp.XXXXXX", path))
		return OGM_ERR_INVAL;
	for (int i = 0; i < n; i++)
		if (!files[i][0] || bad_rel(files[i]) ||
		    strpbrk(files[i], "\"\n\r"))
			return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
			                      "bad file name '%s'", files[i]);
	fd = mkostemp(tmp, O_CLOEXEC);
	if (fd < 0)
		return ogm_errmsg_set(msg, len,
		                      errno == ENOENT ? OGM_ERR_NOT_FOUND
		                                      : OGM_ERR_IO,
		                      "%s: %s", path, strerror(errno));
	fchmod(fd, 0644);
	fp = fdopen(fd, "w");
	if (!fp) {
		close(fd);
		unlink(tmp);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM, "out of memory");
	}
	fprintf(fp, "theta_deg,phi_deg,file\n");
	for (int i = 0; i < n; i++) {
		/* %.17g: the angles round-trip exactly */
		if (strchr(files[i], ','))
			fprintf(fp, "%.17g,%.17g,\"%s\"\n", theta_deg[i],
			        phi_deg[i], files[i]);
		else
			fprintf(fp, "%.17g,%.17g,%s\n", theta_deg[i],
			        phi_deg[i], files[i]);
	}
	if (fflush(fp) || (ogm_outdir_durable() && fsync(fileno(fp))))
		err = ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: %s", path,
		                     strerror(errno));
	if (fclose(fp) && !err)
		err = ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: %s", path,
		                     strerror(errno));
	if (!err && rename(tmp, path))
		err = ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: %s", path,
		                     strerror(errno));
	if (err)
		unlink(tmp);
	return err;
}

/* Every file the manifest records in the rows' directory REL must be a
 * row: a row deleted from directions.csv would silently drop a direction. */
static int check_unlisted(const struct dataset *ds, const struct manifest *m,
                          const char *root, const char *rel, char *msg,
                          size_t len)
{
	size_t n = strlen(rel);

	for (int i = 0; i < manifest_count(m); i++) {
		const struct manifest_entry *e = manifest_at(m, i);
		for (int k = 0; k < e->nfiles; k++) {
			const char *p = e->files[k].path;
			int row;
			if (n ? strncmp(p, rel, n) || p[n] != '/' : 0)
				continue;
			p += n ? n + 1 : 0;
			if (strchr(p, '/')) /* deeper: another pass's folder */
				continue;
			row = dataset_find_base(ds, p);
			if (row < 0 || strcmp(ds->rows[row].file, p))
				return ogm_errmsg_set(
				        msg, len, OGM_ERR_CRC,
				        "%s/manifest.json records %s, which "
				        "%s/%s "
				        "does not list (directions.csv "
				        "changed?)",
				        root, e->files[k].path, ds->dir,
				        DATASET_CSV);
		}
	}
	return OGM_OK;
}

/* Copies the manifest's records into the rows; REL is the rows' directory
 * relative to the dataset ROOT ("" for the root itself). */
static int attach_records(struct dataset *ds, const struct manifest *m,
                          const char *root, const char *rel, char *msg,
                          size_t len)
{
	char path[PATH_MAX];

	for (int i = 0; i < ds->n; i++) {
		struct ogm_direction *r = &ds->rows[i];
		const struct manifest_file *f;
		if (fmt_path(path, sizeof(path), msg, len, "%s%s%s", rel,
		             rel[0] ? "/" : "", r->file))
			return OGM_ERR_INVAL;
		if (!(f = manifest_find_file(m, path)))
			return ogm_errmsg_set(
			        msg, len, OGM_ERR_CRC,
			        "%s: not recorded in %s/manifest.json (added "
			        "or renamed after the capture?)",
			        r->path, root);
		r->recorded = 1;
		r->size = f->size;
		memcpy(r->sha256, f->sha256, sizeof(r->sha256));
	}
	return check_unlisted(ds, m, root, rel, msg, len);
}

int dataset_attach_manifest(struct dataset *ds, char *msg, size_t len)
{
	char root[PATH_MAX], rel[PATH_MAX];
	struct manifest *m;
	int err = manifest_read_enclosing(ds->dir[0] ? ds->dir : ".", &m, root,
	                                  sizeof(root), rel, sizeof(rel), msg,
	                                  len);

	if (err || !m)
		return err;
	err = attach_records(ds, m, root, rel, msg, len);
	manifest_free(m);
	return err;
}

int dataset_check(const struct dataset *ds, int i, struct ogm_digest **out,
                  char *msg, size_t len)
{
	const struct ogm_direction *r = dataset_at(ds, i);

	*out = NULL;
	if (!r)
		return ogm_errmsg_set(msg, len, OGM_ERR_RANGE,
		                      "dataset: no row %d", i);
	if (!r->recorded)
		return OGM_OK;
	return ogm_digest_new(r->size, r->sha256, out, msg, len);
}

int dataset_checks_new(const struct dataset *ds, struct ogm_digest ***out,
                       char *msg, size_t len)
{
	struct ogm_digest **v = calloc(ds->n ? (size_t)ds->n : 1, sizeof(*v));
	int err = OGM_OK;

	*out = NULL;
	if (!v)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM, "out of memory");
	for (int i = 0; i < ds->n && !err; i++)
		err = dataset_check(ds, i, &v[i], msg, len);
	if (err) {
		dataset_checks_free(ds, v);
		return err;
	}
	*out = v;
	return OGM_OK;
}

int dataset_checks_finish(const struct dataset *ds, struct ogm_digest **checks,
                          char *msg, size_t len)
{
	for (int i = 0; checks && i < ds->n; i++)
		if (checks[i]) {
			int err = ogm_digest_finish(checks[i], ds->rows[i].path,
			                            msg, len);
			if (err)
				return err;
		}
	return OGM_OK;
}

void dataset_checks_free(const struct dataset *ds, struct ogm_digest **checks)
{
	for (int i = 0; checks && i < ds->n; i++)
		ogm_digest_free(checks[i]);
	free(checks);
}
