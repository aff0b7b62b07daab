/* journal.c - the capture's records: journal, manifest.json, resuming
 *
 * The journal is the durable record (docs/formats.md): one fsync'ed line
 * per finished step, written only after the step's files are in place,
 * each "done" line holding everything the direction's manifest entry
 * holds. manifest.json is rebuilt from it on --resume and rewritten now
 * and then, so kill -9 at any moment loses at most the direction that was
 * in progress.
 */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "acquire/internal.h"
#include "files/manifest.h"
#include "link/ctrl.h" // ctrl_describe, ctrl_get_info
#include "link/session.h"
#include "ogm_err.h"

static void fsync_dir(const char *dir)
{
	int fd = open(dir, O_RDONLY | O_DIRECTORY);

	if (fd >= 0) {
		fsync(fd);
		close(fd);
	}
}

int journal_record(struct cap *c, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vfprintf(c->journal, fmt, ap);
	va_end(ap);
	fputc('\n', c->journal);
	if (fflush(c->journal) != 0 || fsync(fileno(c->journal)) != 0)
		return cap_fail(c, OGM_ERR_IO, "%s/journal: %s", c->dir,
		                strerror(errno));
	return OGM_OK;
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
	char ex[PLAN_MAX_EXPOSURES * 24] = "";
	size_t n = 0;

	for (int i = 0; i < e->nexposures; i++)
		n += (size_t)snprintf(ex + n, sizeof ex - n, " %.9g",
		                      e->exposure_s[i]);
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

/* Back from a journal line; the file must still have its checksum. */
static int entry_parse(const struct cap *c, const char *line,
                       struct manifest_entry *e)
{
	int pos[5], off = 0, nexp;
	long long t0, t1;
	char path[MANIFEST_PATH_LEN], sha[80], full[1400], hex[65];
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
	e->nfiles = 1;
	snprintf(e->files[0].path, sizeof e->files[0].path, "%s", path);
	memcpy(e->files[0].sha256, sha, 65);
	snprintf(full, sizeof full, "%s/%s", c->dir, path);
	if (manifest_sha256_file(full, hex, NULL, 0) || strcmp(hex, sha))
		return OGM_ERR_CRC;
	return OGM_OK;
}

int journal_write_manifest(struct cap *c)
{
	char path[1100], why[512];
	int err;

	snprintf(path, sizeof path, "%s/manifest.json", c->dir);
	err = manifest_write(c->man, path, why, sizeof why);
	if (err)
		cap_fail(c, err, "manifest: %s", why);
	return err;
}

/* One "done" line of a journal being read: mark it done unless it is not
 * ours or damaged (then it is simply redone). */
static void read_done(struct cap *c, const char *line)
{
	struct manifest_entry me;
	char pass[32], why[512];
	double t, ph;

	if (sscanf(line, "done %31s %lf %lf", pass, &t, &ph) != 3)
		return;
	int k = pass_index(pass), i = dir_index(c->p, t, ph);
	if (k < 0 || i < 0 || entry_parse(c, line, &me))
		return;
	c->done[(size_t)k * c->p->ndirs + (size_t)i] = 1;
	if (manifest_put(c->man, &me, why, sizeof why))
		log_warn("journal entry for %s %g %g is invalid: %s", pass, t,
		         ph, why);
}

/* Read the journal of a dataset being resumed. Unknown or torn lines (the
 * last line may be cut by kill -9) are ignored: what they would have
 * recorded is simply redone. */
static int journal_read(struct cap *c)
{
	char path[1100], line[256];
	FILE *f;

	snprintf(path, sizeof path, "%s/journal", c->dir);
	f = fopen(path, "r");
	if (!f)
		return cap_fail(c, OGM_ERR_NOT_FOUND,
		                "%s: %s (not a capture dataset?)", path,
		                strerror(errno));
	if (!fgets(line, sizeof line, f) ||
	    strncmp(line, "ogm-capture-journal 1", 21)) {
		fclose(f);
		return cap_fail(c, OGM_ERR_FORMAT, "%s: not a capture journal",
		                path);
	}
	while (fgets(line, sizeof line, f)) {
		unsigned e;
		size_t n = strlen(line);
		if (!n || line[n - 1] != '\n')
			break; /* torn last line */
		if (!strncmp(line, "done", 4)) {
			read_done(c, line);
		} else if (sscanf(line, "dark %u", &e) == 1) {
			for (unsigned j = 0; j < c->p->nexposures; j++)
				if (c->p->exposure_us[j] == e)
					c->dark_done[j] = 1;
		} else if (!strncmp(line, "normalized", 10)) {
			c->normalized = 1;
		}
	}
	fclose(f);
	return OGM_OK;
}

/* Refuse to overwrite; create the layout; write plan.yaml and the
 * journal header. */
static int create_dataset(struct cap *c)
{
	char path[1100];
	struct stat sb;
	FILE *f;
	int err;

	snprintf(path, sizeof path, "%s/journal", c->dir);
	if (stat(path, &sb) == 0)
		return cap_fail(c, OGM_ERR_EXISTS,
		                "%s is already a capture dataset: use --resume "
		                "%s, or another directory",
		                c->dir, c->dir);
	err = store_mkdir(c->dir, c->why, sizeof c->why);
	for (int i = 0; !err && i < PLAN_PASS_COUNT; i++) {
		if (!(plan_passes_effective(c->p->passes) & (1u << i)))
			continue;
		snprintf(path, sizeof path, "%s/%s%s", c->dir,
		         i == PLAN_PASS_DARK ? "dark" : "hdr/",
		         i == PLAN_PASS_DARK ? "" : plan_pass_name(i));
		err = store_mkdir(path, c->why, sizeof c->why);
	}
	if (err)
		return err;
	snprintf(path, sizeof path, "%s/plan.yaml", c->dir);
	err = plan_save(c->p, path);
	if (err)
		return cap_fail(c, err, "cannot write %s", path);
	snprintf(path, sizeof path, "%s/journal", c->dir);
	f = fopen(path, "w");
	if (!f || fprintf(f, "ogm-capture-journal 1\n") < 0 || fflush(f) ||
	    fsync(fileno(f))) {
		cap_fail(c, OGM_ERR_IO, "cannot write %s: %s", path,
		         strerror(errno));
		if (f)
			fclose(f);
		return OGM_ERR_IO;
	}
	fclose(f);
	fsync_dir(c->dir);
	return OGM_OK;
}

int journal_open(struct cap *c)
{
	char path[1100];
	int err;

	snprintf(path, sizeof path, "%s/manifest.json", c->dir);
	if (c->o->resume && access(path, F_OK) == 0) {
		err = manifest_read(path, &c->man, c->why, sizeof c->why);
		if (err)
			return err;
	} else {
		c->man = manifest_new();
		if (!c->man)
			return OGM_ERR_NOMEM;
	}
	err = c->o->resume ? journal_read(c) : create_dataset(c);
	if (err)
		return err;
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

/* The rig as it was configured for this run. */
static json_t *rig_section(const struct cap *c)
{
	const struct rig *r = &c->s->rig;
	json_t *rig = json_object(), *axes = json_array();

	for (int i = 0; i < OGM_NAXES; i++) {
		const struct rig_axis *a = &r->axis[i];
		json_array_append_new(
		        axes, json_pack("{s:i, s:s, s:b, s:i, s:f, s:f}",
		                        "axis", i, "name", a->name, "enabled",
		                        a->enabled, "steps_per_rev",
		                        (int)a->steps_per_rev, "min_deg",
		                        a->min_deg, "max_deg", a->max_deg));
	}
	json_object_set_new(rig, "axes", axes);
	json_object_set_new(rig, "camera_theta_deg",
	                    json_real(r->camera_theta_deg));
	json_object_set_new(rig, "camera_phi_deg",
	                    json_real(r->camera_phi_deg));
	json_object_set_new(rig, "collision_deg", json_real(r->collision_deg));
	json_object_set_new(rig, "settle_ms", json_integer(r->settle_ms));
	json_object_set_new(rig, "controller",
	                    json_string(ctrl_describe(c->s->ctrl)));
	json_object_set_new(rig, "firmware",
	                    json_string(ctrl_get_info(c->s->ctrl)->fw_version));
	json_object_set_new(rig, "config",
	                    json_string(r->source[0] ? r->source : "built-in"));
	return rig;
}

static json_t *camera_section(const struct cap *c)
{
	json_t *cam = json_object();

	json_object_set_new(cam, "uri", json_string(c->ci.uri));
	json_object_set_new(cam, "name", json_string(c->ci.name));
	json_object_set_new(cam, "driver", json_string(c->ci.driver));
	json_object_set_new(
	        cam, "roi",
	        json_pack("[i, i]", (int)c->p->roi_w, (int)c->p->roi_h));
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

static json_t *plan_section(const struct cap *c)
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
	json_object_set_new(
	        plan, "source",
	        json_string(c->p->source[0] ? c->p->source : "default"));
	json_object_set_new(plan, "directions",
	                    json_integer((json_int_t)c->p->ndirs));
	json_object_set_new(plan, "exposures_s", ex);
	json_object_set_new(plan, "adaptive", json_boolean(c->p->adaptive));
	json_object_set_new(plan, "passes", passes);
	json_object_set_new(plan, "dark_frames",
	                    json_integer(c->p->dark_frames));
	json_object_set_new(plan, "stage_deg", json_real(c->p->stage_deg));
	return plan;
}

void journal_manifest_sections(struct cap *c)
{
	manifest_set(c->man, "rig", rig_section(c), NULL, 0);
	manifest_set(c->man, "camera", camera_section(c), NULL, 0);
	manifest_set(c->man, "plan", plan_section(c), NULL, 0);
	manifest_set(c->man, "sample", json_string(c->p->sample), NULL, 0);
}

void journal_close(struct cap *c)
{
	if (c->journal)
		fclose(c->journal);
	c->journal = NULL;
	manifest_free(c->man);
	c->man = NULL;
}
