/* fuzz_manifest.c - the manifest.json reader on arbitrary bytes
 *
 * Only PARSE, FORMAT, VERSION (or NOMEM) may be returned; an accepted
 * manifest serializes (manifest_dumps) to text that parses again to
 * the same serialization (a fixed point), and each entry is found by its
 * own key. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "files/manifest.h"
#include "ogm_err.h"

static void check(int ok)
{
	if (!ok)
		abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct manifest *m = NULL, *m2 = NULL;
	char msg[512];
	int err =
	        manifest_parse((const char *)data, size, &m, msg, sizeof(msg));

	if (err) {
		check(m == NULL);
		check(err == OGM_ERR_PARSE || err == OGM_ERR_FORMAT ||
		      err == OGM_ERR_VERSION || err == OGM_ERR_NOMEM);
		return 0;
	}
	for (int i = 0; i < manifest_count(m); i++) {
		const struct manifest_entry *e = manifest_at(m, i);
		check(e->pass[0] && e->nfiles >= 0 &&
		      e->nfiles <= MANIFEST_MAX_FILES);
		check(e->nexposures >= 0 &&
		      e->nexposures <= MANIFEST_MAX_EXPOSURES);
		check(manifest_find(m, e->pass, e->theta_deg, e->phi_deg) == e);
	}
	char *s1 = manifest_dumps(m);
	if (s1) {
		check(manifest_parse(s1, strlen(s1), &m2, msg, sizeof(msg)) ==
		      OGM_OK);
		check(manifest_count(m2) == manifest_count(m));
		char *s2 = manifest_dumps(m2);
		check(!s2 || !strcmp(s1, s2));
		free(s2);
		manifest_free(m2);
		free(s1);
	}
	manifest_free(m);
	return 0;
}
