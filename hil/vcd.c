/* vcd.c - Value Change Dump writer */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ogm_err.h"
#include "vcd.h"
#include "common/version.h" // OGM_VERSION

struct vcd {
	FILE *f;
	int nsig;
	char name[VCD_MAX_SIGNALS][32];
	int level[VCD_MAX_SIGNALS];
	int started;   /* header written */
	uint64_t t;    /* time of the last "#t" line */
	int t_written; /* a "#t" line exists */
	uint64_t reordered;
};

struct vcd *vcd_open(const char *path)
{
	struct vcd *v = calloc(1, sizeof(*v));
	if (!v)
		return NULL;
	v->f = fopen(path, "w");
	if (!v->f) {
		free(v);
		return NULL;
	}
	return v;
}

int vcd_add_signal(struct vcd *v, const char *name, int initial)
{
	if (v->started)
		return OGM_ERR_STATE;
	if (v->nsig >= VCD_MAX_SIGNALS)
		return OGM_ERR_RANGE;
	snprintf(v->name[v->nsig], sizeof(v->name[0]), "%s", name);
	v->level[v->nsig] = !!initial;
	return v->nsig++;
}

/* Identifier code of signal i: one printable character from '!'. */
static char code(int i)
{
	return (char)('!' + i);
}

static void header(struct vcd *v)
{
	fprintf(v->f, "$version ogm-sim %s $end\n", OGM_VERSION);
	fprintf(v->f, "$timescale 1us $end\n$scope module ogm $end\n");
	for (int i = 0; i < v->nsig; i++)
		fprintf(v->f, "$var wire 1 %c %s $end\n", code(i), v->name[i]);
	fprintf(v->f, "$upscope $end\n$enddefinitions $end\n#0\n$dumpvars\n");
	for (int i = 0; i < v->nsig; i++)
		fprintf(v->f, "%d%c\n", v->level[i], code(i));
	fprintf(v->f, "$end\n");
	v->started = 1;
	v->t_written = 1;
	v->t = 0;
}

void vcd_change(struct vcd *v, int id, int level, uint64_t t_us)
{
	if (id < 0 || id >= v->nsig)
		return;
	if (!v->started)
		header(v);
	level = !!level;
	if (v->level[id] == level)
		return;
	v->level[id] = level;
	if (t_us < v->t) {
		v->reordered++;
		t_us = v->t;
	}
	if (t_us != v->t || !v->t_written) {
		fprintf(v->f, "#%llu\n", (unsigned long long)t_us);
		v->t = t_us;
		v->t_written = 1;
	}
	fprintf(v->f, "%d%c\n", level, code(id));
}

uint64_t vcd_reordered(const struct vcd *v)
{
	return v->reordered;
}

int vcd_close(struct vcd *v)
{
	if (!v)
		return OGM_OK;
	if (!v->started)
		header(v);
	int bad = ferror(v->f);
	if (fclose(v->f))
		bad = 1;
	free(v);
	return bad ? OGM_ERR_IO : OGM_OK;
}
