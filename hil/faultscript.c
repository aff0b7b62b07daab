/* faultscript.c - parser and schedule of the fault-injection language */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "faultscript.h"
#include "common/number.h"       // ogm_number_parse
#include "common/sim_endpoint.h" // SIM_ENDPOINT_TIME_MAX
#include "ogm_err.h"
#include "ogm_msg.h" // ogm_msg_name, ogm_msg_dir

#define MAX_TOK 16
#define LINE_MAX_CHARS 512

struct faultscript {
	faultscript_apply_fn apply;
	void *ctx;
	struct faultscript_fault f[FAULTSCRIPT_MAX];
	unsigned n;
};

static const char *const action_names[] = {
        [FAULTSCRIPT_LINK_CORRUPT] = "link corrupt",
        [FAULTSCRIPT_LINK_LOSS] = "link loss",
        [FAULTSCRIPT_LINK_DUP] = "link dup",
        [FAULTSCRIPT_LINK_DROP] = "link drop",
        [FAULTSCRIPT_HOST_SILENT] = "host silent",
        [FAULTSCRIPT_RESET] = "reset",
        [FAULTSCRIPT_HANG] = "hang",
        [FAULTSCRIPT_TIMER_LATE] = "timer late",
        [FAULTSCRIPT_STALL] = "stall",
        [FAULTSCRIPT_SWITCH_STUCK] = "switch stuck",
        [FAULTSCRIPT_SWITCH_BOUNCE] = "switch bounce",
        [FAULTSCRIPT_SHUTTER_JAM] = "shutter jam",
        [FAULTSCRIPT_ESTOP] = "estop",
        [FAULTSCRIPT_CAMERA_DROP] = "camera drop",
        [FAULTSCRIPT_CAMERA_LATE] = "camera late",
        [FAULTSCRIPT_CAMERA_STALE] = "camera stale",
        [FAULTSCRIPT_CAMERA_REPEAT] = "camera repeat",
        [FAULTSCRIPT_CAMERA_PIXFMT] = "camera pixfmt",
};

const char *faultscript_action_name(enum faultscript_action a)
{
	if ((unsigned)a < sizeof(action_names) / sizeof(action_names[0]))
		return action_names[a];
	return "?";
}

/* Parser state for one line: tokens and the error buffer. */
struct lex {
	char buf[LINE_MAX_CHARS];
	char *tok[MAX_TOK];
	int ntok;
	int pos; /* next token */
	int line;
	char *err;
	size_t errlen;
};

__attribute__((format(printf, 2, 3))) static int fail(struct lex *l,
                                                      const char *fmt, ...)
{
	if (l->err && l->errlen) {
		int k = snprintf(l->err, l->errlen, "line %d: ", l->line);
		va_list ap;
		va_start(ap, fmt);
		if (k >= 0 && (size_t)k < l->errlen)
			vsnprintf(l->err + k, l->errlen - (size_t)k, fmt, ap);
		va_end(ap);
	}
	return OGM_ERR_PARSE;
}

static const char *peek(struct lex *l)
{
	return l->pos < l->ntok ? l->tok[l->pos] : NULL;
}

static const char *next(struct lex *l)
{
	return l->pos < l->ntok ? l->tok[l->pos++] : NULL;
}

static int accept(struct lex *l, const char *word)
{
	const char *t = peek(l);
	if (t && !strcmp(t, word)) {
		l->pos++;
		return 1;
	}
	return 0;
}

/* "1.5s", "200ms", "30us", "2min", "1h" -> microseconds. */
static int parse_time(struct lex *l, const char *t, uint64_t *us)
{
	if (!t)
		return fail(l, "missing time (e.g. 500ms, 2s)");
	char *end;
	errno = 0;
	double v = strtod(t, &end);
	if (end == t || errno || !(v >= 0) || t[0] == '-' || t[0] == '+' ||
	    isspace((unsigned char)t[0]))
		return fail(l,
		            "bad time '%s': expected a number with a unit "
		            "us, ms, s, min or h",
		            t);
	double scale;
	if (!strcmp(end, "us"))
		scale = 1;
	else if (!strcmp(end, "ms"))
		scale = 1e3;
	else if (!strcmp(end, "s"))
		scale = 1e6;
	else if (!strcmp(end, "min"))
		scale = 60e6;
	else if (!strcmp(end, "h"))
		scale = 3600e6;
	else if (!*end)
		return fail(l, "time '%s' needs a unit: us, ms, s, min or h",
		            t);
	else
		return fail(l,
		            "bad time unit '%s' in '%s': use us, ms, s, "
		            "min or h",
		            end, t);
	double r = v * scale;
	if (r > (double)SIM_ENDPOINT_TIME_MAX)
		return fail(l, "time '%s' is beyond the simulator's time limit",
		            t);
	*us = (uint64_t)llround(r);
	return OGM_OK;
}

