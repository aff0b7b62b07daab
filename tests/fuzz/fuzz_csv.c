/* fuzz_csv.c - the directions.csv reader on arbitrary bytes
 *
 * Only OGM_ERR_PARSE (or NOMEM) may be returned; an accepted file obeys
 * every rule docs/formats.md states: at least one row, angles in range,
 * relative file names without . or .., unique directions and base names,
 * increasing line numbers. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "files/dataset.h"
#include "ogm_err.h"

static void check(int ok)
{
	if (!ok)
		abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct dataset *ds = NULL;
	char msg[512];
	int err = dataset_parse_csv((const char *)data, size, "d", &ds, msg,
	                            sizeof(msg));

	if (err) {
		check(ds == NULL);
		check(err == OGM_ERR_PARSE || err == OGM_ERR_NOMEM);
		check(strstr(msg, "directions.csv:") != NULL ||
		      err == OGM_ERR_NOMEM);
		return 0;
	}
	check(ds != NULL);
	int n = dataset_count(ds), last = 0;
	check(n >= 1 && n <= DATASET_MAX_DIRECTIONS);
	for (int i = 0; i < n; i++) {
		const struct ogm_direction *r = dataset_at(ds, i);
		check(isfinite(r->theta_deg) && r->theta_deg >= 0 &&
		      r->theta_deg <= 90);
		check(isfinite(r->phi_deg) && r->phi_deg >= -360 &&
		      r->phi_deg <= 360);
		check(r->file[0] && r->file[0] != '/' && r->base[0]);
		check(!strstr(r->file, "//") && strcmp(r->base, "..") &&
		      strcmp(r->base, "."));
		check(!strncmp(r->path, "d/", 2) &&
		      !strcmp(r->path + 2, r->file));
		check(r->line > last);
		last = r->line;
		check(dataset_find(ds, r->theta_deg, r->phi_deg) == i);
		check(dataset_find_base(ds, r->base) == i);
	}
	check(dataset_at(ds, n) == NULL);
	dataset_free(ds);
	return 0;
}
