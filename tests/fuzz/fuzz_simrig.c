/* fuzz_simrig.c - ogm-sim's rig behind its endpoint: any sequence of
 * endpoint requests, link bytes and WAITs, with clock values at the limits
 * of their type
 *
 * Input: records [kind][len][len bytes]. kind % 4: 0 = WAIT (8 bytes:
 * until_us; 1 byte: an index into the limit table below), 1 = an endpoint
 * request (first byte picks the type, the rest is its payload), 2 = bytes
 * on the controller link, 3 = a fault-script line. Requests are handled
 * as `ogm-sim serve` does (WAIT decoded first, refused out of range). The
 * rig must never crash or trip a sanitizer, every answer must decode, and
 * virtual time never goes backwards nor past SIM_ENDPOINT_TIME_MAX.
 *
 * A WAIT far ahead runs the rig event by event; once link bytes or faults
 * may have started periodic work, accepted WAITs are capped at 10 s ahead
 * so one input cannot simulate centuries of step pulses. Before that the
 * whole range up to the limit is run. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "common/sim_endpoint.h"
#include "ogm_err.h"
#include "simrig.h"

static void check(int ok)
{
	if (!ok)
		abort();
}

static const uint64_t limits[] = {
        0,
        1,
        SIM_ENDPOINT_TIME_MAX - 1,
        SIM_ENDPOINT_TIME_MAX,
        SIM_ENDPOINT_TIME_MAX + 1,
        (uint64_t)1 << 63,
        UINT64_MAX - 1,
        UINT64_MAX,
        UINT32_MAX,
        (uint64_t)UINT32_MAX + 1,
};

static const uint32_t types[] = {
        SIM_ENDPOINT_HELLO,
        SIM_ENDPOINT_ARM,
        SIM_ENDPOINT_CAMERA_INFO_GET,
        SIM_ENDPOINT_DISARM,
        SIM_ENDPOINT_SET_SAMPLE,
        SIM_ENDPOINT_SET_ANALYZER,
        SIM_ENDPOINT_FAULT,
        SIM_ENDPOINT_PLANT_GET,
        SIM_ENDPOINT_WAIT,
        0x7777,
};

/* Every message in b decodes as its type says; b is then emptied. */
static void check_answers(struct simrig_buf *b)
{
	size_t at = 0;
	while (at < b->len) {
		check(b->len - at >= SIM_ENDPOINT_HEADER);
		uint32_t type = sim_endpoint_get_u32(b->data + at);
		uint32_t n = sim_endpoint_get_u32(b->data + at + 4);
		check(n <= sim_endpoint_payload_max(type));
		check(b->len - at - SIM_ENDPOINT_HEADER >= n);
		const uint8_t *p = b->data + at + SIM_ENDPOINT_HEADER;
		struct sim_endpoint_error er;
		struct sim_endpoint_now now;
		if (type == SIM_ENDPOINT_ERROR) {
			check(sim_endpoint_dec_error(&er, p, n) == OGM_OK);
			check(er.err < 0);
		} else if (type == SIM_ENDPOINT_NOW) {
			check(sim_endpoint_dec_now(&now, p, n) == OGM_OK);
			check(now.now_us <= SIM_ENDPOINT_TIME_MAX);
		}
		at += SIM_ENDPOINT_HEADER + n;
	}
	b->len = 0;
}

static void wait_until(struct simrig *r, uint64_t until, int capped,
                       struct simrig_buf *out)
{
	uint8_t payload[8];
	uint64_t t;
	uint64_t before = simrig_now_us(r);

	sim_endpoint_put_u64(payload, until);
	if (sim_endpoint_dec_wait(&t, payload, 8) != OGM_OK) {
		check(until > SIM_ENDPOINT_TIME_MAX);
		simrig_request(r, SIM_ENDPOINT_WAIT, payload, 8, out);
		check(out->len > 0); /* refused with an ERROR */
	} else {
		if (capped && t > before + 10000000)
			t = before + 10000000;
		uint32_t fl = simrig_run(r, t, 1);
		simrig_now(r, fl, out);
	}
	check(simrig_now_us(r) >= before);
	check(simrig_now_us(r) <= SIM_ENDPOINT_TIME_MAX);
	/* the limit is also a limit for a caller that skips the decoder */
	if (until > SIM_ENDPOINT_TIME_MAX && !capped) {
		simrig_run(r, until, 1);
		check(simrig_now_us(r) <= SIM_ENDPOINT_TIME_MAX);
	}
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct simrig_opts o;
	struct simrig *r;
	struct simrig_buf out = {0};
	char err[256];
	int busy = 0; /* link bytes or faults seen: cap the WAITs */

	simrig_opts_default(&o);
	o.cam.max_width = o.cam.max_height = 16;
	check(simrig_new(&o, &r, err, sizeof err) == OGM_OK);
	for (size_t i = 0; i + 2 <= size;) {
		uint8_t kind = data[i] % 4, n = data[i + 1];
		const uint8_t *p = data + i + 2;
		if (n > size - i - 2)
			n = (uint8_t)(size - i - 2);
		i += 2 + (size_t)n;
		if (kind == 0) {
			uint64_t until = simrig_now_us(r) + (n ? p[0] : 0);
			if (n == 1)
				until = limits[p[0] % (sizeof limits /
				                       sizeof *limits)];
			else if (n >= 8)
				until = sim_endpoint_get_u64(p);
			wait_until(r, until, busy, &out);
		} else if (kind == 1 && n >= 1) {
			uint32_t type =
			        types[p[0] % (sizeof types / sizeof *types)];
			if (type == SIM_ENDPOINT_WAIT) {
				wait_until(r,
				           n >= 9 ? sim_endpoint_get_u64(p + 1)
				                  : UINT64_MAX,
				           busy, &out);
			} else {
				busy |= type == SIM_ENDPOINT_FAULT;
				simrig_request(r, type, p + 1, n - 1u, &out);
			}
		} else if (kind == 2) {
			busy = 1;
			simrig_link_write(r, p, n);
		} else if (kind == 3) {
			char line[256];
			memcpy(line, p, n);
			line[n] = 0;
			busy = 1;
			simrig_fault(r, line, err, sizeof err);
		}
		check_answers(&out);
		simrig_link_out(r)->len = 0;
		simrig_frames_out(r)->len = 0;
	}
	free(out.data);
	simrig_free(r);
	return 0;
}