static int parse_uint(struct lex *l, const char *t, const char *what,
                      uint32_t min, uint32_t max, uint32_t *out)
{
	if (!t)
		return fail(l, "missing %s", what);
	char *end;
	errno = 0;
	unsigned long v = strtoul(t, &end, 10);
	if (end == t || *end || errno || t[0] == '-' || v < min || v > max)
		return fail(l, "bad %s '%s': expected an integer %u..%u", what,
		            t, min, max);
	*out = (uint32_t)v;
	return OGM_OK;
}

static int parse_prob(struct lex *l, const char *t, double *p)
{
	if (!t)
		return fail(l, "missing probability (0..1)");
	double v;
	if (ogm_number_parse(t, &v) || !(v >= 0 && v <= 1))
		return fail(l,
		            "bad probability '%s': expected a number in "
		            "[0, 1]",
		            t);
	*p = v;
	return OGM_OK;
}

static int parse_axis(struct lex *l, const char *t, int *axis)
{
	static const char *const names[OGM_NAXES] = {
	        "camera", "stage", "light_el", "light_az", "polarizer"};
	if (!t)
		return fail(l, "missing axis (0..4 or a name)");
	for (int i = 0; i < OGM_NAXES; i++) {
		if (!strcmp(t, names[i]) || (t[0] == '0' + i && !t[1])) {
			*axis = i;
			return OGM_OK;
		}
	}
	return fail(l,
	            "bad axis '%s': expected 0..4, camera, stage, "
	            "light_el, light_az or polarizer",
	            t);
}

static int parse_cmd(struct lex *l, const char *t, int *id)
{
	if (!t)
		return fail(l, "missing command name after 'on cmd'");
	for (int i = 0; i < 256; i++) {
		const char *n = ogm_msg_name(i);
		if (n && !strcmp(n, t) && ogm_msg_dir(i) == OGM_H2C) {
			*id = i;
			return OGM_OK;
		}
	}
	return fail(l,
	            "unknown host command '%s' (ogm_msg.h names, e.g. "
	            "move, home, trigger)",
	            t);
}

static int parse_when(struct lex *l, struct faultscript_fault *f)
{
	int r;
	f->when = FAULTSCRIPT_AFTER;
	f->t_us = 0;
	if (accept(l, "at")) {
		const char *t = next(l);
		if (t && t[0] == '+') {
			f->when = FAULTSCRIPT_AFTER;
			return parse_time(l, t + 1, &f->t_us);
		}
		f->when = FAULTSCRIPT_AT;
		return parse_time(l, t, &f->t_us);
	}
	if (accept(l, "on")) {
		if (!accept(l, "cmd"))
			return fail(l, "expected 'cmd' after 'on'");
		f->when = FAULTSCRIPT_ON_CMD;
		if ((r = parse_cmd(l, next(l), &f->cmd)))
			return r;
		f->count = 1;
		const char *t = peek(l);
		if (t && isdigit((unsigned char)t[0]))
			if ((r = parse_uint(l, next(l), "command count", 1,
			                    1000000, &f->count)))
				return r;
		t = peek(l);
		if (t && t[0] == '+') {
			next(l);
			return parse_time(l, t + 1, &f->t_us);
		}
	}
	return OGM_OK;
}

static int parse_dir(struct lex *l, unsigned *dir)
{
	*dir = FAULTSCRIPT_RX | FAULTSCRIPT_TX;
	if (accept(l, "rx"))
		*dir = FAULTSCRIPT_RX;
	else if (accept(l, "tx"))
		*dir = FAULTSCRIPT_TX;
	else
		accept(l, "both");
	return OGM_OK;
}

/* Optional frame count: the next token if it is a number. */
static int opt_count(struct lex *l, uint32_t *n)
{
	const char *t = peek(l);
	*n = 1;
	if (t && isdigit((unsigned char)t[0]))
		return parse_uint(l, next(l), "frame count", 1, 1000000, n);
	return OGM_OK;
}

