/* exr_agree.c - how two trees of EXR images agree: a measuring tool, not
 * a test (docs/capture.md quotes its numbers for `ogm demo --camera
 * gphoto2` against `ogm demo`)
 *
 *   exr_agree DIR_A DIR_B
 *
 * For every .exr under DIR_A that DIR_B also has, per folder: the number
 * of images and finite samples (channels of the same name), the relative
 * difference of the means (mean B / mean A - 1), the rms difference per
 * sample relative to the mean of A, and A's own spread (the mean over its
 * planes of std / mean: for a uniform target like the white plate that is
 * its noise, and two independent noise draws differ by sqrt(2) x it). Exit status 1 when nothing could
 * be compared. Our-code-only (it reads through common/exr.c).
 */
#define _XOPEN_SOURCE 700
#include <ftw.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/exr.h"

struct group {
	char dir[256];
	unsigned images;
	double n, sa, sb, sd2;
	double cv, ncv; /* sum and count of A's per-plane std / mean */
};

static struct group groups[64];
static unsigned ngroups;
static const char *root_a, *root_b;

static struct group *group_of(const char *rel)
{
	char dir[256];
	const char *slash = strrchr(rel, '/');
	size_t n = slash ? (size_t)(slash - rel) : 0;

	if (n >= sizeof(dir))
		n = sizeof(dir) - 1;
	memcpy(dir, rel, n);
	dir[n] = 0;
	for (unsigned i = 0; i < ngroups; i++)
		if (!strcmp(groups[i].dir, dir))
			return &groups[i];
	if (ngroups == sizeof(groups) / sizeof(groups[0]))
		return NULL;
	snprintf(groups[ngroups].dir, sizeof(groups[0].dir), "%s", dir);
	return &groups[ngroups++];
}

static void compare(const char *rel, struct ogm_exr *a, struct ogm_exr *b)
{
	struct group *g = group_of(rel);
	size_t np = (size_t)ogm_exr_width(a) * (size_t)ogm_exr_height(a);

	if (!g || ogm_exr_width(a) != ogm_exr_width(b) ||
	    ogm_exr_height(a) != ogm_exr_height(b))
		return;
	g->images++;
	for (int c = 0; c < ogm_exr_channel_count(a); c++) {
		const char *name = ogm_exr_channel_name(a, c);
		const float *pa = ogm_exr_plane_const(a, name);
		const float *pb = ogm_exr_plane_const(b, name);
		/* masks and weights are not measurements */
		if (!pa || !pb || strchr(name, '.') || !strcmp(name, "valid") ||
		    !strcmp(name, "mask"))
			continue;
		double s1 = 0, s2 = 0, k = 0;
		for (size_t i = 0; i < np; i++) {
			if (!isfinite(pa[i]) || !isfinite(pb[i]))
				continue;
			s1 += pa[i];
			s2 += (double)pa[i] * pa[i];
			k++;
			g->n++;
			g->sa += pa[i];
			g->sb += pb[i];
			g->sd2 += ((double)pa[i] - pb[i]) *
			          ((double)pa[i] - pb[i]);
		}
		if (k > 1 && s1 != 0) {
			double m = s1 / k;
			g->cv += sqrt(fmax(s2 / k - m * m, 0)) / fabs(m);
			g->ncv++;
		}
	}
}

static int visit(const char *path, const struct stat *sb, int type,
                 struct FTW *ftw)
{
	const char *rel = path + strlen(root_a) + 1;
	char other[4096], msg[256];
	struct ogm_exr *a = NULL, *b = NULL;
	size_t n = strlen(path);

	(void)sb;
	(void)ftw;
	if (type != FTW_F || n < 4 || strcmp(path + n - 4, ".exr"))
		return 0;
	snprintf(other, sizeof(other), "%s/%s", root_b, rel);
	if (!ogm_exr_read(path, &a, msg, sizeof(msg)) &&
	    !ogm_exr_read(other, &b, msg, sizeof(msg)))
		compare(rel, a, b);
	ogm_exr_free(a);
	ogm_exr_free(b);
	return 0;
}

int main(int argc, char **argv)
{
	int any = 0;

	if (argc != 3) {
		fprintf(stderr, "usage: exr_agree DIR_A DIR_B\n");
		return 2;
	}
	root_a = argv[1];
	root_b = argv[2];
	if (nftw(root_a, visit, 16, FTW_PHYS)) {
		perror(root_a);
		return 1;
	}
	printf("%-28s %7s %10s %12s %12s %12s\n", "folder", "images", "samples",
	       "mean diff", "rms diff", "A spread");
	for (unsigned i = 0; i < ngroups; i++) {
		struct group *g = &groups[i];
		double ma = g->sa / g->n;
		if (!g->n || ma == 0)
			continue;
		any = 1;
		printf("%-28s %7u %10.0f %+11.3f%% %11.3f%% %11.3f%%\n", g->dir,
		       g->images, g->n, 100 * (g->sb / g->sa - 1),
		       100 * sqrt(g->sd2 / g->n) / fabs(ma),
		       g->ncv ? 100 * g->cv / g->ncv : 0);
	}
	return any ? 0 : 1;
}
