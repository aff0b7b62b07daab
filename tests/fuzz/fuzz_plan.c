/* fuzz_plan.c - the plan and rig-file parser (host/rig/yamldoc.c, plan.c,
 * rig.c) on any bytes
 *
 * Input: byte 0 selects plan or rig file, the rest is the file. The parser
 * must return OGM_OK or a negative ogm_err and leak nothing; an accepted
 * plan must pass its own consistency (directions within the plan's
 * ranges, exposures positive) and survive plan_check against the default
 * rig without crashing. Deep nesting must be refused fast: libFuzzer's
 * -timeout catches a parser that is not linear. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <unistd.h>

#include "ogm_err.h"
#include "rig/plan.h"
#include "rig/rig.h"
#include "util/log.h"

static void check(int ok)
{
	if (!ok)
		abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static int quiet;
	char path[64];
	int fd, err;

	if (!quiet) {
		log_set_level(LOG_ERROR); /* parse errors are expected */
		quiet = 1;
	}
	if (size < 1)
		return 0;
	fd = memfd_create("plan", MFD_CLOEXEC);
	check(fd >= 0);
	check(write(fd, data + 1, size - 1) == (ssize_t)(size - 1));
	snprintf(path, sizeof path, "/proc/self/fd/%d", fd);
	if (data[0] & 1) {
		struct rig r;
		err = rig_load(&r, path);
		check(err == OGM_OK || (err < 0 && err >= OGM_ERR_AXIS));
	} else {
		struct plan p;
		struct rig r;
		err = plan_load(&p, path); /* initialises p, also on failure */
		check(err == OGM_OK || (err < 0 && err >= OGM_ERR_AXIS));
		if (err == OGM_OK) {
			rig_defaults(&r);
			err = plan_check(&p, &r, 1, 60000000);
			check(err <= 0);
		}
		plan_clear(&p);
	}
	close(fd);
	return 0;
}
