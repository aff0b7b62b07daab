/* journal.c - the capture's records: journal, manifest.json, resuming
 *
 * The journal is the durable record (docs/formats.md): one fsync'ed line
 * per finished step, written only after the step's files are in place,
 * each line holding everything the step's manifest entry holds, with the
 * checksums of its files. On --resume manifest.json is rebuilt from the
 * journal alone, and a record counts only while its file still has its
 * checksum, so kill -9 at any moment loses at most the step that was in
 * progress, and a file damaged later is made again.
 */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "acquire/internal.h"
#include "common/text.h" // ogm_text_utf8, ogm_text_terminal
#include "files/manifest.h"
#include "link/ctrl.h" // ctrl_describe, ctrl_get_info
#include "link/session.h"
#include "ogm_err.h"

#define JOURNAL_MAGIC "ogm-capture-journal 1"

static void fsync_dir(const char *dir)
{
	int fd = open(dir, O_RDONLY | O_DIRECTORY);

	if (fd >= 0) {
		fsync(fd);
		close(fd);
	}
}

/* One line; durable: fsync'ed before the step counts as done. */
static int put_line(struct cap *c, int durable, const char *fmt, va_list ap)
{
	vfprintf(c->journal, fmt, ap);
	fputc('\n', c->journal);
	if (fflush(c->journal) != 0 ||
	    (durable && fsync(fileno(c->journal)) != 0))
		return cap_fail(c, OGM_ERR_IO, "%s/journal: %s", c->dir,
		                strerror(errno));
	/* A measurement is on record: the dataset is kept from now on. */
	if (!strncmp(fmt, "dark", 4) || !strncmp(fmt, "done", 4))
		c->recorded = 1;
	return OGM_OK;
}

int journal_record(struct cap *c, const char *fmt, ...)
{
	va_list ap;
	int err;

	va_start(ap, fmt);
	err = put_line(c, 1, fmt, ap);
	va_end(ap);
	return err;
}

static int record_lazy(struct cap *c, const char *fmt, ...)
        __attribute__((format(printf, 2, 3)));

static int record_lazy(struct cap *c, const char *fmt, ...)
{
	va_list ap;
	int err;

	va_start(ap, fmt);
	err = put_line(c, 0, fmt, ap);
	va_end(ap);
	return err;
}

static int pass_index(const char *name)
{
	for (int i = 0; i < PLAN_PASS_COUNT; i++)
		if (!strcmp(name, plan_pass_name(i)))
			return i;
	return -1;
}

static int dir_index(const struct plan *p, double t, double ph)
{
	for (size_t i = 0; i < p->ndirs; i++)
		if (fabs(p->dirs[i].theta_deg - t) < 1e-6 &&
		    fabs(p->dirs[i].phi_deg - ph) < 1e-6)
			return (int)i;
	return -1;
}

/* A finished direction as one journal line: everything its manifest entry
 * holds, so the journal alone rebuilds the manifest after kill -9. */
int journal_entry(struct cap *c, const struct manifest_entry *e)
{
	char ex[PLAN_MAX_EXPOSURES * 24 + MANIFEST_PATH_LEN + 80] = "";
	size_t n = 0;

	for (int i = 0; i < e->nexposures; i++)
		n += (size_t)snprintf(ex + n, sizeof ex - n, " %.9g",
		                      e->exposure_s[i]);
	/* the kept bracket (keep_brackets), after the exposures: a journal
	 * reader of an earlier ogm ignores it */
	if (e->nfiles > 1)
		snprintf(ex + n, sizeof ex - n, " raw %s %s", e->files[1].path,
		         e->files[1].sha256);
	return journal_record(
	        c,
	        "done %s %.6f %.6f %d %d %d %d %d %lld %lld %s %.6f %d "
	        "%.6f %s %s %d%s",
	        e->pass, e->theta_deg, e->phi_deg, (int)e->position_steps[0],
	        (int)e->position_steps[1], (int)e->position_steps[2],
	        (int)e->position_steps[3], (int)e->position_steps[4],
	        (long long)e->rig_time_us_start, (long long)e->rig_time_us_end,
	        e->utc, e->light_polarizer_deg, e->analyzer_in, e->analyzer_deg,
	        e->files[0].path, e->files[0].sha256, e->nexposures, ex);
}