static int parse_action(struct lex *l, struct faultscript_fault *f)
{
	const char *w = next(l);
	const char *sub;
	int r;
	if (!w)
		return fail(l, "missing action after the time");
	if (!strcmp(w, "link")) {
		sub = next(l);
		if (!sub)
			return fail(l,
			            "'link' needs corrupt, loss, dup or drop");
		if (!strcmp(sub, "drop")) {
			f->action = FAULTSCRIPT_LINK_DROP;
			f->dur_us = 1000000; /* default; "for" overrides */
			return OGM_OK;
		}
		if (!strcmp(sub, "corrupt"))
			f->action = FAULTSCRIPT_LINK_CORRUPT;
		else if (!strcmp(sub, "loss"))
			f->action = FAULTSCRIPT_LINK_LOSS;
		else if (!strcmp(sub, "dup"))
			f->action = FAULTSCRIPT_LINK_DUP;
		else
			return fail(l,
			            "unknown link fault '%s' (corrupt, loss, "
			            "dup, drop)",
			            sub);
		if ((r = parse_prob(l, next(l), &f->prob)))
			return r;
		return parse_dir(l, &f->dir);
	}
	if (!strcmp(w, "host")) {
		if (!accept(l, "silent"))
			return fail(l, "expected 'host silent'");
		f->action = FAULTSCRIPT_HOST_SILENT;
		return OGM_OK;
	}
	if (!strcmp(w, "reset")) {
		f->action = FAULTSCRIPT_RESET;
		return OGM_OK;
	}
	if (!strcmp(w, "hang")) {
		f->action = FAULTSCRIPT_HANG;
		return OGM_OK;
	}
	if (!strcmp(w, "timer")) {
		if (!accept(l, "late"))
			return fail(l, "expected 'timer late TIME'");
		f->action = FAULTSCRIPT_TIMER_LATE;
		if ((r = parse_time(l, next(l), &f->arg_us)))
			return r;
		if (f->arg_us > UINT32_MAX)
			return fail(l, "timer lateness too large");
		return OGM_OK;
	}
	if (!strcmp(w, "stall")) {
		f->action = FAULTSCRIPT_STALL;
		return parse_axis(l, next(l), &f->axis);
	}
	if (!strcmp(w, "switch")) {
		if ((r = parse_axis(l, next(l), &f->axis)))
			return r;
		sub = next(l);
		if (sub && !strcmp(sub, "stuck")) {
			uint32_t v;
			f->action = FAULTSCRIPT_SWITCH_STUCK;
			const char *t = next(l);
			if (t && !strcmp(t, "open"))
				t = "0";
			else if (t && !strcmp(t, "closed"))
				t = "1";
			if ((r = parse_uint(l, t, "switch level", 0, 1, &v)))
				return r;
			f->level = (int)v;
			return OGM_OK;
		}
		if (sub && !strcmp(sub, "bounce")) {
			f->action = FAULTSCRIPT_SWITCH_BOUNCE;
			if ((r = parse_time(l, next(l), &f->arg_us)))
				return r;
			if (f->arg_us == 0 || f->arg_us > 1000000)
				return fail(l, "bounce time must be 1us..1s");
			f->n = 3;
			const char *t = peek(l);
			if (t && isdigit((unsigned char)t[0]))
				return parse_uint(l, next(l), "bounce count", 1,
				                  100, &f->n);
			return OGM_OK;
		}
		return fail(l, "expected 'stuck 0|1' or 'bounce TIME' after "
		               "'switch AXIS'");
	}
	if (!strcmp(w, "shutter")) {
		if (!accept(l, "jam"))
			return fail(l, "expected 'shutter jam'");
		f->action = FAULTSCRIPT_SHUTTER_JAM;
		return OGM_OK;
	}
	if (!strcmp(w, "estop")) {
		f->action = FAULTSCRIPT_ESTOP;
		return OGM_OK;
	}
	if (!strcmp(w, "camera")) {
		sub = next(l);
		if (sub && !strcmp(sub, "drop")) {
			f->action = FAULTSCRIPT_CAMERA_DROP;
			return opt_count(l, &f->n);
		}
		if (sub && !strcmp(sub, "late")) {
			f->action = FAULTSCRIPT_CAMERA_LATE;
			if ((r = parse_time(l, next(l), &f->arg_us)))
				return r;
			return opt_count(l, &f->n);
		}
		if (sub && !strcmp(sub, "stale")) {
			f->action = FAULTSCRIPT_CAMERA_STALE;
			return opt_count(l, &f->n);
		}
		if (sub && !strcmp(sub, "repeat")) {
			f->action = FAULTSCRIPT_CAMERA_REPEAT;
			return opt_count(l, &f->n);
		}
		if (sub && !strcmp(sub, "pixfmt")) {
			f->action = FAULTSCRIPT_CAMERA_PIXFMT;
			return opt_count(l, &f->n);
		}
		return fail(l, "expected 'camera drop', 'camera late TIME', "
		               "'camera stale', 'camera repeat' or "
		               "'camera pixfmt'");
	}
	return fail(l,
	            "unknown action '%s' (link, host, reset, hang, timer, "
	            "stall, switch, shutter, estop, camera)",
	            w);
}

