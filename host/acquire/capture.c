/* capture.c - `ogm capture`: plan -> dataset, resumable, fault-tolerant */
#include "acquire/capture.h"

#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "camera/camera.h"
#include "link/clock.h"
#include "link/ctrl.h"
#include "files/dataset.h"
#include "common/exr.h"
#include "radiometry/hdr.h"
#include "util/log.h"
#include "files/manifest.h"
#include "radiometry/normalize.h"
#include "ogm_err.h"
#include "link/rigmove.h" // rigmove_home_all
#include "link/session.h"
#include "link/simlink.h"
#include "common/version.h"

#define RETAKES_MAX 3  /* per exposure, for dropped or wrong frames */
#define ATTEMPTS_MAX 4 /* per direction, for link and controller faults */
#define RECONNECT_US 30000000ull /* rig time a link may stay down */
#define MANIFEST_EVERY 64        /* directions between manifest writes */

/* Physical configuration the operator sets by hand. */
enum plate { PLATE_UNKNOWN, PLATE_SAMPLE, PLATE_WHITE };

struct cap {
	struct session *s;
	struct plan *p;
	const struct capture_opts *o;
	struct capture_stats *st;
	struct camera *cam;
	struct camera_info ci;
	struct hdr_params hp;
	char dir[1024];
	struct ogm_manifest *man;
	FILE *journal;
	/* journal contents (what is done) */
	unsigned char *done; /* [pass * ndirs + i] */
	int dark_done[PLAN_MAX_EXPOSURES];
	int normalized;
	float *dark[PLAN_MAX_EXPOSURES]; /* mean dark frame, DN */
	enum plate plate;
	int analyzer;   /* -1 unknown, 0 out, 1 in */
	size_t dir_now; /* index into plan dirs being measured */
	size_t npix;    /* roi_w * roi_h */
	/* progress */
	unsigned total, finished;
	uint64_t t0_us;
	int bar;
	int pass_now;
	unsigned since_manifest; /* directions since manifest.json */
};

static volatile sig_atomic_t interrupted;

static void on_sigint(int sig)
{
	(void)sig;
	interrupted = 1;
}

/* ---- files ----------------------------------------------------------- */

static int mkdir_p(const char *path)
{
	char buf[1100];
	size_t n = strlen(path);

	if (n >= sizeof buf)
		return OGM_ERR_INVAL;
	memcpy(buf, path, n + 1);
	for (size_t i = 1; i <= n; i++) {
		if (buf[i] != '/' && buf[i] != 0)
			continue;
		char c = buf[i];
		buf[i] = 0;
		if (mkdir(buf, 0777) != 0 && errno != EEXIST) {
			log_error("cannot create %s: %s", buf, strerror(errno));
			return OGM_ERR_IO;
		}
		buf[i] = c;
	}
	return OGM_OK;
}

static void fsync_dir(const char *dir)
{
	int fd = open(dir, O_RDONLY | O_DIRECTORY);

	if (fd >= 0) {
		fsync(fd);
		close(fd);
	}
}

/* Append one journal record and make it durable. */
static int journal(struct cap *c, const char *fmt, ...)
        __attribute__((format(printf, 2, 3)));