int journal_dark(struct cap *c, unsigned j, const char *sha)
{
	return journal_record(c, "dark %u %s", c->p->exposure_us[j], sha);
}

int journal_reflectance(struct cap *c, int pass, const struct plan_dir *d,
                        const struct manifest_file *f, const char *from,
                        const char *white)
{
	/* Not fsync'ed on its own: a record lost to a crash only means the
	 * file is made again; the next durable record (at the latest
	 * "normalized") syncs it. */
	return record_lazy(c, "reflectance %s %.6f %.6f %s %s %s %s",
	                   plan_pass_name(pass), d->theta_deg, d->phi_deg,
	                   f->path, f->sha256, from, white);
}

/* The kept bracket of a done line (" raw PATH SHA" after the
 * exposures): with keep_brackets a step counts only with its raw file
 * intact, so a resume takes a lost or damaged bracket again. */
static int entry_parse_raw(const struct cap *c, const char *p,
                           struct manifest_entry *e)
{
	char path[MANIFEST_PATH_LEN], sha[80];

	if (!c->p->keep_brackets)
		return OGM_OK;
	if (sscanf(p, " raw %255s %79s", path, sha) != 2 || strlen(sha) != 64)
		return OGM_ERR_FORMAT;
	if (manifest_entry_add_file(e, c->dir, path, NULL, 0) ||
	    strcmp(e->files[1].sha256, sha))
		return OGM_ERR_CRC;
	return OGM_OK;
}

/* Back from a journal line; the file must still have its checksum (its
 * size is taken from it then). */
static int entry_parse(const struct cap *c, const char *line,
                       struct manifest_entry *e)
{
	int pos[5], off = 0, nexp;
	long long t0, t1;
	char path[MANIFEST_PATH_LEN], sha[80];
	const char *p;

	manifest_entry_init(e);
	if (sscanf(line,
	           "done %31s %lf %lf %d %d %d %d %d %lld %lld %31s %lf %d %lf "
	           "%255s %79s %d%n",
	           e->pass, &e->theta_deg, &e->phi_deg, &pos[0], &pos[1],
	           &pos[2], &pos[3], &pos[4], &t0, &t1, e->utc,
	           &e->light_polarizer_deg, &e->analyzer_in, &e->analyzer_deg,
	           path, sha, &nexp, &off) != 17 ||
	    nexp < 1 || nexp > (int)c->p->nexposures || strlen(sha) != 64)
		return OGM_ERR_FORMAT;
	p = line + off;
	for (int i = 0; i < nexp; i++) {
		int k;
		if (sscanf(p, " %lf%n", &e->exposure_s[i], &k) != 1)
			return OGM_ERR_FORMAT;
		p += k;
	}
	e->nexposures = nexp;
	e->has_positions = 1;
	for (int i = 0; i < 5; i++)
		e->position_steps[i] = pos[i];
	e->rig_time_us_start = t0;
	e->rig_time_us_end = t1;
	if (manifest_entry_add_file(e, c->dir, path, NULL, 0) ||
	    strcmp(e->files[0].sha256, sha))
		return OGM_ERR_CRC;
	return entry_parse_raw(c, p, e);
}

int journal_write_manifest(struct cap *c)
{
	char path[CAP_PATH];
	int err;

	snprintf(path, sizeof path, "%s/manifest.json", c->dir);
	err = manifest_write(c->man, path, c->lib, sizeof c->lib);
	if (err)
		cap_fail(c, err, "manifest: %s", c->lib);
	return err;
}

/* One "done" line of a journal being read: mark it done unless it is not
 * ours or its file is damaged (then it is simply redone). A later line of
 * the same direction replaces an earlier one. */