/* Actions that are instants: "for" makes no sense for them. */
static int instant(enum faultscript_action a)
{
	return a == FAULTSCRIPT_RESET || a == FAULTSCRIPT_TIMER_LATE ||
	       a == FAULTSCRIPT_CAMERA_DROP || a == FAULTSCRIPT_CAMERA_LATE ||
	       a == FAULTSCRIPT_CAMERA_STALE ||
	       a == FAULTSCRIPT_CAMERA_REPEAT || a == FAULTSCRIPT_CAMERA_PIXFMT;
}

int faultscript_parse_line(const char *text, int line,
                           struct faultscript_fault *f, char *err,
                           size_t errlen)
{
	struct lex l = {.line = line, .err = err, .errlen = errlen};
	int r;
	memset(f, 0, sizeof(*f));
	f->line = line;
	f->axis = -1;
	if (strlen(text) >= sizeof(l.buf))
		return fail(&l, "line longer than %d characters",
		            LINE_MAX_CHARS - 1);
	strcpy(l.buf, text);
	char *hash = strchr(l.buf, '#');
	if (hash)
		*hash = 0;
	for (char *s = strtok(l.buf, " \t\r\n"); s;
	     s = strtok(NULL, " \t\r\n")) {
		if (l.ntok == MAX_TOK)
			return fail(&l, "too many words");
		l.tok[l.ntok++] = s;
	}
	if (!l.ntok)
		return 0;
	if ((r = parse_when(&l, f)) || (r = parse_action(&l, f)))
		return r;
	if (accept(&l, "for")) {
		if (instant(f->action))
			return fail(&l, "'%s' is instant: 'for' does not apply",
			            faultscript_action_name(f->action));
		if ((r = parse_time(&l, next(&l), &f->dur_us)))
			return r;
		if (!f->dur_us)
			return fail(&l, "'for' needs a duration above 0");
	}
	if (peek(&l))
		return fail(&l, "unexpected '%s' after the fault", peek(&l));
	return 1;
}

struct faultscript *faultscript_new(faultscript_apply_fn apply, void *ctx)
{
	struct faultscript *fs = calloc(1, sizeof(*fs));
	if (fs) {
		fs->apply = apply;
		fs->ctx = ctx;
	}
	return fs;
}

void faultscript_free(struct faultscript *fs)
{
	free(fs);
}

int faultscript_load(struct faultscript *fs, const char *text, uint64_t now_us,
                     char *err, size_t errlen)
{
	struct faultscript_fault tmp;
	unsigned n = 0, base = fs->n;
	int line = 0;
	const char *p = text;
	/* Parse into the table's free tail; commit by bumping fs->n. */
	while (*p) {
		const char *e = strchr(p, '\n');
		size_t len = e ? (size_t)(e - p) : strlen(p);
		char buf[LINE_MAX_CHARS + 1];
		line++;
		if (len > LINE_MAX_CHARS) {
			snprintf(err, errlen,
			         "line %d: line longer than %d "
			         "characters",
			         line, LINE_MAX_CHARS - 1);
			return OGM_ERR_PARSE;
		}
		memcpy(buf, p, len);
		buf[len] = 0;
		int r = faultscript_parse_line(buf, line, &tmp, err, errlen);
		if (r < 0)
			return r;
		if (r == 1) {
			if (base + n >= FAULTSCRIPT_MAX) {
				snprintf(err, errlen,
				         "line %d: more than %d faults", line,
				         FAULTSCRIPT_MAX);
				return OGM_ERR_RANGE;
			}
			struct faultscript_fault *f = &fs->f[base + n++];
			*f = tmp;
			f->phase = FAULTSCRIPT_WAITING;
			f->end_us = UINT64_MAX;
			f->due_us = f->when == FAULTSCRIPT_AT ? f->t_us
			            : f->when == FAULTSCRIPT_AFTER
			                    ? now_us + f->t_us
			                    : UINT64_MAX;
		}
		p += len;
		if (*p == '\n')
			p++;
	}
	fs->n = base + n;
	return OGM_OK;
}

