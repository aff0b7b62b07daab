/* fuzz_link.c - both link ends driven by an arbitrary script
 *
 * Each input byte is an operation (low 3 bits) with an argument (high 5):
 * host sends a command, bytes of the input are injected into either end
 * (forged or garbage frames), captured frames are carried between the ends
 * (optionally corrupted), time advances and the host polls, the controller
 * sends an event, either end restarts. Checked: every write is exactly one
 * well-formed frame; the window, timer and RTO stay within their limits;
 * delivered payloads fit a frame; commands carried only over the captured
 * channel (nothing forged) run in the order they were sent; the host is
 * never both in the BOOT handshake and in contact; and it reports no peer
 * reset unless the controller restarted or bytes not from the controller
 * (forged or corrupted) reached the host. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ogm_link.h"

static void check(int ok)
{
	if (!ok)
		abort();
}

struct wire {
	uint8_t buf[4096];
	size_t n;
};

static void wire_write(void *ctx, const uint8_t *b, size_t len)
{
	struct wire *w = ctx;
	struct ogm_frame_decoder d;
	struct ogm_frame f;
	int got;

	/* one write = one complete frame */
	ogm_frame_decoder_init(&d);
	check(ogm_frame_decode(&d, b, len, &f, &got) == len && got);
	if (w->n + len <= sizeof(w->buf)) {
		memcpy(w->buf + w->n, b, len);
		w->n += len;
	}
}

struct run {
	uint32_t next_cmd; /* value of the next command the host sends */
	uint32_t last_exec;
	int forged;       /* bytes not from the other end were injected */
	int host_tainted; /* ... into the host, or the controller restarted */
	int executed;
};

static void ctrl_deliver(void *ctx, const uint8_t *p, size_t len)
{
	struct run *r = ctx;
	uint32_t v = 0;

	check(len <= OGM_FRAME_PAYLOAD_MAX);
	if (len == sizeof(v) && !r->forged) {
		memcpy(&v, p, sizeof(v));
		check(!r->executed || v > r->last_exec); /* in order */
		r->last_exec = v;
		r->executed = 1;
	}
}

static void host_deliver(void *ctx, const uint8_t *p, size_t len)
{
	(void)ctx;
	(void)p;
	check(len <= OGM_FRAME_PAYLOAD_MAX);
}

static void invariants(const struct ogm_link_host *h)
{
	unsigned inf = ogm_link_host_in_flight(h);

	check(inf <= OGM_LINK_WINDOW);
	check(h->synced || inf <= 1);
	check((ogm_link_host_deadline(h) != 0) == (inf != 0));
	check(h->rto_us >= OGM_LINK_RTO_MIN_US &&
	      h->rto_us <= OGM_LINK_RTO_MAX_US);
	/* in the BOOT handshake, or in contact, never both */
	check(!(h->contact && h->peer_boot));
	check(h->stats.peer_resets >= h->peer_reset);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static struct ogm_link_host h;
	static struct ogm_link_ctrl c;
	static struct wire hw, cw;
	struct run r = {0};
	uint64_t now = 1;

	hw.n = cw.n = 0;
	ogm_link_host_init(&h, wire_write, &hw);
	ogm_link_ctrl_init(&c, wire_write, &cw);
	for (size_t i = 0; i < size; i++) {
		unsigned op = data[i] & 7, arg = data[i] >> 3;
		size_t k = arg < size - i - 1 ? arg : size - i - 1;

		switch (op) {
		case 0: /* the host sends the next command */
			if (ogm_link_host_send(&h, (const uint8_t *)&r.next_cmd,
			                       4, now) == 0)
				r.next_cmd++;
			break;
		case 1: /* forged bytes into the controller */
			r.forged = 1;
			ogm_link_ctrl_rx(&c, data + i + 1, k, ctrl_deliver, &r);
			i += k;
			break;
		case 2: /* forged bytes into the host */
			r.host_tainted = 1;
			ogm_link_host_rx(&h, data + i + 1, k, now, host_deliver,
			                 NULL);
			i += k;
			break;
		case 3: /* carry host -> controller; odd arg: drop instead */
			if (!(arg & 1))
				ogm_link_ctrl_rx(&c, hw.buf, hw.n, ctrl_deliver,
				                 &r);
			hw.n = 0;
			break;
		case 4: /* carry controller -> host, arg 1: corrupt a byte */
			if (arg == 1 && cw.n) {
				cw.buf[cw.n / 2] ^= 0x40;
				r.host_tainted = 1;
			}
			ogm_link_host_rx(&h, cw.buf, cw.n, now, host_deliver,
			                 NULL);
			cw.n = 0;
			break;
		case 5: /* time passes */
			now += (uint64_t)arg * arg * 1000;
			ogm_link_host_poll(&h, now);
			break;
		case 6: /* an event */
			ogm_link_ctrl_send(&c, data + i,
			                   arg % 8 < size - i ? arg % 8
			                                      : size - i);
			break;
		case 7: /* a restart */
			if (arg & 1) {
				ogm_link_host_reset(&h);
				r.forged = 1; /* renumbering may repeat one */
			} else {
				ogm_link_ctrl_init(&c, wire_write, &cw);
				r.forged = 1; /* a reboot forgets what ran */
				r.host_tainted = 1;
			}
			break;
		}
		invariants(&h);
		check(r.host_tainted || h.stats.peer_resets == 0);
	}
	return 0;
}