static void read_done(struct cap *c, const char *line)
{
	struct manifest_entry me;
	char pass[32];
	double t, ph;

	if (sscanf(line, "done %31s %lf %lf", pass, &t, &ph) != 3)
		return;
	int k = pass_index(pass), i = dir_index(c->p, t, ph);
	if (k < 0 || i < 0 || entry_parse(c, line, &me))
		return;
	c->done[(size_t)k * c->p->ndirs + (size_t)i] = 1;
	if (manifest_put(c->man, &me, c->lib, sizeof c->lib))
		log_warn("journal entry for %s %g %g is invalid: %s", pass, t,
		         ph, c->lib);
}

/* "dark <us> [<sha256>]" (journals of an earlier ogm have no checksum:
 * their file is checked by reading it). The last line of an exposure
 * counts. */
static void read_dark(struct cap *c, const char *line)
{
	char sha[80] = "";
	unsigned e;

	if (sscanf(line, "dark %u %79s", &e, sha) < 1 ||
	    (sha[0] && strlen(sha) != 64))
		return;
	for (unsigned j = 0; j < c->p->nexposures; j++)
		if (c->p->exposure_us[j] == e) {
			c->dark_done[j] = 1;
			memcpy(c->dark_sha[j], sha, 65);
		}
}

/* "reflectance PASS THETA PHI FILE SHA FROM WHITE": checked against the
 * files and the HDR images when normalizing (reflectance.c). */
static void read_reflectance(struct cap *c, const char *line)
{
	char pass[32], path[MANIFEST_PATH_LEN], sha[80], from[80], white[80];
	double t, ph;

	if (sscanf(line, "reflectance %31s %lf %lf %255s %79s %79s %79s", pass,
	           &t, &ph, path, sha, from, white) != 7 ||
	    strlen(sha) != 64 || strlen(from) != 64 || strlen(white) != 64)
		return;
	int k = pass_index(pass), i = dir_index(c->p, t, ph);
	if (k < 0 || i < 0)
		return;
	struct refl_rec *r = &c->refl[(size_t)k * c->p->ndirs + (size_t)i];
	memcpy(r->sha, sha, 65);
	memcpy(r->from, from, 65);
	memcpy(r->white, white, 65);
}

/* One complete line of the journal being read. */
static void read_line(struct cap *c, const char *line)
{
	if (!strncmp(line, "done ", 5))
		read_done(c, line);
	else if (!strncmp(line, "dark ", 5))
		read_dark(c, line);
	else if (!strncmp(line, "reflectance ", 12))
		read_reflectance(c, line);
	else if (!strncmp(line, "normalized", 10))
		c->normalized = 1;
	else if (!strncmp(line, "created ", 8))
		sscanf(line, "created %31s", c->created);
}

/* Read the journal of a dataset being resumed. Unknown or torn lines (the
 * last line may be cut by kill -9) are ignored: what they would have
 * recorded is simply redone. Lines have no length limit (a done line
 * grows with the bracket). */
static int journal_read(struct cap *c)
{
	char path[CAP_PATH], *line = NULL;
	size_t cap = 0;
	ssize_t n;
	FILE *f;

	snprintf(path, sizeof path, "%s/journal", c->dir);
	f = fopen(path, "r");
	if (!f)
		return cap_fail(c, OGM_ERR_NOT_FOUND,
		                "%s: %s (not a capture dataset?)", path,
		                strerror(errno));
	if (getline(&line, &cap, f) < 0 ||
	    strncmp(line, JOURNAL_MAGIC, strlen(JOURNAL_MAGIC))) {
		free(line);
		fclose(f);
		return cap_fail(c, OGM_ERR_FORMAT, "%s: not a capture journal",
		                path);
	}
	while ((n = getline(&line, &cap, f)) > 0 && line[n - 1] == '\n')
		read_line(c, line);
	free(line);
	fclose(f);
	return OGM_OK;
}