int faultscript_load_file(struct faultscript *fs, const char *path,
                          uint64_t now_us, char *err, size_t errlen)
{
	FILE *f = fopen(path, "r");
	if (!f) {
		snprintf(err, errlen, "%s: %s", path, strerror(errno));
		return OGM_ERR_IO;
	}
	char *text = NULL;
	size_t cap = 0, len = 0;
	int c;
	while ((c = fgetc(f)) != EOF) {
		if (len + 2 > cap) {
			cap = cap ? 2 * cap : 4096;
			char *t = realloc(text, cap);
			if (!t) {
				free(text);
				fclose(f);
				return OGM_ERR_NOMEM;
			}
			text = t;
		}
		text[len++] = (char)c;
	}
	int bad = ferror(f);
	fclose(f);
	if (bad) {
		free(text);
		snprintf(err, errlen, "%s: read error", path);
		return OGM_ERR_IO;
	}
	if (text)
		text[len] = 0;
	char sub[256];
	int r = faultscript_load(fs, text ? text : "", now_us, sub,
	                         sizeof(sub));
	if (r)
		snprintf(err, errlen, "%s: %s", path, sub);
	free(text);
	return r;
}

uint64_t faultscript_next_us(const struct faultscript *fs)
{
	uint64_t t = UINT64_MAX;
	for (unsigned i = 0; i < fs->n; i++) {
		const struct faultscript_fault *f = &fs->f[i];
		if (f->phase == FAULTSCRIPT_WAITING && f->due_us < t)
			t = f->due_us;
		if (f->phase == FAULTSCRIPT_ACTIVE && f->end_us < t)
			t = f->end_us;
	}
	return t;
}

void faultscript_advance(struct faultscript *fs, uint64_t t_us)
{
	/* Starts and ends in time order, so a fault that ends and one that
	 * starts at the same instant apply in a defined order. */
	for (;;) {
		struct faultscript_fault *best = NULL;
		uint64_t bt = UINT64_MAX;
		for (unsigned i = 0; i < fs->n; i++) {
			struct faultscript_fault *f = &fs->f[i];
			uint64_t ft =
			        f->phase == FAULTSCRIPT_WAITING  ? f->due_us
			        : f->phase == FAULTSCRIPT_ACTIVE ? f->end_us
			                                         : UINT64_MAX;
			if (ft <= t_us && ft < bt) {
				bt = ft;
				best = f;
			}
		}
		if (!best)
			return;
		if (best->phase == FAULTSCRIPT_WAITING) {
			best->phase = best->dur_us ? FAULTSCRIPT_ACTIVE
			                           : FAULTSCRIPT_DONE;
			if (best->dur_us)
				best->end_us = bt + best->dur_us;
			if (fs->apply)
				fs->apply(fs->ctx, best, 1, bt);
		} else {
			best->phase = FAULTSCRIPT_DONE;
			if (fs->apply)
				fs->apply(fs->ctx, best, 0, bt);
		}
	}
}

void faultscript_command(struct faultscript *fs, int msg_id, uint64_t t_us)
{
	for (unsigned i = 0; i < fs->n; i++) {
		struct faultscript_fault *f = &fs->f[i];
		if (f->phase != FAULTSCRIPT_WAITING ||
		    f->when != FAULTSCRIPT_ON_CMD || f->cmd != msg_id ||
		    f->due_us != UINT64_MAX)
			continue;
		if (++f->seen == f->count)
			f->due_us = t_us + f->t_us;
	}
	faultscript_advance(fs, t_us);
}

unsigned faultscript_pending(const struct faultscript *fs)
{
	unsigned k = 0;
	for (unsigned i = 0; i < fs->n; i++)
		k += fs->f[i].phase != FAULTSCRIPT_DONE;
	return k;
}

const struct faultscript_fault *faultscript_get(const struct faultscript *fs,
                                                unsigned i)
{
	return i < fs->n ? &fs->f[i] : NULL;
}
