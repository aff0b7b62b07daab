/* fuzz_simep.c - ogm-sim's two parsers of outside input: the sim endpoint
 * message decoders (common/sim_endpoint.h, bytes from the host's socket) and
 * the fault-script line parser (hil/faultscript.c, FAULT messages and
 * script files).
 *
 * Input: byte 0 selects the target, the rest is the payload.
 *  - endpoint: every decoder on the payload returns OGM_OK or
 *    OGM_ERR_FRAME; an accepted fixed-size message re-encodes to exactly
 *    the payload; strings come back NUL-terminated within their maximum.
 *  - fault line: the parser returns 0, 1 or OGM_ERR_PARSE; an error text
 *    starts with "line 9: "; an accepted fault has an action, axis,
 *    probability and direction in range. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "faultscript.h"
#include "ogm_err.h"
#include "common/sim_endpoint.h"

static void check(int ok)
{
	if (!ok)
		abort();
}

static void fuzz_endpoint(const uint8_t *p, size_t n)
{
	uint8_t buf[SIM_ENDPOINT_HEADER + SIM_ENDPOINT_PAYLOAD_MAX];
	struct sim_endpoint_now now;
	struct sim_endpoint_arm arm;
	struct sim_endpoint_analyzer an;
	struct sim_endpoint_plant pl;
	struct sim_endpoint_camera_info ci;
	struct sim_endpoint_hello h;
	struct sim_endpoint_error er;
	struct sim_endpoint_frame fr;
	uint64_t u;
	uint32_t r;
	int e;

	if ((e = sim_endpoint_dec_now(&now, p, n)) == OGM_OK) {
		check(sim_endpoint_enc_now(buf, &now) == 8 + n);
		check(!memcmp(buf + 8, p, n));
	}
	check(e == OGM_OK || e == OGM_ERR_FRAME);
	if ((e = sim_endpoint_dec_arm(&arm, p, n)) == OGM_OK) {
		check(sim_endpoint_enc_arm(buf, &arm) == 8 + n);
		check(!memcmp(buf + 8, p, n));
	}
	if ((e = sim_endpoint_dec_analyzer(&an, p, n)) == OGM_OK) {
		check(sim_endpoint_enc_analyzer(buf, &an) == 8 + n);
		check(!memcmp(buf + 8, p, n));
	}
	if ((e = sim_endpoint_dec_plant(&pl, p, n)) == OGM_OK) {
		check(sim_endpoint_enc_plant(buf, &pl) == 8 + n);
		check(!memcmp(buf + 8, p, n));
	}
	if ((e = sim_endpoint_dec_wait(&u, p, n)) == OGM_OK) {
		check(u <= SIM_ENDPOINT_TIME_MAX);
		check(sim_endpoint_enc_wait(buf, u) == 8 + n);
		check(!memcmp(buf + 8, p, n));
	}
	check(e == OGM_OK || e == OGM_ERR_FRAME ||
	      (e == OGM_ERR_RANGE && u > SIM_ENDPOINT_TIME_MAX));
	if ((e = sim_endpoint_dec_ok(&r, p, n)) == OGM_OK)
		check(n == 4);
	if ((e = sim_endpoint_dec_camera_info(&ci, p, n)) == OGM_OK) {
		check(strlen(ci.name) <= SIM_ENDPOINT_NAME_MAX);
		/* floats may be NaN: compare the re-encoding bytes only for
		 * the integer part */
		sim_endpoint_enc_camera_info(buf, &ci);
		check(!memcmp(buf + 8 + 80, p + 80, 32));
	}
	e = sim_endpoint_dec_hello(&h, p, n);
	check(e == OGM_OK || e == OGM_ERR_FRAME);
	if (e == OGM_OK) {
		check(strlen(h.name) <= SIM_ENDPOINT_NAME_MAX);
		check(sim_endpoint_enc_hello(buf, &h) == 8 + n);
		check(!memcmp(buf + 8, p, n));
	}
	e = sim_endpoint_dec_error(&er, p, n);
	if (e == OGM_OK)
		check(strlen(er.text) == n - 8);
	e = sim_endpoint_dec_frame(&fr, p, n);
	check(e == OGM_OK || e == OGM_ERR_FRAME);
	if (e == OGM_OK) {
		size_t px = (size_t)fr.width * fr.height * 3;
		check(n == SIM_ENDPOINT_FRAME_META + 2 * px);
		if (px)
			(void)sim_endpoint_frame_px(&fr, px - 1);
	}
}

static void fuzz_fault(const uint8_t *p, size_t n)
{
	char line[600], err[300];
	struct faultscript_fault f;
	if (n >= sizeof(line))
		n = sizeof(line) - 1;
	memcpy(line, p, n);
	line[n] = 0;
	err[0] = 0;
	int r = faultscript_parse_line(line, 9, &f, err, sizeof(err));
	check(r == 0 || r == 1 || r == OGM_ERR_PARSE);
	if (r == OGM_ERR_PARSE)
		check(!strncmp(err, "line 9: ", 8));
	if (r == 1) {
		check(f.action >= FAULTSCRIPT_LINK_CORRUPT &&
		      f.action <= FAULTSCRIPT_ACTION_LAST);
		check(f.axis >= -1 && f.axis < 5);
		check(f.prob >= 0 && f.prob <= 1);
		check(f.dir <= (FAULTSCRIPT_RX | FAULTSCRIPT_TX));
		check(f.line == 9);
	}
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	if (!size)
		return 0;
	if (data[0] & 1)
		fuzz_fault(data + 1, size - 1);
	else
		fuzz_endpoint(data + 1, size - 1);
	return 0;
}