/* plan.yaml must give --resume this very plan back: a name plan_save
 * cannot quote would make the dataset impossible to continue. */
static int check_plan_file(struct cap *c, const char *path)
{
	const struct plan *p = c->p;
	struct plan back;
	int err = plan_load(&back, path);
	int same = !err && !strcmp(back.sample, p->sample) &&
	           !strcmp(back.white, p->white) &&
	           !strcmp(back.camera, p->camera) && back.ndirs == p->ndirs &&
	           back.nexposures == p->nexposures &&
	           back.keep_brackets == p->keep_brackets &&
	           !strcmp(back.owner, p->owner) &&
	           !strcmp(back.comments, p->comments) &&
	           plan_passes_effective(back.passes) ==
	                   plan_passes_effective(p->passes);

	plan_clear(&back);
	if (!same)
		return cap_fail(c, err ? err : OGM_ERR_FORMAT,
		                "%s does not read back as the plan it was "
		                "written from, so --resume could not continue "
		                "this capture",
		                path);
	return OGM_OK;
}

/* plan.yaml, then the journal (under a temporary name, renamed: a journal
 * is complete or absent). Nothing else is in the claimed directory yet. */
static int create_dataset(struct cap *c)
{
	char path[CAP_PATH], tmp[CAP_PATH + 16];
	const char *created =
	        json_string_value(manifest_get(c->man, "created"));
	int err, fd, ok;
	FILE *f;

	snprintf(path, sizeof path, "%s/plan.yaml", c->dir);
	err = plan_save(c->p, path);
	if (err)
		return cap_fail(c, err, "cannot write %s", path);
	err = check_plan_file(c, path);
	if (err)
		return err;
	snprintf(c->created, sizeof c->created, "%s", created ? created : "");
	snprintf(path, sizeof path, "%s/journal", c->dir);
	snprintf(tmp, sizeof tmp, "%s.tmp.XXXXXX", path);
	fd = mkostemp(tmp, O_CLOEXEC);
	f = fd >= 0 ? fdopen(fd, "w") : NULL;
	if (!f && fd >= 0)
		close(fd);
	ok = f && fchmod(fd, 0644) == 0 &&
	     fprintf(f, JOURNAL_MAGIC "\ncreated %s\n", c->created) > 0 &&
	     fflush(f) == 0 && fsync(fd) == 0;
	if (f && fclose(f) != 0)
		ok = 0;
	if (!ok || rename(tmp, path) != 0) {
		cap_fail(c, OGM_ERR_IO, "cannot write %s: %s", path,
		         strerror(errno));
		if (fd >= 0)
			unlink(tmp);
		return OGM_ERR_IO;
	}
	fsync_dir(c->dir);
	return OGM_OK;
}

/* dark/, hdr/<pass>/ and raw/<pass>/ (reflectance/ comes with the normalization); a
 * resume makes again what was deleted. */
static int make_layout(struct cap *c)
{
	unsigned passes = plan_passes_effective(c->p->passes);
	char path[CAP_PATH];
	int err = OGM_OK;

	for (int i = 0; !err && i < PLAN_PASS_COUNT; i++) {
		if (!(passes & (1u << i)))
			continue;
		snprintf(path, sizeof path, "%s/%s%s", c->dir,
		         i == PLAN_PASS_DARK ? "dark" : "hdr/",
		         i == PLAN_PASS_DARK ? "" : plan_pass_name(i));
		err = store_mkdir(path, c->why, sizeof c->why);
		if (!err && i != PLAN_PASS_DARK && c->p->keep_brackets) {
			snprintf(path, sizeof path, "%s/raw/%s", c->dir,
			         plan_pass_name(i));
			err = store_mkdir(path, c->why, sizeof c->why);
		}
	}
	return err;
}

/* A resumed dataset's start time: the journal's, else (a journal of an
 * earlier ogm) the old manifest's if it still reads. */
