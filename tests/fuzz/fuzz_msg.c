/* fuzz_msg.c - the message decoder and encoder on arbitrary bytes
 *
 *  - decode: only OGM_OK, OGM_ERR_FRAME or OGM_ERR_UNKNOWN_MSG; an accepted
 *    message re-encodes to exactly the input bytes;
 *  - encode: a struct filled with arbitrary bytes (strings possibly without
 *    NUL) and an arbitrary capacity gives a length <= cap or an exact error,
 *    never writes past cap, and a successful encoding decodes back. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ogm_err.h"
#include "ogm_frame.h"
#include "ogm_msg.h"

static void check(int ok)
{
	if (!ok)
		abort();
}

static void fuzz_decode(const uint8_t *data, size_t size)
{
	struct ogm_msg m;
	uint8_t buf[OGM_MSG_MAX];
	int r = ogm_msg_decode(&m, data, size);

	if (r == OGM_ERR_UNKNOWN_MSG) {
		check(size > 0 && ogm_msg_name(data[0]) == NULL);
		return;
	}
	check(r == OGM_OK || r == OGM_ERR_FRAME);
	if (r != OGM_OK)
		return;
	check(ogm_msg_name(m.id) != NULL && ogm_msg_dir(m.id) >= 0);
	check(size <= ogm_msg_max_len(m.id) && size <= OGM_MSG_MAX);
	int n = ogm_msg_encode(&m, buf, sizeof(buf));
	check(n == (int)size && !memcmp(buf, data, size));
}

static void fuzz_encode(const uint8_t *data, size_t size)
{
	struct ogm_msg m, back;
	uint8_t buf[OGM_MSG_MAX + 16];

	if (size < 2)
		return;
	size_t cap = data[0] % (OGM_MSG_MAX + 1);
	memset(&m, 0, sizeof(m));
	memcpy(&m, data + 1, size - 1 < sizeof(m) ? size - 1 : sizeof(m));
	memset(buf, 0xa5, sizeof(buf));
	int n = ogm_msg_encode(&m, buf, cap);
	for (size_t i = cap; i < sizeof(buf); i++)
		check(buf[i] == 0xa5);
	if (!ogm_msg_name(m.id)) {
		check(n == OGM_ERR_UNKNOWN_MSG);
		return;
	}
	check(n == OGM_ERR_RANGE || n == OGM_ERR_OVERFLOW ||
	      (n > 0 && (size_t)n <= cap));
	if (n < 0)
		return;
	check(ogm_msg_decode(&back, buf, (size_t)n) == OGM_OK);
	uint8_t again[OGM_MSG_MAX];
	check(ogm_msg_encode(&back, again, sizeof(again)) == n &&
	      !memcmp(again, buf, (size_t)n));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	fuzz_decode(data, size);
	fuzz_encode(data, size);
	return 0;
}