static int journal(struct cap *c, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vfprintf(c->journal, fmt, ap);
	va_end(ap);
	fputc('\n', c->journal);
	if (fflush(c->journal) != 0 || fsync(fileno(c->journal)) != 0) {
		log_error("%s/journal: %s", c->dir, strerror(errno));
		return OGM_ERR_IO;
	}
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
static int journal_entry(struct cap *c, const struct ogm_manifest_entry *e)
{
	char ex[PLAN_MAX_EXPOSURES * 24] = "";
	size_t n = 0;

	for (int i = 0; i < e->nexposures; i++)
		n += (size_t)snprintf(ex + n, sizeof ex - n, " %.9g",
		                      e->exposure_s[i]);
	return journal(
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
                       struct ogm_manifest_entry *e)
{
	int pos[5], off = 0, nexp;
	long long t0, t1;
	char path[OGM_MANIFEST_PATH_LEN], sha[80], full[1400], hex[65];
	const char *p;

	ogm_manifest_entry_init(e);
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
	if (ogm_manifest_sha256_file(full, hex) || strcmp(hex, sha))
		return OGM_ERR_CRC;
	return OGM_OK;
}

static int write_manifest(struct cap *c)
{
	char path[1100];
	int err;

	snprintf(path, sizeof path, "%s/manifest.json", c->dir);
	err = ogm_manifest_write(c->man, path);
	if (err)
		log_error("manifest: %s", ogm_manifest_errmsg());
	return err;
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
	if (!f) {
		log_error("%s: %s (not a capture dataset?)", path,
		          strerror(errno));
		return OGM_ERR_NOT_FOUND;
	}
	if (!fgets(line, sizeof line, f) ||
	    strncmp(line, "ogm-capture-journal 1", 21)) {
		log_error("%s: not a capture journal", path);
		fclose(f);
		return OGM_ERR_FORMAT;
	}
	while (fgets(line, sizeof line, f)) {
		char pass[32];
		double t, ph;
		unsigned e;
		size_t n = strlen(line);
		if (!n || line[n - 1] != '\n')
			break; /* torn last line */
		if (sscanf(line, "done %31s %lf %lf", pass, &t, &ph) == 3) {
			int k = pass_index(pass), i = dir_index(c->p, t, ph);
			struct ogm_manifest_entry me;
			if (k < 0 || i < 0 || entry_parse(c, line, &me))
				continue; /* not ours or damaged: redo it */
			c->done[(size_t)k * c->p->ndirs + (size_t)i] = 1;
			if (ogm_manifest_put(c->man, &me))
				log_warn("journal entry for %s %g %g is "
				         "invalid: %s",
				         pass, t, ph, ogm_manifest_errmsg());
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

static void dir_file(char *buf, size_t cap, const struct plan_dir *d)
{
	ogm_dataset_filename(buf, cap, d->theta_deg, d->phi_deg);
}

/* ---- progress ---------------------------------------------------------- */

static void progress(struct cap *c, const char *what)
{
	uint64_t now = clock_now_us(c->s->clk);
	double done_s = (now - c->t0_us) / 1e6;
	unsigned n = c->finished, total = c->total;
	double eta = n ? done_s / n * (total - n) : 0;
	char eta_s[32];

	snprintf(eta_s, sizeof eta_s, "%u:%02u:%02u", (unsigned)(eta / 3600),
	         (unsigned)fmod(eta / 60, 60), (unsigned)fmod(eta, 60));
	if (c->bar) {
		int w = 30, k = total ? (int)((double)n * w / total) : w;
		char line[200];
		snprintf(line, sizeof line,
		         "[%.*s%*s] %u/%u %-24s ETA %s (rig time)", k,
		         "##############################", w - k, "", n, total,
		         what, eta_s);
		log_status(line);
	} else {
		log_info("%u/%u %s, ETA %s rig time", n, total, what, eta_s);
	}
}

static void progress_end(struct cap *c)
{
	if (c->bar)
		log_status(NULL);
}

/* ---- rig state --------------------------------------------------------- */

/* Bring the physical configuration the pass needs: sample or white plate,
 * analyzer in or out. A person does it on a real rig (we wait for Enter
 * unless --yes); with ogm-sim the endpoint does it. */
static int manual_step(struct cap *c, enum plate plate, int analyzer)
{
	const char *name = plate == PLATE_WHITE ? c->p->white : c->p->sample;
	char text[256] = "";
	int err;

	if (plate == c->plate && analyzer == c->analyzer)
		return OGM_OK;
	if (plate != c->plate)
		snprintf(text, sizeof text, "put the %s '%s' on the stage",
		         plate == PLATE_WHITE ? "white plate" : "sample", name);
	if (analyzer != c->analyzer)
		snprintf(text + strlen(text), sizeof text - strlen(text),
		         "%s%s the camera polarizer (analyzer)",
		         text[0] ? ", " : "", analyzer ? "insert" : "remove");
	if (c->bar)
		fputc('\n', stderr);
	log_info("manual step: %s", text);
	if (!c->o->yes) {
		if (!isatty(STDIN_FILENO)) {
			log_error("manual step needed (%s) but stdin is not a "
			          "terminal: run with --yes for unattended "
			          "runs",
			          text);
			return OGM_ERR_STATE;
		}
		fprintf(stderr, "ogm: %s, then press Enter (Ctrl-C stops) ",
		        text);
		/* Wait with the link alive: the dead-man timer must not
		 * fire while the operator works. */
		for (;;) {
			err = ctrl_wait_fd(c->s->ctrl, STDIN_FILENO,
			                   clock_now_us(c->s->clk) + 1000000);
			if (err == 1)
				break;
			if (err < 0 && err != OGM_ERR_INTERRUPTED)
				return err;
			if (interrupted)
				return OGM_ERR_INTERRUPTED;
		}
		char line[256];
		if (!fgets(line, sizeof line, stdin))
			return OGM_ERR_INTERRUPTED;
	}
	if (c->s->sim) {
		/* The simulated operator. */
		if (plate != c->plate) {
			err = simlink_set_sample(c->s->sim, name, text,
			                         sizeof text);
			if (err) {
				log_error("simulator refused sample '%s': %s",
				          name,
				          text[0] ? text : ogm_strerror(err));
				return err;
			}
		}
		if (analyzer != c->analyzer) {
			err = simlink_set_analyzer(
			        c->s->sim, analyzer,
			        (int32_t)lround(c->p->analyzer_deg * 1000));
			if (err)
				return err;
		}
	}
	c->plate = plate;
	c->analyzer = analyzer;
	return OGM_OK;
}

static int pass_polarizer_mdeg(const struct cap *c, int pass)
{
	double a = c->p->analyzer_deg;

	if (pass == PLAN_PASS_CROSSED || pass == PLAN_PASS_WHITE_CROSSED)
		a += c->p->crossed_deg;
	else
		a += c->p->parallel_deg;
	return (int)lround(a * 1000);
}

/* Home, polarizer and shutter for the pass (also after a recovery). */
static int prepare_pass(struct cap *c, int pass)
{
	int err = ctrl_polarizer(c->s->ctrl, pass_polarizer_mdeg(c, pass));

	if (err) {
		log_error("polarizer: %s", ogm_strerror(err));
		return err;
	}
	err = ctrl_shutter(c->s->ctrl, pass != PLAN_PASS_DARK);
	if (err)
		log_error("shutter: %s", ogm_strerror(err));
	return err;
}

/* After a fault: get the rig back to a known state, or say why not. */
static int recover(struct cap *c, int err, int pass)
{
	const struct ogm_msg *f = ctrl_last_fault(c->s->ctrl);
	int reset = 0;

	switch (err) {
	case OGM_ERR_INTERRUPTED:
		return err;
	case OGM_ERR_FAULT: {
		int r = f->id ? f->u.fault.reason : OGM_FAULT_NONE;
		if (r != OGM_FAULT_DEADMAN && r != OGM_FAULT_WATCHDOG &&
		    r != OGM_FAULT_LIMIT && r != OGM_FAULT_TIMER_PAST) {
			log_error("controller fault '%s' needs the operator: "
			          "stopping",
			          ogm_fault_name(r));
			return err;
		}
		log_warn("controller fault '%s': clearing it, homing again "
		         "and redoing the direction",
		         ogm_fault_name(r));
		err = ctrl_prepare(c->s->ctrl, &reset);
		break;
	}
	case OGM_ERR_DISCONNECTED:
	case OGM_ERR_TIMEOUT:
		log_warn("controller link problem (%s): reconnecting and "
		         "redoing the direction",
		         ogm_strerror(err));
		err = ctrl_reconnect(c->s->ctrl, RECONNECT_US, &reset);
		c->st->reconnects++;
		break;
	case OGM_ERR_NOT_HOMED:
	case OGM_ERR_STATE:
	case OGM_ERR_SHUTTER:
	case OGM_ERR_NOT_SETTLED:
	case OGM_ERR_BUSY:
	case OGM_ERR_DROPPED:
		/* The controller is not where we left it: a reset (shutter
		 * closed, homing lost) shows up like this. Look and repair;
		 * a shutter that really fails shows in prepare_pass. */
		log_warn("controller refused (%s): checking it and redoing "
		         "the direction",
		         ogm_strerror(err));
		err = ctrl_prepare(c->s->ctrl, &reset);
		break;
	default:
		return err;
	}
	if (err)
		return err;
	if (reset) {
		log_warn("the controller lost its homing (reset or fault): "
		         "homing again");
		char msg[256];
		err = rigmove_home_all(c->s, msg, sizeof msg);
		if (err && msg[0])
			log_error("%s", msg);
		c->st->rehomes++;
		if (err)
			return err;
	}
	return prepare_pass(c, pass);
}

/* ---- exposures ----------------------------------------------------------- */

/* The camera sequence number of an exposure is a function of what it is
 * (pass, direction or dark frame index, exposure index; the metering shot
 * is index PLAN_MAX_EXPOSURES) and of the retake, never of how the run
 * went: a resumed capture asks for the same frames as an uninterrupted
 * one, and a simulator that seeds its noise by sequence number renders
 * them identically. */
static uint32_t exposure_slot(int pass, size_t dir, unsigned exp)
{
	return ((uint32_t)pass * (uint32_t)PLAN_MAX_DIRECTIONS +
	        (uint32_t)dir) *
	               (PLAN_MAX_EXPOSURES + 1) +
	       exp;
}

/* One triggered exposure; frames that are lost, late or wrong are
 * retaken. OGM_ERR_DROPPED after RETAKES_MAX; controller errors as is. */
/* The HDR merge needs linear sensor data (hdr.h). A camera that delivers
 * processed codes (RGB24/YUYV, the sim's 8-bit mode) would be merged as if
 * linear and give wrong radiance without a word: refuse it instead. */
static int check_linear(struct cap *c, struct camera_frame *fr)
{
	if (fr->encoding == CAMERA_ENC_LINEAR)
		return OGM_OK;
	log_error("camera %s delivers non-linear %u-bit codes, but the "
	          "capture's HDR merge needs linear raw data: choose a raw "
	          "format, or record the brackets with `ogm merge --response` "
	          "after `ogm calibrate` (capture does not merge through a "
	          "response curve)",
	          c->p->camera, fr->bit_depth);
	camera_frame_clear(fr);
	return OGM_ERR_NOT_SUPPORTED;
}

/* A camera without a trigger input (generic V4L2, libcamera): the host
 * sets the exposure and captures; the controller only has to hold the
 * axes still (the move was waited for) and the shutter where it is. */
static int expose_software(struct cap *c, uint32_t exp_us,
                           struct camera_frame *fr)
{
	for (int take = 0; take <= RETAKES_MAX; take++) {
		uint32_t actual = exp_us;
		int err = camera_set_exposure(c->cam, exp_us, &actual);
		if (err) {
			log_error("camera: exposure %u us: %s", exp_us,
			          ogm_strerror(err));
			return err;
		}
		/* Keep the dead-man quiet while the camera works. */
		err = ctrl_service(c->s->ctrl);
		if (err)
			return err;
		err = camera_capture(c->cam, fr);
		if (err == OGM_ERR_INTERRUPTED)
			return err;
		if (err) {
			log_warn("frame (%.4g s) %s: retaking", exp_us / 1e6,
			         ogm_strerror(err));
			c->st->retakes++;
			continue;
		}
		if (check_linear(c, fr))
			return OGM_ERR_NOT_SUPPORTED;
		if (fr->width != c->p->roi_w || fr->height != c->p->roi_h ||
		    fr->channels != 3) {
			log_warn("frame is %ux%ux%u, not %ux%ux3: retaking",
			         fr->width, fr->height, fr->channels,
			         c->p->roi_w, c->p->roi_h);
			camera_frame_clear(fr);
			c->st->retakes++;
			continue;
		}
		c->st->frames++;
		c->st->exposure_s += fr->exposure_us / 1e6;
		return OGM_OK;
	}
	log_error("camera: %d frames in a row lost or wrong at %.4g s",
	          RETAKES_MAX + 1, exp_us / 1e6);
	return OGM_ERR_DROPPED;
}

static int expose(struct cap *c, uint32_t exp_us, int dark, uint32_t slot,
                  struct camera_frame *fr)
{
	struct ctrl *ct = c->s->ctrl;
	uint8_t mode = c->p->trigger_level ? OGM_TRIG_LEVEL : OGM_TRIG_PULSE;

	if (!c->ci.has_hw_trigger)
		return expose_software(c, exp_us, fr);

	for (int take = 0; take <= RETAKES_MAX; take++) {
		struct camera_arming arm = {
		        .seq = slot * (RETAKES_MAX + 1) + (uint32_t)take + 1,
		        .exposure_us = exp_us,
		        .mode = c->p->trigger_level ? CAMERA_TRIGGER_LEVEL
		                                    : CAMERA_TRIGGER_PULSE};
		struct ogm_msg done;
		uint64_t until;
		int err;
		if (interrupted)
			return OGM_ERR_INTERRUPTED;
		err = camera_arm(c->cam, &arm);
		if (err) {
			log_error("camera: cannot arm: %s", ogm_strerror(err));
			return err;
		}
		err = ctrl_trigger(ct, arm.seq, mode, exp_us, dark);
		/* A lost result (noisy link) is no refusal: trigger_done or
		 * the frame will tell. */
		if (err && err != OGM_ERR_TIMEOUT && err != OGM_ERR_DROPPED)
			return err;
		/* trigger_done comes exp_us after the trigger fired. It is an
		 * event, not retransmitted: if it is lost, the frame (which
		 * carries the trigger times too) still settles the matter. */
		until = clock_now_us(c->s->clk) + exp_us + 2000000ull;
		do {
			err = ctrl_wait_event(ct, OGM_MSG_ID_trigger_done,
			                      &done, until);
		} while (!err && done.u.trigger_done.token != arm.seq);
		if (err == OGM_ERR_TIMEOUT)
			log_debug("no trigger_done for exposure %u", arm.seq);
		else if (err)
			return err;
		/* The frame: older ones (late deliveries) are thrown away. */
		until = clock_now_us(c->s->clk) +
		        (uint64_t)camera_frame_timeout_us(c->cam, 0);
		for (;;) {
			int64_t left =
			        (int64_t)(until - clock_now_us(c->s->clk));
			err = camera_wait_frame(c->cam, left > 0 ? left : 0,
			                        fr);
			if (err || fr->seq == arm.seq)
				break;
			log_debug("late frame %u discarded", fr->seq);
			camera_frame_clear(fr);
		}
		if (err == OGM_ERR_INTERRUPTED)
			return err;
		if (err) {
			log_warn("frame %u (%.4g s) %s: retaking", arm.seq,
			         exp_us / 1e6,
			         err == OGM_ERR_TIMEOUT ? "never came"
			                                : ogm_strerror(err));
			c->st->retakes++;
			continue;
		}
		if (check_linear(c, fr))
			return OGM_ERR_NOT_SUPPORTED;
		if (fr->width != c->p->roi_w || fr->height != c->p->roi_h ||
		    fr->channels != 3) {
			log_warn("frame %u is %ux%ux%u, not %ux%ux3: retaking",
			         arm.seq, fr->width, fr->height, fr->channels,
			         c->p->roi_w, c->p->roi_h);
			camera_frame_clear(fr);
			c->st->retakes++;
			continue;
		}
		if (fr->exposure_reported &&
		    fabs((double)fr->exposure_us - exp_us) >
		            fmax(2.0, exp_us * 0.01)) {
			log_warn("frame %u exposed %u us instead of %u: "
			         "retaking",
			         arm.seq, fr->exposure_us, exp_us);
			camera_frame_clear(fr);
			c->st->retakes++;
			continue;
		}
		c->st->frames++;
		c->st->exposure_s += exp_us / 1e6;
		return OGM_OK;
	}
	log_error("camera: %d frames in a row lost or wrong at %.4g s",
	          RETAKES_MAX + 1, exp_us / 1e6);
	return OGM_ERR_DROPPED;
}

/* ---- darks --------------------------------------------------------------- */

static int write_planes(const char *path, const float *inter, unsigned nch,
                        uint32_t w, uint32_t h, const uint8_t *mask,
                        double theta, double phi, const char *units,
                        struct ogm_exr **keep)
{
	static const char *const rgbm[] = {"R", "G", "B", "mask"};
	struct ogm_exr *img = ogm_exr_new((int)w, (int)h, rgbm, mask ? 4 : 3);
	size_t n = (size_t)w * h;
	int err;

	if (!img)
		return OGM_ERR_NOMEM;
	for (unsigned ch = 0; ch < 3; ch++) {
		float *pl = ogm_exr_plane(img, rgbm[ch]);
		for (size_t i = 0; i < n; i++)
			pl[i] = inter[i * nch + (nch == 3 ? ch : 0)];
	}
	if (mask) {
		float *pl = ogm_exr_plane(img, "mask");
		for (size_t i = 0; i < n; i++)
			pl[i] = mask[i];
	}
	err = ogm_exr_set_standard(img, theta, phi, units);
	if (!err && keep) {
		*keep = img;
		return OGM_OK;
	}
	if (!err)
		err = ogm_exr_write(img, path);
	if (err)
		log_error("%s", ogm_exr_errmsg());
	ogm_exr_free(img);
	return err;
}

static int load_dark(struct cap *c, unsigned j)
{
	char path[1100];
	struct ogm_exr *img;
	static const char *const rgb[] = {"R", "G", "B"};
	int err;

	snprintf(path, sizeof path, "%s/dark/e%u.exr", c->dir,
	         c->p->exposure_us[j]);
	err = ogm_exr_read(path, &img);
	if (!err)
		err = ogm_exr_check_layout(img, path, (int)c->p->roi_w,
		                           (int)c->p->roi_h, rgb, 3);
	if (err) {
		log_error("%s", ogm_exr_errmsg());
		return err;
	}
	c->dark[j] = malloc(c->npix * 3 * sizeof(float));
	if (!c->dark[j]) {
		ogm_exr_free(img);
		return OGM_ERR_NOMEM;
	}
	for (unsigned ch = 0; ch < 3; ch++) {
		const float *pl = ogm_exr_plane_const(img, rgb[ch]);
		for (size_t i = 0; i < c->npix; i++)
			c->dark[j][i * 3 + ch] = pl[i];
	}
	ogm_exr_free(img);
	return OGM_OK;
}

static int take_dark(struct cap *c, unsigned j)
{
	uint32_t e = c->p->exposure_us[j];
	char path[1100];
	double *acc = calloc(c->npix * 3, sizeof *acc);
	int err = OGM_OK;

	if (!acc)
		return OGM_ERR_NOMEM;
	for (unsigned k = 0; k < c->p->dark_frames && !err; k++) {
		struct camera_frame fr = {0};
		for (int attempt = 1;; attempt++) {
			err = expose(c, e, 1, exposure_slot(0, k, j), &fr);
			if (!err || attempt == ATTEMPTS_MAX)
				break;
			err = recover(c, err, PLAN_PASS_DARK);
			if (err)
				break;
		}
		if (err)
			break;
		for (size_t i = 0; i < c->npix * 3; i++)
			acc[i] += fr.data[i];
		camera_frame_clear(&fr);
	}
	if (!err) {
		c->dark[j] = malloc(c->npix * 3 * sizeof(float));
		if (!c->dark[j])
			err = OGM_ERR_NOMEM;
	}
	if (!err) {
		for (size_t i = 0; i < c->npix * 3; i++)
			c->dark[j][i] = (float)(acc[i] / c->p->dark_frames);
		snprintf(path, sizeof path, "%s/dark/e%u.exr", c->dir, e);
		err = write_planes(path, c->dark[j], 3, c->p->roi_w,
		                   c->p->roi_h, NULL, 0, 0, "DN", NULL);
	}
	free(acc);
	if (!err)
		err = journal(c, "dark %u", e);
	return err;
}

/* ---- one direction ------------------------------------------------------- */

struct bracket {
	struct camera_frame fr[PLAN_MAX_EXPOSURES];
	unsigned n;
	unsigned idx[PLAN_MAX_EXPOSURES]; /* exposure index of each frame */
	struct ogm_msg_move_done pos;
	uint64_t t_start, t_end;
	char utc[32];
};

static void bracket_clear(struct bracket *b)
{
	for (unsigned i = 0; i < b->n; i++)
		camera_frame_clear(&b->fr[i]);
	b->n = 0;
}

/* Which exposures a direction needs (adaptive bracketing), from a fast
 * metering shot. What the measurement needs is each pixel's colour to the
 * target SNR, not each channel's: the paper's samples are primary-coloured
 * (red: 0.90, 0.12, 0.004), and asking the near-black blue of a red sample
 * for SNR 100 on its own signal needs 200x the red's exposure and keeps
 * the 15 s shot in every direction. So channel c of a pixel is good
 * enough at an exposure when it does not saturate and its noise (shot +
 * read, in DN/s) is
 *     sigma_c <= max(rate_c, floor * rate_max) / target_snr,
 * rate_max the pixel's brightest channel, floor the plan's
 * adaptive.floor (default 1: every channel known to 1/target_snr of the
 * pixel's brightness; 0: each channel on its own signal, the strict
 * rule). The floor is relative to the pixel and not to the white plate
 * because the white passes run after the sample's (one plate swap), so
 * the white is not known when the sample is metered.
 *
 * Each channel of each pixel accepts the exposures from the shortest one
 * that is good enough to the longest one that does not saturate (noise
 * falls with the exposure time, so that is an interval of the sorted
 * list); where none is good enough only the longest unsaturated, where
 * even the metering shot saturates only the shortest. The bracket is the
 * subset of least total time holding one exposure of every interval
 * (weighted interval stabbing, a DP over the sorted list): exposures
 * that are only saturated or dominated by a longer one never enter it. */
static void stab_intervals(const unsigned char iv[][PLAN_MAX_EXPOSURES],
                           const double *t, unsigned n, unsigned *pick)
{
	double f[PLAN_MAX_EXPOSURES];
	int from[PLAN_MAX_EXPOSURES], end = -1;
	double best = INFINITY;

	/* f[i]: least time of a set whose longest member is i and that
	 * stabs every interval ending before i; from[i] its previous member
	 * (-1: none). k can precede i when no interval lies strictly
	 * between them. */
	for (unsigned i = 0; i < n; i++) {
		f[i] = INFINITY;
		from[i] = -1;
		for (int k = (int)i - 1; k >= -1; k--) {
			int gap = 0;
			for (unsigned lo = (unsigned)(k + 1); lo < i && !gap;
			     lo++)
				for (unsigned hi = lo; hi < i && !gap; hi++)
					gap = iv[lo][hi];
			if (gap)
				break; /* and for every smaller k too */
			double v = (k < 0 ? 0 : f[k]) + t[i];
			if (v < f[i]) {
				f[i] = v;
				from[i] = k;
			}
		}
	}
	for (unsigned i = 0; i < n; i++) {
		int gap = 0;
		for (unsigned lo = i + 1; lo < n && !gap; lo++)
			for (unsigned hi = lo; hi < n && !gap; hi++)
				gap = iv[lo][hi];
		if (!gap && f[i] < best) {
			best = f[i];
			end = (int)i;
		}
	}
	for (unsigned i = 0; i < n; i++)
		pick[i] = 0;
	for (int i = end; i >= 0; i = from[i])
		pick[i] = 1;
}

static int choose_exposures(struct cap *c, unsigned *use)
{
	const struct camera_sensor *se = &c->hp.sensor;
	struct camera_frame fr = {0};
	double white = se->white_level_dn, black = se->black_level_dn;
	double lim = black + (white - black) * 0.9, g = se->gain_e_per_dn;
	double rn = se->read_noise_dn, tm = c->p->metering_us / 1e6;
	unsigned n = c->p->nexposures, ord[PLAN_MAX_EXPOSURES];
	unsigned pick[PLAN_MAX_EXPOSURES];
	double t[PLAN_MAX_EXPOSURES];
	unsigned char iv[PLAN_MAX_EXPOSURES][PLAN_MAX_EXPOSURES] = {{0}};
	int err = expose(
	        c, c->p->metering_us, 0,
	        exposure_slot(c->pass_now, c->dir_now, PLAN_MAX_EXPOSURES),
	        &fr);

	if (err)
		return err;
	/* ord: the plan's exposures by time (insertion sort, n <= 16). */
	for (unsigned j = 0; j < n; j++) {
		unsigned i = j;
		for (; i > 0 &&
		       c->p->exposure_us[ord[i - 1]] > c->p->exposure_us[j];
		     i--)
			ord[i] = ord[i - 1];
		ord[i] = j;
	}
	for (unsigned i = 0; i < n; i++)
		t[i] = c->p->exposure_us[ord[i]] / 1e6;
	for (size_t px = 0; px < c->npix; px++) {
		double rmax = 0;
		/* A channel saturated in the metering shot is at least this
		 * bright: a lower bound keeps the floor conservative. */
		for (int k = 0; k < 3; k++) {
			double r = (fr.data[px * 3 + (size_t)k] - black) / tm;
			if (r > rmax)
				rmax = r;
		}
		for (int k = 0; k < 3; k++) {
			double d = fr.data[px * 3 + (size_t)k];
			double rate = fmax((d - black) / tm, 0);
			double need = fmax(rate, c->p->adaptive_floor * rmax);
			int lo = -1, hi = -1;
			if (d >= lim) { /* brighter than we can meter */
				iv[0][0] = 1;
				continue;
			}
			for (unsigned i = 0; i < n; i++) {
				double s = rate * t[i];
				if (black + s >= lim)
					break; /* this and longer saturate */
				hi = (int)i;
				/* noise of the rate estimate, DN/s */
				double sig = sqrt(s / g + rn * rn) / t[i];
				if (lo < 0 && sig * c->p->target_snr <= need)
					lo = (int)i;
			}
			if (hi < 0)
				lo = hi = 0; /* saturates everywhere */
			else if (lo < 0)
				lo = hi; /* target out of reach */
			iv[lo][hi] = 1;
		}
	}
	camera_frame_clear(&fr);
	stab_intervals((const unsigned char(*)[PLAN_MAX_EXPOSURES])iv, t, n,
	               pick);
	for (unsigned i = 0; i < n; i++)
		use[ord[i]] = pick[i];
	return OGM_OK;
}

static int take_bracket(struct cap *c, struct bracket *b)
{
	unsigned use[PLAN_MAX_EXPOSURES];
	time_t now = time(NULL);
	struct tm tm;
	int err;

	gmtime_r(&now, &tm);
	strftime(b->utc, sizeof b->utc, "%Y-%m-%dT%H:%M:%SZ", &tm);
	b->t_start = clock_now_us(c->s->clk);
	for (unsigned j = 0; j < c->p->nexposures; j++)
		use[j] = 1;
	if (c->p->adaptive) {
		err = choose_exposures(c, use);
		if (err)
			return err;
	}
	for (unsigned j = 0; j < c->p->nexposures; j++) {
		c->st->exposure_fixed_s += c->p->exposure_us[j] / 1e6;
		if (!use[j])
			continue;
		err = expose(c, c->p->exposure_us[j], 0,
		             exposure_slot(c->pass_now, c->dir_now, j),
		             &b->fr[b->n]);
		if (err)
			return err;
		b->idx[b->n++] = j;
	}
	b->t_end = clock_now_us(c->s->clk);
	return OGM_OK;
}

/* Merge and write one direction's HDR image; record it. */
static int store_direction(struct cap *c, int pass, const struct plan_dir *d,
                           struct bracket *b)
{
	struct hdr_frame hf[PLAN_MAX_EXPOSURES];
	struct ogm_manifest_entry e;
	char name[64], rel[300], path[1400], msg[256];
	float *rad = malloc(c->npix * 3 * sizeof(float));
	uint8_t *mask = malloc(c->npix);
	struct ogm_exr *img = NULL;
	float ex[PLAN_MAX_EXPOSURES];
	int err;

	if (!rad || !mask) {
		free(rad);
		free(mask);
		return OGM_ERR_NOMEM;
	}
	for (unsigned i = 0; i < b->n; i++) {
		hf[i].data = b->fr[i].data;
		hf[i].dark = c->dark[b->idx[i]];
		hf[i].dark_frames = c->p->dark_frames;
		hf[i].exposure_s = b->fr[i].exposure_us / 1e6;
		ex[i] = (float)hf[i].exposure_s;
	}
	err = hdr_merge(&c->hp, hf, b->n, c->p->roi_w, c->p->roi_h, 3, rad,
	                mask, NULL, msg, sizeof msg);
	if (err && msg[0])
		log_error("%s", msg);
	dir_file(name, sizeof name, d);
	snprintf(rel, sizeof rel, "hdr/%s/%s", plan_pass_name(pass), name);
	snprintf(path, sizeof path, "%s/%s", c->dir, rel);
	if (!err)
		err = write_planes(path, rad, 3, c->p->roi_w, c->p->roi_h, mask,
		                   d->theta_deg, d->phi_deg, "DN/s", &img);
	if (!err) {
		ogm_exr_set_floatvec(img, "exposures", ex, (int)b->n);
		ogm_exr_set_string(img, "pass", plan_pass_name(pass));
		ogm_exr_set_float(img, "lightPolarizerDeg",
		                  pass_polarizer_mdeg(c, pass) / 1000.0f);
		ogm_exr_set_int(img, "analyzerIn", c->analyzer == 1);
		err = ogm_exr_write(img, path);
		if (err)
			log_error("%s", ogm_exr_errmsg());
	}
	ogm_exr_free(img);
	free(rad);
	free(mask);
	if (err)
		return err;
	ogm_manifest_entry_init(&e);
	snprintf(e.pass, sizeof e.pass, "%s", plan_pass_name(pass));
	e.theta_deg = d->theta_deg;
	e.phi_deg = d->phi_deg;
	e.has_positions = 1;
	memcpy(e.position_steps, b->pos.pos, sizeof e.position_steps);
	e.nexposures = (int)b->n;
	for (unsigned i = 0; i < b->n; i++)
		e.exposure_s[i] = b->fr[i].exposure_us / 1e6;
	e.rig_time_us_start = (int64_t)b->t_start;
	e.rig_time_us_end = (int64_t)b->t_end;
	snprintf(e.utc, sizeof e.utc, "%s", b->utc);
	e.light_polarizer_deg = pass_polarizer_mdeg(c, pass) / 1000.0;
	e.analyzer_in = c->analyzer == 1;
	e.analyzer_deg = c->p->analyzer_deg;
	err = ogm_manifest_entry_add_file(&e, c->dir, rel);
	if (!err)
		err = ogm_manifest_put(c->man, &e);
	if (err) {
		log_error("manifest: %s", ogm_manifest_errmsg());
		return err;
	}
	/* The journal line is the durable record; manifest.json grows with
	 * the capture, so it is rewritten now and then and at pass ends. */
	err = journal_entry(c, &e);
	if (!err && ++c->since_manifest >= MANIFEST_EVERY) {
		c->since_manifest = 0;
		err = write_manifest(c);
	}
	return err;
}

/* Move to a direction after the host's checks (no wait). */
static int start_move(struct cap *c, const struct plan_dir *d)
{
	const struct rig *r = &c->s->rig;
	int32_t pos[OGM_NAXES] = {0};
	struct ogm_msg_result res = {0};
	int err;

	pos[OGM_AXIS_CAMERA] =
	        rig_deg_to_steps(r, OGM_AXIS_CAMERA, r->camera_theta_deg);
	pos[OGM_AXIS_STAGE] =
	        rig_deg_to_steps(r, OGM_AXIS_STAGE, c->p->stage_deg);
	pos[OGM_AXIS_LIGHT_EL] =
	        rig_deg_to_steps(r, OGM_AXIS_LIGHT_EL, d->theta_deg);
	pos[OGM_AXIS_LIGHT_AZ] =
	        rig_deg_to_steps(r, OGM_AXIS_LIGHT_AZ, d->phi_deg);
	err = ctrl_move(c->s->ctrl, 0x0f, pos, &res);
	if (err && err != OGM_ERR_DISCONNECTED && err != OGM_ERR_TIMEOUT)
		log_error("controller refused the move to theta %g phi %g: "
		          "%s (axis %d, detail %d)",
		          d->theta_deg, d->phi_deg, ogm_strerror(err),
		          res.axis == 0xff ? -1 : res.axis, (int)res.detail);
	return err;
}

/* One pass over the ordered directions. */
static int run_pass(struct cap *c, int pass, const size_t *order)
{
	const struct plan *p = c->p;
	struct bracket b = {0};
	size_t k = 0;
	int moving = 0; /* a move to order[k] is under way */
	int err;

	/* Skip what the journal says is done. */
	for (;;) {
		while (k < p->ndirs &&
		       c->done[(size_t)pass * p->ndirs + order[k]])
			k++;
		if (k == p->ndirs)
			return write_manifest(c);
		const struct plan_dir *d = &p->dirs[order[k]];
		char what[64];
		c->dir_now = order[k];
		snprintf(what, sizeof what, "%s t%03.0f p%03.0f",
		         plan_pass_name(pass), d->theta_deg, d->phi_deg);
		progress(c, what);
		err = OGM_OK;
		for (int attempt = 0;; attempt++) {
			if (interrupted)
				return OGM_ERR_INTERRUPTED;
			if (!moving)
				err = start_move(c, d);
			moving = 0;
			if (!err)
				err = ctrl_wait_move(c->s->ctrl, &b.pos);
			if (!err)
				err = take_bracket(c, &b);
			if (!err)
				break;
			bracket_clear(&b);
			if (attempt + 1 >= ATTEMPTS_MAX) {
				log_error("giving up on %s after %d attempts",
				          what, ATTEMPTS_MAX);
				return err;
			}
			err = recover(c, err, pass);
			/* A recovery that itself hit the noise is another
			 * attempt; a fault that needs the operator stops. */
			while (err && attempt + 1 < ATTEMPTS_MAX &&
			       (err == OGM_ERR_TIMEOUT ||
			        err == OGM_ERR_DROPPED || err == OGM_ERR_BUSY ||
			        err == OGM_ERR_DISCONNECTED)) {
				attempt++;
				err = recover(c, err, pass);
			}
			if (err)
				return err;
		}
		/* Overlap: the rig travels while we merge and write. */
		size_t next = k + 1;
		while (next < p->ndirs &&
		       c->done[(size_t)pass * p->ndirs + order[next]])
			next++;
		if (next < p->ndirs && !interrupted &&
		    start_move(c, &p->dirs[order[next]]) == OGM_OK)
			moving = 1;
		err = store_direction(c, pass, d, &b);
		bracket_clear(&b);
		if (err)
			return err;
		c->done[(size_t)pass * p->ndirs + order[k]] = 1;
		c->finished++;
		c->st->directions_done++;
		k = next;
		if (moving && k < p->ndirs) {
			/* The move's refusal or link loss shows in the
			 * wait of the next round. */
		}
	}
}

/* ---- normalization ------------------------------------------------------- */

static int read_hdr(struct cap *c, int pass, const struct plan_dir *d,
                    struct ogm_exr **img)
{
	static const char *const rgbm[] = {"R", "G", "B", "mask"};
	char name[64], path[1400];
	int err;

	dir_file(name, sizeof name, d);
	snprintf(path, sizeof path, "%s/hdr/%s/%s", c->dir,
	         plan_pass_name(pass), name);
	err = ogm_exr_read(path, img);
	if (!err)
		err = ogm_exr_check_layout(*img, path, (int)c->p->roi_w,
		                           (int)c->p->roi_h, rgbm, 4);
	if (err) {
		log_error("%s", ogm_exr_errmsg());
		ogm_exr_free(*img);
		*img = NULL;
	}
	return err;
}

static void interleave(const struct ogm_exr *img, float *out, uint8_t *mask,
                       size_t n)
{
	static const char *const rgb[] = {"R", "G", "B"};
	const float *m = ogm_exr_plane_const(img, "mask");

	for (unsigned ch = 0; ch < 3; ch++) {
		const float *pl = ogm_exr_plane_const(img, rgb[ch]);
		for (size_t i = 0; i < n; i++)
			out[i * 3 + ch] = pl[i];
	}
	for (size_t i = 0; i < n; i++)
		mask[i] = m[i] != 0;
}

static int normalize_pass(struct cap *c, int pass, int white_pass)
{
	const struct plan *p = c->p;
	const char *pname = plan_pass_name(pass);
	struct normalize_params np;
	float *s = malloc(c->npix * 3 * sizeof(float));
	float *w = malloc(c->npix * 3 * sizeof(float));
	float *out = malloc(c->npix * 3 * sizeof(float));
	uint8_t *sm = malloc(c->npix), *wm = malloc(c->npix);
	uint8_t *om = malloc(c->npix);
	double *th = calloc(p->ndirs, sizeof *th);
	double *ph = calloc(p->ndirs, sizeof *ph);
	char **files = calloc(p->ndirs, sizeof *files);
	char dir[1200];
	int err = OGM_OK, nrows = 0;

	snprintf(dir, sizeof dir, "%s/reflectance/%s", c->dir, pname);
	if (!s || !w || !out || !sm || !wm || !om || !th || !ph || !files)
		err = OGM_ERR_NOMEM;
	if (!err)
		err = mkdir_p(dir);
	normalize_params_default(&np);
	for (int i = 0; i < 3; i++)
		np.plate_reflectance[i] = p->plate_reflectance[i];
	np.min_white = 1e-3; /* DN/s: the plate must be lit at all */
	for (size_t i = 0; i < p->ndirs && !err; i++) {
		const struct plan_dir *d = &p->dirs[i];
		struct ogm_exr *si = NULL, *wi = NULL;
		char name[64], path[1400], rel[300], msg[256];
		err = read_hdr(c, pass, d, &si);
		if (!err)
			err = read_hdr(c, white_pass, d, &wi);
		if (!err) {
			interleave(si, s, sm, c->npix);
			interleave(wi, w, wm, c->npix);
			err = normalize_reflectance(&np, s, w, NULL, sm, wm,
			                            c->npix, 3, out, om, NULL,
			                            msg, sizeof msg);
			if (err && msg[0])
				log_error("%s", msg);
			if (err)
				log_error("white normalization of %s at theta "
				          "%g phi %g failed: %s",
				          pname, d->theta_deg, d->phi_deg,
				          ogm_strerror(err));
		}
		ogm_exr_free(si);
		ogm_exr_free(wi);
		dir_file(name, sizeof name, d);
		snprintf(path, sizeof path, "%s/%s", dir, name);
		if (!err)
			err = write_planes(path, out, 3, p->roi_w, p->roi_h, om,
			                   d->theta_deg, d->phi_deg,
			                   "reflectance factor", NULL);
		/* The manifest entry of the pass gets the file too. */
		const struct ogm_manifest_entry *me = ogm_manifest_find(
		        c->man, pname, d->theta_deg, d->phi_deg);
		if (!err && me) {
			struct ogm_manifest_entry e = *me;
			snprintf(rel, sizeof rel, "reflectance/%s/%s", pname,
			         name);
			e.nfiles = 1; /* the hdr file; this is the second */
			err = ogm_manifest_entry_add_file(&e, c->dir, rel);
			if (!err)
				err = ogm_manifest_put(c->man, &e);
		}
		th[nrows] = d->theta_deg;
		ph[nrows] = d->phi_deg;
		files[nrows] = strdup(name);
		if (!files[nrows++] && !err)
			err = OGM_ERR_NOMEM;
	}
	if (!err)
		err = ogm_dataset_write_csv(dir, th, ph,
		                            (const char *const *)files, nrows);
	for (int i = 0; files && i < nrows; i++)
		free(files[i]);
	free(files);
	free(th);
	free(ph);
	free(s);
	free(w);
	free(out);
	free(sm);
	free(wm);
	free(om);
	return err;
}

static int normalize_all(struct cap *c)
{
	static const int pairs[][2] = {
	        {PLAN_PASS_SAMPLE, PLAN_PASS_WHITE},
	        {PLAN_PASS_CROSSED, PLAN_PASS_WHITE_CROSSED},
	        {PLAN_PASS_PARALLEL, PLAN_PASS_WHITE_PARALLEL}};
	int err = OGM_OK;

	for (size_t i = 0; i < 3 && !err; i++)
		if (c->p->passes & (1u << pairs[i][0])) {
			log_info("white normalization: %s / %s",
			         plan_pass_name(pairs[i][0]),
			         plan_pass_name(pairs[i][1]));
			err = normalize_pass(c, pairs[i][0], pairs[i][1]);
		}
	if (!err)
		err = write_manifest(c);
	if (!err)
		err = journal(c, "normalized");
	return err;
}

/* ---- manifest sections --------------------------------------------------- */

static void manifest_sections(struct cap *c)
{
	const struct rig *r = &c->s->rig;
	json_t *rig = json_object(), *axes = json_array();
	json_t *cam = json_object(), *plan = json_object();
	json_t *ex = json_array(), *passes = json_array();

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
	ogm_manifest_set(c->man, "rig", rig);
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
	ogm_manifest_set(c->man, "camera", cam);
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
	ogm_manifest_set(c->man, "plan", plan);
	ogm_manifest_set(c->man, "sample", json_string(c->p->sample));
}

/* ---- the run ------------------------------------------------------------- */

static int open_camera(struct cap *c)
{
	struct camera_open_opts co = {0};
	int err;

	co.clock = c->s->clk;
	co.sim = c->s->sim;
	co.allow_no_exposure_control = c->p->allow_no_exposure_control;
	if (!strcmp(c->p->camera, "sim") && !c->s->sim) {
		log_error("the plan's camera is 'sim' but no simulator "
		          "endpoint is given (--sim PATH or $OGM_SIM)");
		return OGM_ERR_NODEV;
	}
	err = camera_open(c->p->camera, &co, &c->cam);
	if (err) {
		log_error("cannot open camera %s: %s", c->p->camera,
		          ogm_strerror(err));
		return err;
	}
	err = camera_set_roi(c->cam, UINT32_MAX, UINT32_MAX, c->p->roi_w,
	                     c->p->roi_h);
	if (err) {
		log_error("camera %s: ROI %ux%u: %s", c->p->camera, c->p->roi_w,
		          c->p->roi_h, ogm_strerror(err));
		return err;
	}
	if (c->p->gain != 1) {
		err = camera_set_gain(c->cam, c->p->gain);
		if (err) {
			log_error("camera %s: gain %g: %s", c->p->camera,
			          c->p->gain, ogm_strerror(err));
			return err;
		}
	}
	err = camera_get_info(c->cam, &c->ci);
	if (err)
		return err;
	hdr_params_default(&c->hp, &c->ci.sensor);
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
	if (stat(path, &sb) == 0) {
		log_error("%s is already a capture dataset: use --resume %s, "
		          "or another directory",
		          c->dir, c->dir);
		return OGM_ERR_EXISTS;
	}
	err = mkdir_p(c->dir);
	for (int i = 0; !err && i < PLAN_PASS_COUNT; i++) {
		if (!(plan_passes_effective(c->p->passes) & (1u << i)))
			continue;
		snprintf(path, sizeof path, "%s/%s%s", c->dir,
		         i == PLAN_PASS_DARK ? "dark" : "hdr/",
		         i == PLAN_PASS_DARK ? "" : plan_pass_name(i));
		err = mkdir_p(path);
	}
	if (err)
		return err;
	snprintf(path, sizeof path, "%s/plan.yaml", c->dir);
	err = plan_save(c->p, path);
	if (err) {
		log_error("cannot write %s", path);
		return err;
	}
	snprintf(path, sizeof path, "%s/journal", c->dir);
	f = fopen(path, "w");
	if (!f || fprintf(f, "ogm-capture-journal 1\n") < 0 || fflush(f) ||
	    fsync(fileno(f))) {
		log_error("cannot write %s: %s", path, strerror(errno));
		if (f)
			fclose(f);
		return OGM_ERR_IO;
	}
	fclose(f);
	fsync_dir(c->dir);
	return OGM_OK;
}

/* Stop safely: axes stopped, shutter closed (the controller accepts the
 * close even mid-exposure and aborts the trigger). Errors are only logged:
 * this runs when something already went wrong. 1 if the shutter was
 * confirmed closed. */
static int safe_stop(struct cap *c)
{
	int closed;

	if (!c->s->ctrl)
		return 0;
	ctrl_stop(c->s->ctrl, 0x1f);
	closed = ctrl_shutter(c->s->ctrl, 0) == OGM_OK;
	if (!closed)
		log_error("could not confirm the shutter closed: check the "
		          "rig");
	/* The sense input drops as the blade starts to move: give it the
	 * rest of its travel before we let go of the rig. */
	ctrl_idle(c->s->ctrl, clock_now_us(c->s->clk) +
	                              c->s->rig.shutter_timeout_ms * 1000ull);
	return closed;
}

static int run(struct cap *c)
{
	static const int order_of_passes[] = {
	        PLAN_PASS_SAMPLE,        PLAN_PASS_CROSSED,
	        PLAN_PASS_PARALLEL,      PLAN_PASS_WHITE_PARALLEL,
	        PLAN_PASS_WHITE_CROSSED, PLAN_PASS_WHITE};
	const struct plan *p = c->p;
	unsigned passes = plan_passes_effective(p->passes);
	size_t *order = malloc(p->ndirs * sizeof *order);
	int err;

	if (!order)
		return OGM_ERR_NOMEM;
	err = plan_order(p, &c->s->rig, order, &c->st->travel_s,
	                 &c->st->travel_naive_s);
	if (err) {
		free(order);
		return err;
	}
	log_info("direction order: %.0f s of travel per pass (the plan's "
	         "own order: %.0f s)",
	         c->st->travel_s, c->st->travel_naive_s);
	err = plan_check_paths(p, &c->s->rig, order);
	if (err) {
		free(order);
		return err;
	}
	c->total = 0;
	for (int i = 1; i < PLAN_PASS_COUNT; i++)
		if (passes & (1u << i))
			for (size_t k = 0; k < p->ndirs; k++) {
				if (c->done[(size_t)i * p->ndirs + k])
					c->st->directions_skipped++;
				else
					c->total++;
			}
	c->t0_us = clock_now_us(c->s->clk);
	err = ctrl_prepare(c->s->ctrl, NULL);
	if (!err) {
		char msg[256];
		err = rigmove_home_all(c->s, msg, sizeof msg);
		if (err && msg[0])
			log_error("%s", msg);
	}
	/* Darks: shutter closed. */
	if (!err)
		err = prepare_pass(c, PLAN_PASS_DARK);
	for (unsigned j = 0; !err && j < p->nexposures; j++) {
		if (interrupted)
			err = OGM_ERR_INTERRUPTED;
		else if (c->dark_done[j])
			err = load_dark(c, j);
		else {
			log_info("dark frames at %.4g s",
			         p->exposure_us[j] / 1e6);
			err = take_dark(c, j);
		}
	}
	for (size_t i = 0;
	     !err && i < sizeof order_of_passes / sizeof order_of_passes[0];
	     i++) {
		int pass = order_of_passes[i];
		size_t left = 0;
		if (!(passes & (1u << pass)))
			continue;
		for (size_t k = 0; k < p->ndirs; k++)
			left += !c->done[(size_t)pass * p->ndirs + k];
		if (!left)
			continue;
		c->pass_now = pass;
		err = manual_step(c,
		                  pass >= PLAN_PASS_WHITE_PARALLEL
		                          ? PLATE_WHITE
		                          : PLATE_SAMPLE,
		                  pass == PLAN_PASS_CROSSED ||
		                          pass == PLAN_PASS_PARALLEL ||
		                          pass == PLAN_PASS_WHITE_CROSSED ||
		                          pass == PLAN_PASS_WHITE_PARALLEL);
		if (!err)
			err = prepare_pass(c, pass);
		if (!err) {
			log_info("pass %s: %zu directions",
			         plan_pass_name(pass), left);
			err = run_pass(c, pass, order);
		}
	}
	progress_end(c);
	if (!err && interrupted)
		err = OGM_ERR_INTERRUPTED;
	if (!err && c->s->ctrl) {
		/* Done with light: close it before the long computation. */
		err = ctrl_shutter(c->s->ctrl, 0);
		if (!err)
			err = ctrl_idle(c->s->ctrl,
			                clock_now_us(c->s->clk) +
			                        c->s->rig.shutter_timeout_ms *
			                                1000ull);
	}
	if (!err && !c->normalized)
		err = normalize_all(c);
	free(order);
	return err;
}

int capture_run(struct session *s, struct plan *plan,
                const struct capture_opts *o, struct capture_stats *st)
{
	struct cap c = {.s = s, .p = plan, .o = o, .st = st, .analyzer = -1};
	struct sigaction sa = {.sa_handler = on_sigint}, old_int, old_term;
	struct timespec w0, w1;
	char path[1100];
	int err, closed = 0;

	memset(st, 0, sizeof *st);
	clock_gettime(CLOCK_MONOTONIC, &w0);
	snprintf(c.dir, sizeof c.dir, "%s", o->dir);
	c.npix = (size_t)plan->roi_w * plan->roi_h;
	c.done = calloc((size_t)PLAN_PASS_COUNT * plan->ndirs, 1);
	c.bar = o->progress < 0 ? isatty(STDERR_FILENO) : o->progress;
	if (!c.done)
		return OGM_ERR_NOMEM;
	interrupted = 0;
	/* No SA_RESTART: a blocking wait returns EINTR at once. */
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, &old_int);
	sigaction(SIGTERM, &sa, &old_term);
	snprintf(path, sizeof path, "%s/manifest.json", c.dir);
	if (o->resume && access(path, F_OK) == 0) {
		err = ogm_manifest_read(path, &c.man);
		if (err)
			log_error("%s", ogm_manifest_errmsg());
	} else {
		c.man = ogm_manifest_new();
		err = c.man ? OGM_OK : OGM_ERR_NOMEM;
	}
	if (!err)
		err = o->resume ? journal_read(&c) : create_dataset(&c);
	if (!err) {
		snprintf(path, sizeof path, "%s/journal", c.dir);
		c.journal = fopen(path, "a+");
		if (!c.journal)
			err = OGM_ERR_IO;
		/* kill -9 may have torn the last line: end it, so the next
		 * record starts on a line of its own. */
		if (!err && fseek(c.journal, -1, SEEK_END) == 0 &&
		    fgetc(c.journal) != '\n') {
			fseek(c.journal, 0, SEEK_END);
			journal(&c, "torn");
		}
		if (!err)
			fseek(c.journal, 0, SEEK_END); /* read -> write */
	}
	if (!err)
		err = open_camera(&c);
	if (!err) {
		manifest_sections(&c);
		/* Fault injection for the tests, once everything is up. */
		for (unsigned i = 0; !err && i < o->nfaults; i++) {
			char text[256];
			err = s->sim ? simlink_fault(s->sim, o->faults[i], text,
			                             sizeof text)
			             : OGM_ERR_NOT_SUPPORTED;
			if (err)
				log_error("fault '%s' refused: %s",
				          o->faults[i],
				          s->sim ? text : "no simulator");
		}
	}
	if (!err)
		err = run(&c);
	if (err)
		closed = safe_stop(&c);
	st->rig_us = clock_now_us(s->clk) - c.t0_us;
	clock_gettime(CLOCK_MONOTONIC, &w1);
	st->wall_s = (double)(w1.tv_sec - w0.tv_sec) +
	             (w1.tv_nsec - w0.tv_nsec) / 1e9;
	if (err == OGM_ERR_INTERRUPTED)
		log_warn("stopped: axes stopped, %s, journal flushed; "
		         "continue with: ogm capture --resume %s",
		         closed ? "shutter closed"
		                : "shutter NOT confirmed closed",
		         c.dir);
	else if (err)
		log_error("capture stopped (%s); %s. What is done is kept: ogm "
		          "capture --resume %s",
		          ogm_strerror(err),
		          closed ? "shutter closed"
		                 : "shutter NOT confirmed closed",
		          c.dir);
	else
		journal(&c, "complete");
	if (c.journal)
		fclose(c.journal);
	camera_free(c.cam);
	ogm_manifest_free(c.man);
	for (unsigned j = 0; j < PLAN_MAX_EXPOSURES; j++)
		free(c.dark[j]);
	free(c.done);
	sigaction(SIGINT, &old_int, NULL);
	sigaction(SIGTERM, &old_term, NULL);
	return err;
}

/* ---- the command --------------------------------------------------------- */

static void print_stats(const struct capture_stats *st)
{
	printf("directions measured: %u (already done before: %u)\n"
	       "frames: %u, retaken: %u, link reconnects: %u, re-homings: "
	       "%u\n"
	       "travel per pass: %.0f s ordered vs %.0f s in the plan's "
	       "order\n"
	       "exposure: %.1f s",
	       st->directions_done, st->directions_skipped, st->frames,
	       st->retakes, st->reconnects, st->rehomes, st->travel_s,
	       st->travel_naive_s, st->exposure_s);
	if (st->exposure_fixed_s > st->exposure_s + 1e-9)
		printf(" (fixed bracket: %.1f s, adaptive saved %.1f %%)",
		       st->exposure_fixed_s,
		       100 * (1 - st->exposure_s / st->exposure_fixed_s));
	printf("\nrig time %.1f s, wall time %.1f s\n", st->rig_us / 1e6,
	       st->wall_s);
}

int cmd_capture(int argc, char **argv)
{
	static const char usage[] =
	        "Usage: ogm capture [OPTIONS] [PLAN]\n"
	        "       ogm capture --resume DIR [OPTIONS]\n"
	        "Run a measurement plan (YAML, see docs/capture.md; without "
	        "PLAN the paper's default plan)\ninto a dataset directory.\n"
	        "  -o, --output DIR   dataset directory (default: the plan's "
	        "output, else SAMPLE-DATE)\n"
	        "  --check            validate plan, rig and output; move "
	        "nothing\n"
	        "  --resume DIR       continue an interrupted capture\n"
	        "  -y, --yes          unattended: do not wait for Enter at "
	        "manual steps\n"
	        "  --roi WxH          override the plan's region of interest\n"
	        "  --sample NAME      override the plan's sample\n"
	        "  --no-progress      log lines instead of a progress bar\n"
	        "  --sim-fault LINE   inject a fault (ogm-sim script line; "
	        "repeatable)\n";
	enum { O_CHECK = 256, O_RESUME, O_ROI, O_SAMPLE, O_NOPROG, O_FAULT };
	static struct option opts[] = {
	        SESSION_LONGOPTS,
	        {"output", required_argument, 0, 'o'},
	        {"check", no_argument, 0, O_CHECK},
	        {"resume", required_argument, 0, O_RESUME},
	        {"yes", no_argument, 0, 'y'},
	        {"roi", required_argument, 0, O_ROI},
	        {"sample", required_argument, 0, O_SAMPLE},
	        {"no-progress", no_argument, 0, O_NOPROG},
	        {"sim-fault", required_argument, 0, O_FAULT},
	        {"help", no_argument, 0, 'h'},
	        {0, 0, 0, 0}};
	struct session_opts so = {0};
	struct capture_opts co = {.progress = -1};
	struct capture_stats st;
	struct session s;
	struct plan plan;
	const char *out = NULL, *sample = NULL;
	unsigned roi_w = 0, roi_h = 0;
	char dirbuf[1100], path[1200];
	int c, err;

	optind = 0;
	while ((c = getopt_long(argc, argv, "o:yh", opts, NULL)) != -1) {
		if (session_getopt(&so, c, optarg))
			continue;
		switch (c) {
		case 'o':
			out = optarg;
			break;
		case O_CHECK:
			co.check_only = 1;
			break;
		case O_RESUME:
			co.resume = 1;
			out = optarg;
			break;
		case 'y':
			co.yes = 1;
			break;
		case O_ROI: {
			char x;
			if (sscanf(optarg, "%ux%u%c", &roi_w, &roi_h, &x) !=
			            2 ||
			    !roi_w || !roi_h || roi_w > 8192 || roi_h > 8192) {
				fprintf(stderr, "ogm capture: --roi WxH, e.g. "
				                "64x64\n");
				return 2;
			}
			break;
		}
		case O_SAMPLE:
			sample = optarg;
			break;
		case O_NOPROG:
			co.progress = 0;
			break;
		case O_FAULT:
			if (co.nfaults == 8) {
				fprintf(stderr, "ogm capture: at most 8 "
				                "--sim-fault\n");
				return 2;
			}
			co.faults[co.nfaults++] = optarg;
			break;
		case 'h':
			printf("%s" SESSION_HELP, usage);
			return 0;
		default:
			fprintf(stderr, "%s", usage);
			return 2;
		}
	}
	if (optind < argc - 1 || (co.resume && optind < argc)) {
		fprintf(stderr, "%s", usage);
		return 2;
	}
	if (co.resume) {
		snprintf(path, sizeof path, "%s/plan.yaml", out);
		err = plan_load(&plan, path);
	} else if (optind < argc) {
		err = plan_load(&plan, argv[optind]);
	} else {
		err = plan_defaults(&plan);
	}
	if (!err && !co.resume) {
		if (roi_w) {
			plan.roi_w = roi_w;
			plan.roi_h = roi_h;
		}
		if (sample)
			snprintf(plan.sample, sizeof plan.sample, "%s", sample);
	}
	memset(&s, 0, sizeof s);
	if (!err)
		err = rig_load_default(&s.rig, so.rig_path);
	if (!err)
		err = plan_check(&plan, &s.rig, 0, 0);
	if (!err && !out) {
		if (plan.output[0]) {
			out = plan.output;
		} else {
			time_t now = time(NULL);
			struct tm tm;
			char date[32];
			localtime_r(&now, &tm);
			strftime(date, sizeof date, "%Y%m%d-%H%M%S", &tm);
			snprintf(dirbuf, sizeof dirbuf, "%s-%s", plan.sample,
			         date);
			out = dirbuf;
		}
	}
	if (!err && !co.resume) {
		struct stat sb;
		snprintf(path, sizeof path, "%s/journal", out);
		if (stat(path, &sb) == 0) {
			log_error("%s is already a capture dataset: use "
			          "--resume %s, or another directory",
			          out, out);
			err = OGM_ERR_EXISTS;
		}
	}
	if (err) {
		plan_clear(&plan);
		return 1;
	}
	if (co.check_only) {
		size_t *order = malloc(plan.ndirs * sizeof *order);
		double cost = 0, naive = 0;
		unsigned np = 0, passes = plan_passes_effective(plan.passes);
		if (order)
			plan_order(&plan, &s.rig, order, &cost, &naive);
		err = order ? plan_check_paths(&plan, &s.rig, order)
		            : OGM_ERR_NOMEM;
		free(order);
		if (err) {
			plan_clear(&plan);
			return 1;
		}
		for (int i = 1; i < PLAN_PASS_COUNT; i++)
			np += !!(passes & (1u << i));
		printf("plan ok: %zu directions x %u exposures (%.2f s per "
		       "bracket), %u light passes + dark\n"
		       "exposure time %.2f h per pass; travel %.0f s per pass "
		       "ordered (plan order: %.0f s)\n"
		       "output %s\n",
		       plan.ndirs, plan.nexposures, plan_bracket_s(&plan), np,
		       plan_bracket_s(&plan) * (double)plan.ndirs / 3600, cost,
		       naive, out);
		plan_clear(&plan);
		return 0;
	}
	co.dir = out;
	err = session_open(&s, &so, 1);
	if (!err)
		err = capture_run(&s, &plan, &co, &st);
	session_close(&s);
	plan_clear(&plan);
	if (!err) {
		print_stats(&st);
		printf("dataset: %s\n", out);
	}
	return err == OGM_ERR_INTERRUPTED ? 130 : err ? 1 : 0;
}