static void resumed_created(struct cap *c)
{
	char path[CAP_PATH];
	struct manifest *old = NULL;

	if (!c->created[0]) {
		snprintf(path, sizeof path, "%s/manifest.json", c->dir);
		if (access(path, F_OK) == 0 &&
		    manifest_read(path, &old, c->lib, sizeof c->lib))
			log_warn("%s (it is written anew from the journal)",
			         c->lib);
		const char *t =
		        old ? json_string_value(manifest_get(old, "created"))
		            : NULL;
		snprintf(c->created, sizeof c->created, "%s", t ? t : "");
		manifest_free(old);
	}
	if (c->created[0])
		manifest_set(c->man, "created", json_string(c->created), c->lib,
		             sizeof c->lib);
}

int journal_open(struct cap *c)
{
	char path[CAP_PATH];
	int err;

	c->man = manifest_new();
	if (!c->man)
		return OGM_ERR_NOMEM;
	err = c->o->resume ? journal_read(c) : create_dataset(c);
	if (!err)
		err = make_layout(c);
	if (err)
		return err;
	if (c->o->resume)
		resumed_created(c);
	snprintf(path, sizeof path, "%s/journal", c->dir);
	c->journal = fopen(path, "a+");
	if (!c->journal)
		return cap_fail(c, OGM_ERR_IO, "cannot open %s: %s", path,
		                strerror(errno));
	/* kill -9 may have torn the last line: end it, so the next record
	 * starts on a line of its own. */
	if (fseek(c->journal, -1, SEEK_END) == 0 && fgetc(c->journal) != '\n') {
		fseek(c->journal, 0, SEEK_END);
		if (journal_record(c, "torn"))
			cap_warn_why(c); /* the next record says it again */
	}
	fseek(c->journal, 0, SEEK_END); /* read -> write */
	return OGM_OK;
}

/* A string for the manifest. jansson stores only UTF-8 and a string it
 * refuses would be missing from the file without a word, so such a
 * string (a device's name, say) stops the run instead. */
static json_t *text(struct cap *c, const char *what, const char *s)
{
	char shown[256];
	size_t bad = 0;

	if (ogm_text_utf8(s, strlen(s), &bad))
		return json_string(s);
	if (!c->bad_text)
		cap_fail(c, OGM_ERR_INVAL,
		         "%s '%s' is not valid UTF-8 (byte %zu), and "
		         "manifest.json holds only UTF-8 text",
		         what, ogm_text_terminal(shown, sizeof shown, s),
		         bad + 1);
	c->bad_text = 1;
	return json_string("");
}

/* The rig as it was configured for this run. */
static json_t *rig_section(struct cap *c)
{
	const struct rig *r = &c->s->rig;
	json_t *rig = json_object(), *axes = json_array();

	for (int i = 0; i < OGM_NAXES; i++) {
		const struct rig_axis *a = &r->axis[i];
		json_array_append_new(
		        axes,
		        json_pack("{s:i, s:o, s:b, s:i, s:f, s:f}", "axis", i,
		                  "name", text(c, "axis name", a->name),
		                  "enabled", a->enabled, "steps_per_rev",
		                  (int)a->steps_per_rev, "min_deg", a->min_deg,
		                  "max_deg", a->max_deg));
	}
	json_object_set_new(rig, "axes", axes);
	json_object_set_new(rig, "camera_theta_deg",
	                    json_real(r->camera_theta_deg));
	json_object_set_new(rig, "camera_phi_deg",
	                    json_real(r->camera_phi_deg));
	json_object_set_new(rig, "collision_deg", json_real(r->collision_deg));
	json_object_set_new(rig, "settle_ms", json_integer(r->settle_ms));
	json_object_set_new(rig, "controller",
	                    text(c, "controller", ctrl_describe(c->s->ctrl)));
	json_object_set_new(rig, "firmware",
	                    text(c, "controller firmware version",
	                         ctrl_get_info(c->s->ctrl)->fw_version));
	json_object_set_new(
	        rig, "config",
	        text(c, "rig file", r->source[0] ? r->source : "built-in"));
	return rig;
}

