/* simhost.c - in-process host end of the protocol, for scenarios and tests */
#include <stdlib.h>
#include <string.h>

#include "ogm_err.h"
#include "simhost.h"

struct simhost {
	struct simrig *rig;
	struct ogm_link_host link;
	struct ogm_msg q[SIMHOST_QUEUE];
	unsigned head, n; /* ring */
	uint32_t events;
	uint32_t hb_ms;
	uint64_t hb_next;
	uint8_t *frame; /* last FRAME message taken */
	size_t frame_cap;
};

static void link_write(void *ctx, const uint8_t *buf, size_t len)
{
	struct simhost *h = ctx;
	simrig_link_write(h->rig, buf, len);
}

static void deliver(void *ctx, const uint8_t *p, size_t len)
{
	struct simhost *h = ctx;
	struct ogm_msg m;
	if (ogm_msg_decode(&m, p, len) != OGM_OK)
		return;
	h->events++;
	if (m.id == OGM_MSG_ID_result &&
	    m.u.result.cmd == OGM_MSG_ID_heartbeat && m.u.result.err == OGM_OK)
		return;              /* our own heartbeats */
	if (h->n == SIMHOST_QUEUE) { /* drop the oldest */
		h->head = (h->head + 1) % SIMHOST_QUEUE;
		h->n--;
	}
	h->q[(h->head + h->n) % SIMHOST_QUEUE] = m;
	h->n++;
}

struct simhost *simhost_new(struct simrig *r)
{
	struct simhost *h = calloc(1, sizeof(*h));
	if (!h)
		return NULL;
	h->rig = r;
	h->hb_ms = 1000;
	ogm_link_host_init(&h->link, link_write, h);
	return h;
}

void simhost_free(struct simhost *h)
{
	if (!h)
		return;
	free(h->frame);
	free(h);
}

void simhost_set_heartbeat(struct simhost *h, uint32_t period_ms)
{
	h->hb_ms = period_ms;
	h->hb_next = simrig_now_us(h->rig);
}

/* Move the rig's output into the link host. */
static void pump(struct simhost *h)
{
	struct simrig_buf *b = simrig_link_out(h->rig);
	uint64_t now = simrig_now_us(h->rig);
	if (b->len) {
		/* copy first: rx may write (acks) and so refill the buffer */
		size_t n = b->len;
		uint8_t *tmp = malloc(n);
		if (tmp) {
			memcpy(tmp, b->data, n);
			simrig_buf_consume(b, n);
			ogm_link_host_rx(&h->link, tmp, n, now, deliver, h);
			free(tmp);
		}
	}
	ogm_link_host_poll(&h->link, now);
	if (h->hb_ms && now >= h->hb_next) {
		struct ogm_msg m = {.id = OGM_MSG_ID_heartbeat};
		uint8_t buf[OGM_MSG_MAX];
		m.u.heartbeat.host_ms = (uint32_t)(now / 1000);
		int len = ogm_msg_encode(&m, buf, sizeof(buf));
		if (len > 0)
			ogm_link_host_send(&h->link, buf, (size_t)len, now);
		h->hb_next = now + (uint64_t)h->hb_ms * 1000;
	}
}

/* One run step: up to t_us or the next thing the host must do. */
static void step(struct simhost *h, uint64_t t_us)
{
	uint64_t next = t_us, d = ogm_link_host_deadline(&h->link);
	if (d && d < next)
		next = d;
	if (h->hb_ms && h->hb_next < next)
		next = h->hb_next;
	if (next < simrig_now_us(h->rig))
		next = simrig_now_us(h->rig);
	simrig_run(h->rig, next, 1);
	pump(h);
}

void simhost_run_until(struct simhost *h, uint64_t t_us)
{
	pump(h);
	while (simrig_now_us(h->rig) < t_us)
		step(h, t_us);
}

int simhost_send(struct simhost *h, const struct ogm_msg *m)
{
	uint8_t buf[OGM_MSG_MAX];
	int len = ogm_msg_encode(m, buf, sizeof(buf));
	if (len < 0)
		return len;
	uint64_t limit = simrig_now_us(h->rig) + 10000000;
	for (;;) {
		int e = ogm_link_host_send(&h->link, buf, (size_t)len,
		                           simrig_now_us(h->rig));
		if (e != OGM_ERR_BUSY)
			return e;
		if (simrig_now_us(h->rig) >= limit)
			return OGM_ERR_TIMEOUT;
		step(h, limit);
	}
}

int simhost_wait(struct simhost *h, simhost_match_fn match, void *ctx,
                 uint64_t timeout_us, struct ogm_msg *out)
{
	uint64_t limit = simrig_now_us(h->rig) + timeout_us;
	pump(h);
	for (;;) {
		for (unsigned i = 0; i < h->n; i++) {
			struct ogm_msg *m =
			        &h->q[(h->head + i) % SIMHOST_QUEUE];
			if (!match || match(ctx, m)) {
				if (out)
					*out = *m;
				h->head = (h->head + i + 1) % SIMHOST_QUEUE;
				h->n -= i + 1;
				return OGM_OK;
			}
		}
		if (simrig_now_us(h->rig) >= limit)
			return OGM_ERR_TIMEOUT;
		step(h, limit);
	}
}

