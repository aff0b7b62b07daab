/* scenario.c - scripted regression scenarios against the simulated rig */
#include <errno.h>
#include <getopt.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/text.h" // ogm_text_fprintf
#include "ogm_err.h"
#include "plant.h" // plant_motor_pos
#include "scenario.h"
#include "faultscript.h" // faultscript_parse_line: time syntax
#include "simhost.h"

#define MAX_TOK 24
#define DEFAULT_WITHIN_US 10000000ull

struct ctx {
	struct simrig *rig;
	struct simhost *host;
	const char *name;
	int line;
	char *err;
	size_t errlen;
	FILE *log;
};

__attribute__((format(printf, 3, 4))) static int fail(struct ctx *c, int code,
                                                      const char *fmt, ...)
{
	int k = snprintf(c->err, c->errlen, "%s:%d: ", c->name, c->line);
	va_list ap;
	va_start(ap, fmt);
	if (k >= 0 && (size_t)k < c->errlen)
		vsnprintf(c->err + k, c->errlen - (size_t)k, fmt, ap);
	va_end(ap);
	return code;
}

/* --- values ------------------------------------------------------------ */

static int lookup_symbol(const char *s, long long *v)
{
#define SYM_(name, value, text)                                                \
	if (!strcmp(s, #name)) {                                               \
		*v = value;                                                    \
		return 0;                                                      \
	}
	OGM_ERR_TABLE(SYM_)
	OGM_STATE_TABLE(SYM_)
	OGM_FAULT_TABLE(SYM_)
#undef SYM_
	for (int i = 0; i < 256; i++) {
		const char *n = ogm_msg_name(i);
		if (n && !strcmp(n, s)) {
			*v = i;
			return 0;
		}
	}
	return -1;
}

static int parse_value(const char *s, long long *v)
{
	char *end;
	errno = 0;
	long long x = strtoll(s, &end, 0);
	if (end != s && !*end && !errno) {
		*v = x;
		return 0;
	}
	return lookup_symbol(s, v);
}

/* --- generic message field access, generated from OGM_MSG_TABLE ---------- */

enum { SET, MATCH };

/* Set (SET) or compare (MATCH) one scalar. Returns 0 ok/equal, 1 differs,
 * -1 bad value. */
static int scalar(int op, long long *field, const char *val)
{
	long long v;
	if (!strcmp(val, "*"))
		return op == MATCH ? 0 : -1;
	if (parse_value(val, &v))
		return -1;
	if (op == SET) {
		*field = v;
		return 0;
	}
	return *field == v ? 0 : 1;
}

#define SCALAR_(T)                                                             \
	static int field_##T(int op, ogm_##T *f, const char *val)              \
	{                                                                      \
		long long x = (long long)*f;                                   \
		int r = scalar(op, &x, val);                                   \
		if (op == SET && !r)                                           \
			*f = (ogm_##T)x;                                       \
		return r;                                                      \
	}                                                                      \
	__attribute__((unused)) static int array_##T(                          \
	        int op, ogm_##T *f, int count, const char *val)                \
	{                                                                      \
		char buf[256], *save = NULL;                                   \
		int i = 0, any = 0;                                            \
		snprintf(buf, sizeof(buf), "%s", val);                         \
		for (char *t = strtok_r(buf, ",", &save); t;                   \
		     t = strtok_r(NULL, ",", &save), i++) {                    \
			if (i >= count)                                        \
				return -1;                                     \
			int r = field_##T(op, &f[i], t);                       \
			if (r < 0)                                             \
				return r;                                      \
			any |= r;                                              \
		}                                                              \
		return i == count ? any : -1;                                  \
	}
SCALAR_(u8)
SCALAR_(i8)
SCALAR_(u16)
SCALAR_(i16)
SCALAR_(u32)
SCALAR_(i32)
SCALAR_(u64)
#undef SCALAR_

static int field_str(int op, char *f, size_t max, const char *val)
{
	if (op == SET) {
		if (strlen(val) > max)
			return -1;
		strcpy(f, val);
		return 0;
	}
	return strcmp(f, val) ? 1 : 0;
}

/* For message NAME: apply op to field key. Returns 0/1 as above, -1 bad
 * value, -2 no such field. */
#define F_ACC_(type, fname, doc)                                               \
	if (!strcmp(key, #fname))                                              \
		return field_##type(op, &m->fname, val);
#define A_ACC_(type, fname, count, doc)                                        \
	if (!strcmp(key, #fname))                                              \
		return array_##type(op, m->fname, count, val);
#define S_ACC_(fname, max, doc)                                                \
	if (!strcmp(key, #fname))                                              \
		return field_str(op, m->fname, max, val);
#define MSG_ACC_(name, id, dir, doc, fields)                                   \
	static int acc_##name(int op, struct ogm_msg_##name *m,                \
	                      const char *key, const char *val)                \
	{                                                                      \
		(void)op;                                                      \
		(void)m;                                                       \
		(void)key;                                                     \
		(void)val;                                                     \
		fields return -2;                                              \
	}
OGM_MSG_TABLE(MSG_ACC_, F_ACC_, A_ACC_, S_ACC_)
#undef MSG_ACC_

static int access_field(int op, struct ogm_msg *m, const char *key,
                        const char *val)
{
	switch (m->id) {
#define MSG_CASE_(name, id, dir, doc, fields)                                  \
	case id:                                                               \
		return acc_##name(op, &m->u.name, key, val);
		OGM_MSG_TABLE(MSG_CASE_, , , )
#undef MSG_CASE_
	}
	return -2;
}
#undef F_ACC_
#undef A_ACC_
#undef S_ACC_

/* --- matching a message against F=V words ------------------------------ */

struct pattern {
	int id;
	int n;
	char *key[MAX_TOK];
	char *val[MAX_TOK];
};

static int parse_fields(struct ctx *c, struct pattern *p, char **tok, int n,
                        struct ogm_msg *probe)
{
	p->n = 0;
	for (int i = 0; i < n; i++) {
		char *eq = strchr(tok[i], '=');
		if (!eq || eq == tok[i])
			return fail(c, OGM_ERR_PARSE,
			            "expected FIELD=VALUE, got '%s'", tok[i]);
		*eq = 0;
		p->key[p->n] = tok[i];
		p->val[p->n] = eq + 1;
		/* check the field exists and the value parses */
		int r = access_field(
		        probe ? SET : MATCH,
		        probe ? probe : &(struct ogm_msg){.id = (uint8_t)p->id},
		        tok[i], eq + 1);
		if (r == -2)
			return fail(c, OGM_ERR_PARSE, "%s has no field '%s'",
			            ogm_msg_name(p->id), tok[i]);
		if (r == -1)
			return fail(c, OGM_ERR_PARSE,
			            "bad value '%s' for %s.%s", eq + 1,
			            ogm_msg_name(p->id), tok[i]);
		p->n++;
	}
	return OGM_OK;
}

static int match_pattern(void *ctx, const struct ogm_msg *m)
{
	const struct pattern *p = ctx;
	if (m->id != p->id)
		return 0;
	struct ogm_msg copy = *m;
	for (int i = 0; i < p->n; i++)
		if (access_field(MATCH, &copy, p->key[i], p->val[i]) != 0)
			return 0;
	return 1;
}

static int msg_id(struct ctx *c, const char *name, int dir, int *id)
{
	for (int i = 0; i < 256; i++) {
		const char *n = ogm_msg_name(i);
		if (n && !strcmp(n, name)) {
			if (ogm_msg_dir(i) != dir)
				return fail(c, OGM_ERR_PARSE, "'%s' is a %s",
				            name,
				            dir == OGM_H2C ? "controller event"
				                           : "host command");
			*id = i;
			return OGM_OK;
		}
	}
	return fail(c, OGM_ERR_PARSE, "unknown message '%s'", name);
}

static int parse_time(struct ctx *c, const char *t, uint64_t *us)
{
	struct faultscript_fault f;
	char line[64], e[160];
	/* reuse the fault language's time syntax: "at +T reset" */
	snprintf(line, sizeof(line), "at +%s reset", t);
	if (faultscript_parse_line(line, c->line, &f, e, sizeof(e)) != 1)
		return fail(c, OGM_ERR_PARSE, "bad time '%s' (e.g. 500ms, 2s)",
		            t);
	*us = f.t_us;
	return OGM_OK;
}

/* Split off a trailing "within TIME". */
static int within(struct ctx *c, char **tok, int *n, uint64_t *us)
{
	*us = DEFAULT_WITHIN_US;
	if (*n >= 2 && !strcmp(tok[*n - 2], "within")) {
		int e = parse_time(c, tok[*n - 1], us);
		*n -= 2;
		return e;
	}
	return OGM_OK;
}

/* --- steps ------------------------------------------------------------------ */

static int step_command(struct ctx *c, char **tok, int n, int wait)
{
	struct pattern p = {0};
	struct ogm_msg m;
	long long want = OGM_OK;
	int e;
	if (n < 2)
		return fail(c, OGM_ERR_PARSE, "missing command name");
	if (wait && n >= 4 && !strcmp(tok[n - 2], "->")) {
		if (parse_value(tok[n - 1], &want))
			return fail(c, OGM_ERR_PARSE, "bad error '%s'",
			            tok[n - 1]);
		n -= 2;
	}
	if ((e = msg_id(c, tok[1], OGM_H2C, &p.id)))
		return e;
	memset(&m, 0, sizeof(m));
	m.id = (uint8_t)p.id;
	if ((e = parse_fields(c, &p, tok + 2, n - 2, &m)))
		return e;
	if (!wait) {
		e = simhost_send(c->host, &m);
		return e ? fail(c, e, "send %s: %s", tok[1], ogm_strerror(e))
		         : OGM_OK;
	}
	struct ogm_msg_result res;
	e = simhost_command(c->host, &m, DEFAULT_WITHIN_US, &res);
	if (e == OGM_ERR_TIMEOUT && want != OGM_ERR_TIMEOUT)
		return fail(c, e, "%s: no result within 10 s", tok[1]);
	if (e != want)
		return fail(c, OGM_ERR_STATE,
		            "%s: result %s (%s), axis %u, detail %d; expected "
		            "%s",
		            tok[1], ogm_errname(e), ogm_strerror(e), res.axis,
		            res.detail, ogm_errname((int)want));
	return OGM_OK;
}

static int step_expect(struct ctx *c, char **tok, int n, int negate)
{
	struct pattern p;
	uint64_t us;
	int e;
	if ((e = within(c, tok, &n, &us)))
		return e;
	if (n < 2)
		return fail(c, OGM_ERR_PARSE, "missing event name");
	if ((e = msg_id(c, tok[1], OGM_C2H, &p.id)) ||
	    (e = parse_fields(c, &p, tok + 2, n - 2, NULL)))
		return e;
	struct ogm_msg got;
	e = simhost_wait(c->host, match_pattern, &p, us, &got);
	if (negate && e == OGM_OK)
		return fail(c, OGM_ERR_STATE, "unexpected %s event",
		            ogm_msg_name(p.id));
	if (!negate && e)
		return fail(c, e, "no matching %s within %.3f s", tok[1],
		            (double)us / 1e6);
	if (!negate && got.id == OGM_MSG_ID_fault && c->log)
		fprintf(c->log, "  fault: %s\n", got.u.fault.text);
	return OGM_OK;
}

static int step_status(struct ctx *c, char **tok, int n, int ident)
{
	struct pattern p;
	struct ogm_msg got;
	int e;
	p.id = ident ? OGM_MSG_ID_identify_reply : OGM_MSG_ID_status;
	if ((e = parse_fields(c, &p, tok + 1, n - 1, NULL)))
		return e;
	got.id = (uint8_t)p.id;
	e = ident ? simhost_identify(c->host, &got.u.identify_reply)
	          : simhost_status(c->host, &got.u.status);
	if (e)
		return fail(c, e, "%s: no answer", tok[0]);
	if (!match_pattern(&p, &got)) {
		if (!ident)
			return fail(c, OGM_ERR_STATE,
			            "status: state %s, fault %s, homed 0x%x, "
			            "pos %d,%d,%d,%d,%d: does not match",
			            ogm_state_name(got.u.status.state),
			            ogm_fault_name(got.u.status.fault),
			            got.u.status.homed, got.u.status.pos[0],
			            got.u.status.pos[1], got.u.status.pos[2],
			            got.u.status.pos[3], got.u.status.pos[4]);
		return fail(c, OGM_ERR_STATE,
		            "identify_reply: reset_cause %u does not match",
		            got.u.identify_reply.reset_cause);
	}
	return OGM_OK;
}

static int compare(long long a, const char *op, long long b, int *ok)
{
	if (!strcmp(op, "=="))
		*ok = a == b;
	else if (!strcmp(op, "!="))
		*ok = a != b;
	else if (!strcmp(op, "<"))
		*ok = a < b;
	else if (!strcmp(op, "<="))
		*ok = a <= b;
	else if (!strcmp(op, ">"))
		*ok = a > b;
	else if (!strcmp(op, ">="))
		*ok = a >= b;
	else
		return -1;
	return 0;
}

static int step_plant(struct ctx *c, char **tok, int n)
{
	struct sim_endpoint_plant p;
	long long v, want;
	int axis = -1, ok, i = 2;
	if (n < 4)
		return fail(c, OGM_ERR_PARSE, "plant KEY [AXIS] OP VALUE");
	const char *key = tok[1];
	int per_axis = !strcmp(key, "pos") || !strcmp(key, "lost") ||
	               !strcmp(key, "edges") || !strcmp(key, "motor_pos");
	if (per_axis) {
		if (n != 5 || tok[2][0] < '0' || tok[2][0] > '4' || tok[2][1])
			return fail(c, OGM_ERR_PARSE,
			            "plant %s needs an axis 0..4", key);
		axis = tok[2][0] - '0';
		i = 3;
	} else if (n != 4) {
		return fail(c, OGM_ERR_PARSE, "plant KEY OP VALUE");
	}
	if (parse_value(tok[i + 1], &want))
		return fail(c, OGM_ERR_PARSE, "bad value '%s'", tok[i + 1]);
	simrig_plant(c->rig, &p);
	if (per_axis)
		v = !strcmp(key, "pos")    ? (long long)p.pos[axis]
		    : !strcmp(key, "lost") ? (long long)p.lost[axis]
		    : !strcmp(key, "motor_pos")
		            ? (long long)plant_motor_pos(
		                      simrig_get_plant(c->rig), axis)
		            : (long long)p.step_edges[axis];
	else if (!strcmp(key, "switches"))
		v = p.switches;
	else if (!strcmp(key, "estop"))
		v = p.estop;
	else if (!strcmp(key, "resets"))
		v = p.resets;
	else if (!strcmp(key, "frames"))
		v = p.frames;
	else if (!strcmp(key, "dropped"))
		v = p.frames_dropped;
	else if (!strcmp(key, "shutter_ppm"))
		v = p.shutter_open_ppm;
	else if (!strcmp(key, "polarizer_mdeg"))
		v = p.polarizer_mdeg;
	else
		return fail(c, OGM_ERR_PARSE, "unknown plant key '%s'", key);
	if (compare(v, tok[i], want, &ok))
		return fail(c, OGM_ERR_PARSE, "bad operator '%s'", tok[i]);
	if (!ok)
		return fail(c, OGM_ERR_STATE,
		            "plant %s%s%s is %lld, not %s %lld", key,
		            axis >= 0 ? " " : "", axis >= 0 ? tok[2] : "", v,
		            tok[i], want);
	return OGM_OK;
}

static int step_linkstats(struct ctx *c, char **tok, int n)
{
	const struct ogm_link_stats *s = simhost_link_stats(c->host);
	long long v, want;
	int ok;
	if (n != 4 || parse_value(tok[3], &want))
		return fail(c, OGM_ERR_PARSE, "linkstats KEY OP VALUE");
	const char *k = tok[1];
	if (!strcmp(k, "retransmits"))
		v = s->retransmits;
	else if (!strcmp(k, "timeouts"))
		v = s->timeouts;
	else if (!strcmp(k, "naks"))
		v = s->naks_received;
	else if (!strcmp(k, "event_gaps"))
		v = s->event_gaps;
	else if (!strcmp(k, "crc_errors"))
		v = s->frame.crc_errors;
	else if (!strcmp(k, "discarded"))
		v = s->frame.discarded;
	else if (!strcmp(k, "rx_frames"))
		v = s->rx_frames;
	else
		return fail(c, OGM_ERR_PARSE, "unknown link statistic '%s'", k);
	if (compare(v, tok[2], want, &ok))
		return fail(c, OGM_ERR_PARSE, "bad operator '%s'", tok[2]);
	if (!ok)
		return fail(c, OGM_ERR_STATE,
		            "linkstats %s is %lld, not %s %lld", k, v, tok[2],
		            want);
	return OGM_OK;
}

static int endpoint_ok(struct ctx *c, const uint8_t *req, size_t len)
{
	uint8_t ans[SIM_ENDPOINT_HEADER + SIM_ENDPOINT_PAYLOAD_MAX];
	uint32_t t = simhost_endpoint(c->host, req, len, ans, sizeof(ans));
	if (t == SIM_ENDPOINT_OK)
		return OGM_OK;
	struct sim_endpoint_error er = {0};
	sim_endpoint_dec_error(&er, ans + SIM_ENDPOINT_HEADER,
	                       sim_endpoint_get_u32(ans + 4));
	return fail(c, er.err ? er.err : OGM_ERR_IO, "%s: %s",
	            sim_endpoint_type_name(sim_endpoint_get_u32(req)), er.text);
}

static int step_frame(struct ctx *c, char **tok, int n)
{
	uint64_t us;
	struct sim_endpoint_frame f;
	int e;
	if ((e = within(c, tok, &n, &us)))
		return e;
	e = simhost_wait_frame(c->host, us, &f);
	if (e)
		return fail(c, e, "no frame within %.3f s", (double)us / 1e6);
	for (int i = 1; i < n; i++) {
		char *eq = strchr(tok[i], '=');
		long long want, v;
		if (!eq || parse_value(eq + 1, &want))
			return fail(c, OGM_ERR_PARSE, "expected F=V, got '%s'",
			            tok[i]);
		*eq = 0;
		if (!strcmp(tok[i], "seq"))
			v = f.seq;
		else if (!strcmp(tok[i], "exposure_us"))
			v = f.exposure_us;
		else if (!strcmp(tok[i], "width"))
			v = f.width;
		else if (!strcmp(tok[i], "height"))
			v = f.height;
		else if (!strcmp(tok[i], "frame_no"))
			v = f.frame_no;
		else
			return fail(c, OGM_ERR_PARSE, "frame has no '%s'",
			            tok[i]);
		if (v != want)
			return fail(c, OGM_ERR_STATE,
			            "frame %s is %lld, not %lld", tok[i], v,
			            want);
	}
	return OGM_OK;
}

static int run_line(struct ctx *c, char *line)
{
	char *tok[MAX_TOK], *save = NULL;
	int n = 0, e;
	char *hash = strchr(line, '#');
	if (hash)
		*hash = 0;
	/* "fault" takes the rest of the line verbatim */
	char *s = line + strspn(line, " \t");
	if (!strncmp(s, "fault", 5) && (s[5] == ' ' || s[5] == '\t')) {
		char e2[300];
		e = simrig_fault(c->rig, s + 6, e2, sizeof(e2));
		return e ? fail(c, e, "fault: %s", e2) : OGM_OK;
	}
	for (char *t = strtok_r(line, " \t\r\n", &save); t;
	     t = strtok_r(NULL, " \t\r\n", &save)) {
		if (n == MAX_TOK)
			return fail(c, OGM_ERR_PARSE, "too many words");
		tok[n++] = t;
	}
	if (!n)
		return OGM_OK;
	const char *w = tok[0];
	if (!strcmp(w, "config")) {
		e = simhost_configure(c->host);
		return e ? fail(c, e, "config: %s", ogm_errname(e)) : OGM_OK;
	}
	if (!strcmp(w, "command"))
		return step_command(c, tok, n, 1);
	if (!strcmp(w, "send"))
		return step_command(c, tok, n, 0);
	if (!strcmp(w, "expect"))
		return step_expect(c, tok, n, 0);
	if (!strcmp(w, "reject"))
		return step_expect(c, tok, n, 1);
	if (!strcmp(w, "status"))
		return step_status(c, tok, n, 0);
	if (!strcmp(w, "identify"))
		return step_status(c, tok, n, 1);
	if (!strcmp(w, "plant"))
		return step_plant(c, tok, n);
	if (!strcmp(w, "frame"))
		return step_frame(c, tok, n);
	if (!strcmp(w, "noframe")) {
		uint64_t us;
		struct sim_endpoint_frame f;
		if ((e = within(c, tok, &n, &us)))
			return e;
		if (n != 1)
			return fail(c, OGM_ERR_PARSE, "noframe [within TIME]");
		if (simhost_wait_frame(c->host, us, &f) == OGM_OK)
			return fail(c, OGM_ERR_STATE, "unexpected frame seq %u",
			            f.seq);
		return OGM_OK;
	}
	if (!strcmp(w, "linkstats"))
		return step_linkstats(c, tok, n);
	if (!strcmp(w, "wait")) {
		uint64_t us = 0;
		if (n != 2)
			return fail(c, OGM_ERR_PARSE, "wait TIME");
		if ((e = parse_time(c, tok[1], &us)))
			return e;
		simhost_run_until(c->host, simrig_now_us(c->rig) + us);
		return OGM_OK;
	}
	if (!strcmp(w, "heartbeat")) {
		long long ms;
		if (n != 2 || parse_value(tok[1], &ms) || ms < 0)
			return fail(c, OGM_ERR_PARSE, "heartbeat MS");
		simhost_set_heartbeat(c->host, (uint32_t)ms);
		return OGM_OK;
	}
	uint8_t req[SIM_ENDPOINT_HEADER + SIM_ENDPOINT_PAYLOAD_MAX];
	if (!strcmp(w, "sample")) {
		if (n != 2)
			return fail(c, OGM_ERR_PARSE, "sample NAME");
		return endpoint_ok(
		        c, req,
		        sim_endpoint_enc_text(req, SIM_ENDPOINT_SET_SAMPLE,
		                              tok[1]));
	}
	if (!strcmp(w, "analyzer")) {
		long long md = 0;
		struct sim_endpoint_analyzer a;
		if (n < 2 || (strcmp(tok[1], "in") && strcmp(tok[1], "out")) ||
		    (n == 3 && parse_value(tok[2], &md)) || n > 3)
			return fail(c, OGM_ERR_PARSE, "analyzer in|out [MDEG]");
		a.in = !strcmp(tok[1], "in");
		a.angle_mdeg = (int32_t)md;
		return endpoint_ok(c, req, sim_endpoint_enc_analyzer(req, &a));
	}
	if (!strcmp(w, "arm")) {
		long long seq, exp;
		struct sim_endpoint_arm a = {0};
		if (n < 3 || n > 4 || parse_value(tok[1], &seq) ||
		    parse_value(tok[2], &exp))
			return fail(c, OGM_ERR_PARSE,
			            "arm SEQ EXPOSURE_US [pulse|level]");
		a.seq = (uint32_t)seq;
		a.exposure_us = (uint32_t)exp;
		a.mode = n == 4 && !strcmp(tok[3], "level")
		                 ? SIM_ENDPOINT_TRIG_LEVEL
		                 : SIM_ENDPOINT_TRIG_PULSE;
		return endpoint_ok(c, req, sim_endpoint_enc_arm(req, &a));
	}
	return fail(c, OGM_ERR_PARSE, "unknown step '%s'", w);
}

int scenario_run(struct simrig *rig, const char *name, const char *text,
                 FILE *log, char *err, size_t errlen)
{
	struct ctx c = {rig, simhost_new(rig), name, 0, err, errlen, log};
	int e = OGM_OK;
	if (!c.host)
		return OGM_ERR_NOMEM;
	for (const char *p = text; *p && !e;) {
		const char *nl = strchr(p, '\n');
		size_t len = nl ? (size_t)(nl - p) : strlen(p);
		char line[1024];
		c.line++;
		if (len >= sizeof(line)) {
			e = fail(&c, OGM_ERR_PARSE, "line too long");
			break;
		}
		memcpy(line, p, len);
		line[len] = 0;
		if (log && line[strspn(line, " \t")] &&
		    line[strspn(line, " \t")] != '#')
			fprintf(log, "[%10.6f s] %s\n",
			        (double)simrig_now_us(rig) / 1e6, line);
		e = run_line(&c, line);
		p += len + (nl ? 1 : 0);
	}
	simhost_free(c.host);
	return e;
}

static char *read_text(const char *path)
{
	FILE *f = fopen(path, "r");
	if (!f)
		return NULL;
	size_t cap = 4096, len = 0;
	char *t = malloc(cap);
	size_t k;
	while (t && (k = fread(t + len, 1, cap - len - 1, f)) > 0) {
		len += k;
		if (len + 1 == cap) {
			char *n2 = realloc(t, cap *= 2);
			if (!n2) {
				free(t);
				t = NULL;
			}
			t = n2;
		}
	}
	if (t)
		t[len] = 0;
	fclose(f);
	return t;
}

static const char scenario_help[] =
        "Usage: ogm-sim scenario [OPTIONS] FILE...\n"
        "Run regression scenarios headless against the simulated rig, "
        "each on a\nfreshly powered rig; exit 0 only if every assertion "
        "holds (docs/hil.md).\n\n"
        "  -S, --sample NAME   initial sample (default white)\n"
        "  -W, --size N        camera frame size N x N (default 64)\n"
        "  -r, --seed N        randomness seed (default 1)\n"
        "  -t, --vcd FILE      VCD trace of the (last) scenario\n"
        "      --backlash N    every axis lags N steps after a reversal\n"
        "      --bounce US[:N] every home switch bounces N times over US\n"
        "  -q, --quiet         no step log\n"
        "  -h, --help          this help\n";

int scenario_main(int argc, char **argv)
{
	static const struct option lo[] = {
	        {"sample", required_argument, 0, 'S'},
	        {"size", required_argument, 0, 'W'},
	        {"seed", required_argument, 0, 'r'},
	        {"vcd", required_argument, 0, 't'},
	        {"backlash", required_argument, 0, 'B'},
	        {"bounce", required_argument, 0, 'O'},
	        {"quiet", no_argument, 0, 'q'},
	        {"help", no_argument, 0, 'h'},
	        {0, 0, 0, 0}};
	struct simrig_opts o;
	int c, quiet = 0, failed = 0;
	long long v;
	char *end;
	simrig_opts_default(&o);
	o.cam.max_width = o.cam.max_height = 64;
	optind = 1;
	while ((c = getopt_long(argc, argv, "S:W:r:t:qh", lo, NULL)) != -1) {
		switch (c) {
		case 'S':
			o.sample = optarg;
			break;
		case 'W':
		case 'r':
			errno = 0;
			v = strtoll(optarg, &end, 0);
			if (end == optarg || *end || errno || v < (c == 'W') ||
			    v > (c == 'W' ? SIM_ENDPOINT_FRAME_DIM_MAX
			                  : 0x7fffffffffffffffLL)) {
				ogm_text_fprintf(stderr,
				                 "ogm-sim scenario: bad --%s\n",
				                 c == 'W' ? "size" : "seed");
				return 2;
			}
			if (c == 'W')
				o.cam.max_width = o.cam.max_height =
				        (unsigned)v;
			else
				o.seed = o.cam.seed = (uint64_t)v;
			break;
		case 't':
			o.vcd = optarg;
			break;
		case 'q':
			quiet = 1;
			break;
		case 'B':
		case 'O':
			if (simrig_plant_option(&o.plant, c == 'B', optarg)) {
				fprintf(stderr,
				        "ogm-sim scenario: bad --%s '%s'\n",
				        c == 'B' ? "backlash" : "bounce",
				        optarg);
				return 2;
			}
			break;
		case 'h':
			fputs(scenario_help, stdout);
			return 0;
		default:
			fputs(scenario_help, stderr);
			return 2;
		}
	}
	if (optind >= argc) {
		fputs(scenario_help, stderr);
		return 2;
	}
	for (int i = optind; i < argc; i++) {
		char err[512];
		char *text = read_text(argv[i]);
		struct simrig *rig;
		if (!text) {
			ogm_text_fprintf(stderr, "ogm-sim scenario: %s: %s\n",
			                 argv[i], strerror(errno));
			return 2;
		}
		if (simrig_new(&o, &rig, err, sizeof(err))) {
			ogm_text_fprintf(stderr, "ogm-sim scenario: %s\n", err);
			free(text);
			return 1;
		}
		int e = scenario_run(rig, argv[i], text, quiet ? NULL : stdout,
		                     err, sizeof(err));
		if (e) {
			ogm_text_fprintf(stderr, "FAIL %s\n", err);
			failed++;
		} else {
			ogm_text_fprintf(stdout, "PASS %s (%.3f s rig time)\n",
			                 argv[i],
			                 (double)simrig_now_us(rig) / 1e6);
		}
		if (simrig_close_trace(rig))
			fprintf(stderr,
			        "ogm-sim scenario: trace write failed\n");
		simrig_free(rig);
		free(text);
	}
	return failed ? 1 : 0;
}