/* The plan's camera controls as the camera reports them after the
 * capture set them (what the frames were taken with), by name. */
static json_t *controls_section(struct cap *c)
{
	json_t *o = json_object();

	for (unsigned i = 0; i < c->p->ncontrols; i++) {
		const char *name = c->p->controls[i].name;
		struct camera_control cc;
		const char *v = camera_get_control(c->cam, name, &cc) == OGM_OK
		                        ? cc.value
		                        : c->p->controls[i].value;
		json_object_set_new(o, name, text(c, "camera control", v));
	}
	return o;
}

static json_t *camera_section(struct cap *c)
{
	json_t *cam = json_object();

	json_object_set_new(cam, "uri", text(c, "camera URI", c->ci.uri));
	json_object_set_new(cam, "name", text(c, "camera name", c->ci.name));
	json_object_set_new(cam, "driver",
	                    text(c, "camera driver", c->ci.driver));
	json_object_set_new(
	        cam, "roi",
	        json_pack("[i, i]", (int)c->p->roi_w, (int)c->p->roi_h));
	if (c->p->ncontrols)
		json_object_set_new(cam, "controls", controls_section(c));
	json_object_set_new(
	        cam, "sensor",
	        json_pack("{s:f, s:f, s:f, s:f, s:i, s:b}", "gain_e_per_dn",
	                  c->ci.sensor.gain_e_per_dn, "read_noise_dn",
	                  c->ci.sensor.read_noise_dn, "black_level_dn",
	                  c->ci.sensor.black_level_dn, "white_level_dn",
	                  c->ci.sensor.white_level_dn, "bit_depth",
	                  (int)c->ci.sensor.bit_depth, "measured",
	                  c->ci.sensor.measured));
	return cam;
}

static json_t *plan_section(struct cap *c)
{
	json_t *plan = json_object();
	json_t *ex = json_array(), *passes = json_array();

	for (unsigned i = 0; i < c->p->nexposures; i++)
		json_array_append_new(ex,
		                      json_real(c->p->exposure_us[i] / 1e6));
	for (int i = 0; i < PLAN_PASS_COUNT; i++)
		if (plan_passes_effective(c->p->passes) & (1u << i))
			json_array_append_new(passes,
			                      json_string(plan_pass_name(i)));
	json_object_set_new(plan, "file", json_string("plan.yaml"));
	json_object_set_new(plan, "source",
	                    text(c, "plan file",
	                         c->p->source[0] ? c->p->source : "default"));
	json_object_set_new(plan, "directions",
	                    json_integer((json_int_t)c->p->ndirs));
	json_object_set_new(plan, "exposures_s", ex);
	json_object_set_new(plan, "adaptive", json_boolean(c->p->adaptive));
	json_object_set_new(plan, "passes", passes);
	json_object_set_new(plan, "dark_frames",
	                    json_integer(c->p->dark_frames));
	json_object_set_new(plan, "stage_deg", json_real(c->p->stage_deg));
	json_object_set_new(plan, "keep_brackets",
	                    json_boolean(c->p->keep_brackets));
	return plan;
}

int journal_manifest_sections(struct cap *c)
{
	c->bad_text = 0;
	manifest_set(c->man, "rig", rig_section(c), c->lib, sizeof c->lib);
	manifest_set(c->man, "camera", camera_section(c), c->lib,
	             sizeof c->lib);
	manifest_set(c->man, "plan", plan_section(c), c->lib, sizeof c->lib);
	manifest_set(c->man, "sample", text(c, "sample name", c->p->sample),
	             c->lib, sizeof c->lib);
	return c->bad_text ? OGM_ERR_INVAL : OGM_OK;
}

void journal_close(struct cap *c)
{
	if (c->journal)
		fclose(c->journal);
	c->journal = NULL;
	manifest_free(c->man);
	c->man = NULL;
}