static int match_id(void *ctx, const struct ogm_msg *m)
{
	return m->id == *(const int *)ctx;
}

int simhost_wait_id(struct simhost *h, int id, uint64_t timeout_us,
                    struct ogm_msg *out)
{
	return simhost_wait(h, match_id, &id, timeout_us, out);
}

static int match_result(void *ctx, const struct ogm_msg *m)
{
	return m->id == OGM_MSG_ID_result &&
	       m->u.result.cmd == *(const int *)ctx;
}

int simhost_command(struct simhost *h, const struct ogm_msg *m,
                    uint64_t timeout_us, struct ogm_msg_result *res)
{
	struct ogm_msg ans;
	int id = m->id;
	int e = simhost_send(h, m);
	if (e)
		return e;
	e = simhost_wait(h, match_result, &id, timeout_us, &ans);
	if (e)
		return e;
	if (res)
		*res = ans.u.result;
	return ans.u.result.err;
}

void simhost_link_reset(struct simhost *h)
{
	ogm_link_host_reset(&h->link);
}

int simhost_identify(struct simhost *h, struct ogm_msg_identify_reply *r)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_identify}, ans;
	m.u.identify.proto_version = OGM_PROTO_VERSION;
	simhost_link_reset(h);
	int e = OGM_ERR_TIMEOUT;
	for (int i = 0; i < 5 && e == OGM_ERR_TIMEOUT; i++) {
		e = simhost_send(h, &m);
		if (!e)
			e = simhost_wait_id(h, OGM_MSG_ID_identify_reply,
			                    500000, &ans);
	}
	if (!e && r)
		*r = ans.u.identify_reply;
	return e;
}

int simhost_status(struct simhost *h, struct ogm_msg_status *st)
{
	struct ogm_msg m = {.id = OGM_MSG_ID_get_status}, ans;
	int e = OGM_ERR_TIMEOUT;
	/* the status event is not retransmitted: ask again, as a host must */
	for (int i = 0; i < 5 && e == OGM_ERR_TIMEOUT; i++) {
		e = simhost_send(h, &m);
		if (!e)
			e = simhost_wait_id(h, OGM_MSG_ID_status, 500000, &ans);
	}
	if (!e && st)
		*st = ans.u.status;
	return e;
}

int simhost_configure(struct simhost *h)
{
	struct ogm_msg m;
	int e;
	for (int a = 0; a < OGM_NAXES; a++) {
		memset(&m, 0, sizeof(m));
		m.id = OGM_MSG_ID_config_axis;
		simrig_axis_config(a, &m.u.config_axis);
		if ((e = simhost_command(h, &m, 2000000, NULL)))
			return e;
	}
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_config_safety;
	simrig_safety_config(&m.u.config_safety);
	return simhost_command(h, &m, 2000000, NULL);
}

const struct ogm_link_stats *simhost_link_stats(const struct simhost *h)
{
	return &h->link.stats;
}

uint32_t simhost_endpoint(struct simhost *h, const uint8_t *req, size_t len,
                          uint8_t *ans, size_t cap)
{
	struct simrig_buf out = {0};
	uint32_t type = sim_endpoint_get_u32(req);
	simrig_request(h->rig, type, req + SIM_ENDPOINT_HEADER,
	               len - SIM_ENDPOINT_HEADER, &out);
	uint32_t at = out.len >= SIM_ENDPOINT_HEADER
	                      ? sim_endpoint_get_u32(out.data)
	                      : 0;
	memcpy(ans, out.data, out.len < cap ? out.len : cap);
	simrig_buf_free(&out);
	pump(h);
	return at;
}

int simhost_wait_frame(struct simhost *h, uint64_t timeout_us,
                       struct sim_endpoint_frame *meta)
{
	uint64_t limit = simrig_now_us(h->rig) + timeout_us;
	for (;;) {
		struct simrig_buf *f = simrig_frames_out(h->rig);
		if (f->len >= SIM_ENDPOINT_HEADER) {
			size_t n = SIM_ENDPOINT_HEADER +
			           sim_endpoint_get_u32(f->data + 4);
			if (n > h->frame_cap) {
				uint8_t *b = realloc(h->frame, n);
				if (!b)
					return OGM_ERR_NOMEM;
				h->frame = b;
				h->frame_cap = n;
			}
			memcpy(h->frame, f->data, n);
			simrig_buf_consume(f, n);
			return sim_endpoint_dec_frame(
			        meta, h->frame + SIM_ENDPOINT_HEADER,
			        n - SIM_ENDPOINT_HEADER);
		}
		if (simrig_now_us(h->rig) >= limit)
			return OGM_ERR_TIMEOUT;
		step(h, limit);
	}
}

uint32_t simhost_events(const struct simhost *h)
{
	return h->events;
}
