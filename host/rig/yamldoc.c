/* yamldoc.c - libyaml documents with file:line errors (see yamldoc.h) */
#include "rig/yamldoc.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/log.h"
#include "ogm_err.h"

struct yamldoc {
	char path[1024];
	yaml_document_t doc;
};

int yamldoc_load(const char *path, struct yamldoc **out)
{
	yaml_parser_t parser;
	struct yamldoc *d;
	FILE *f = fopen(path, "rb");
	int ok;

	*out = NULL;
	if (!f) {
		log_error("%s: %s", path, strerror(errno));
		return OGM_ERR_NOT_FOUND;
	}
	d = calloc(1, sizeof *d);
	if (!d) {
		fclose(f);
		return OGM_ERR_NOMEM;
	}
	snprintf(d->path, sizeof d->path, "%s", path);
	yaml_parser_initialize(&parser);
	yaml_parser_set_input_file(&parser, f);
	ok = yaml_parser_load(&parser, &d->doc);
	if (!ok) {
		log_error("%s:%zu: malformed YAML: %s%s%s", path,
		          parser.problem_mark.line + 1,
		          parser.problem ? parser.problem : "parse error",
		          parser.context ? " " : "",
		          parser.context ? parser.context : "");
	}
	yaml_parser_delete(&parser);
	fclose(f);
	if (!ok) {
		free(d);
		return OGM_ERR_PARSE;
	}
	*out = d;
	return OGM_OK;
}

void yamldoc_free(struct yamldoc *d)
{
	if (!d)
		return;
	yaml_document_delete(&d->doc);
	free(d);
}

yaml_node_t *yamldoc_root(struct yamldoc *d)
{
	yaml_node_t *n = yaml_document_get_root_node(&d->doc);

	/* An empty document is a root of an empty plain scalar or none. */
	if (n && n->type == YAML_SCALAR_NODE && n->data.scalar.length == 0)
		return NULL;
	return n;
}

const char *yamldoc_path(const struct yamldoc *d)
{
	return d->path;
}

unsigned yamldoc_line(const yaml_node_t *n)
{
	return n ? (unsigned)n->start_mark.line + 1 : 0;
}

void yamldoc_error(const struct yamldoc *d, const yaml_node_t *node,
                   const char *fmt, ...)
{
	char msg[512];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(msg, sizeof msg, fmt, ap);
	va_end(ap);
	log_error("%s:%u: %s", d->path, yamldoc_line(node), msg);
}

int yamldoc_is_map(const struct yamldoc *d, const yaml_node_t *node,
                   const char *what)
{
	if (node && node->type == YAML_MAPPING_NODE)
		return 1;
	yamldoc_error(d, node, "%s must be a mapping (key: value lines)", what);
	return 0;
}

static const char *scalar(const yaml_node_t *n)
{
	return n && n->type == YAML_SCALAR_NODE
	               ? (const char *)n->data.scalar.value
	               : NULL;
}

int yamldoc_check_keys(const struct yamldoc *d, const yaml_node_t *map,
                       const char *what, const char *const *known)
{
	int err = OGM_OK;
	yaml_document_t *doc = (yaml_document_t *)&d->doc;

	for (yaml_node_pair_t *p = map->data.mapping.pairs.start;
	     p < map->data.mapping.pairs.top; p++) {
		yaml_node_t *k = yaml_document_get_node(doc, p->key);
		const char *ks = scalar(k);
		int found = 0;
		for (size_t i = 0; ks && known[i]; i++)
			found |= !strcmp(ks, known[i]);
		if (!found) {
			char list[400] = "";
			size_t len = 0;
			for (size_t i = 0; known[i] && len < sizeof list; i++)
				len += (size_t)snprintf(
				        list + len, sizeof list - len, "%s%s",
				        i ? ", " : "", known[i]);
			yamldoc_error(d, k,
			              "unknown key '%s' in %s (known: %s)",
			              ks ? ks : "?", what, list);
			err = OGM_ERR_PARSE;
		}
	}
	return err;
}

yaml_node_t *yamldoc_get(struct yamldoc *d, const yaml_node_t *map,
                         const char *key)
{
	if (!map || map->type != YAML_MAPPING_NODE)
		return NULL;
	for (yaml_node_pair_t *p = map->data.mapping.pairs.start;
	     p < map->data.mapping.pairs.top; p++) {
		const char *ks =
		        scalar(yaml_document_get_node(&d->doc, p->key));
		if (ks && !strcmp(ks, key))
			return yaml_document_get_node(&d->doc, p->value);
	}
	return NULL;
}

size_t yamldoc_seq_len(const yaml_node_t *seq)
{
	if (!seq || seq->type != YAML_SEQUENCE_NODE)
		return 0;
	return (size_t)(seq->data.sequence.items.top -
	                seq->data.sequence.items.start);
}

yaml_node_t *yamldoc_seq_item(struct yamldoc *d, const yaml_node_t *seq,
                              size_t i)
{
	if (i >= yamldoc_seq_len(seq))
		return NULL;
	return yaml_document_get_node(&d->doc,
	                              seq->data.sequence.items.start[i]);
}

/* A scalar that is not quoted (numbers, booleans), or NULL + error. */
static const char *plain(const struct yamldoc *d, const yaml_node_t *n,
                         const char *what, const char *type)
{
	const char *s = scalar(n);

	if (!s || n->data.scalar.style == YAML_SINGLE_QUOTED_SCALAR_STYLE ||
	    n->data.scalar.style == YAML_DOUBLE_QUOTED_SCALAR_STYLE || !*s) {
		yamldoc_error(d, n, "%s must be %s", what, type);
		return NULL;
	}
	return s;
}

int yamldoc_double(const struct yamldoc *d, const yaml_node_t *n,
                   const char *what, double min, double max, double *out)
{
	const char *s = plain(d, n, what, "a number");
	char *end;
	double v;

	if (!s)
		return OGM_ERR_PARSE;
	errno = 0;
	v = strtod(s, &end);
	if (*end || errno || !isfinite(v)) {
		yamldoc_error(d, n, "%s must be a number, not '%s'", what, s);
		return OGM_ERR_PARSE;
	}
	if (v < min || v > max) {
		yamldoc_error(d, n, "%s = %g is outside %g..%g", what, v, min,
		              max);
		return OGM_ERR_RANGE;
	}
	*out = v;
	return OGM_OK;
}

int yamldoc_long(const struct yamldoc *d, const yaml_node_t *n,
                 const char *what, long min, long max, long *out)
{
	const char *s = plain(d, n, what, "an integer");
	char *end;
	long v;

	if (!s)
		return OGM_ERR_PARSE;
	errno = 0;
	v = strtol(s, &end, 10);
	if (*end || errno) {
		yamldoc_error(d, n, "%s must be an integer, not '%s'", what, s);
		return OGM_ERR_PARSE;
	}
	if (v < min || v > max) {
		yamldoc_error(d, n, "%s = %ld is outside %ld..%ld", what, v,
		              min, max);
		return OGM_ERR_RANGE;
	}
	*out = v;
	return OGM_OK;
}

int yamldoc_bool(const struct yamldoc *d, const yaml_node_t *n,
                 const char *what, int *out)
{
	static const char *const yes[] = {"true", "yes", "on", NULL};
	static const char *const no[] = {"false", "no", "off", NULL};
	const char *s = plain(d, n, what, "true or false");

	if (!s)
		return OGM_ERR_PARSE;
	for (int i = 0; yes[i]; i++) {
		if (!strcasecmp(s, yes[i])) {
			*out = 1;
			return OGM_OK;
		}
		if (!strcasecmp(s, no[i])) {
			*out = 0;
			return OGM_OK;
		}
	}
	yamldoc_error(d, n, "%s must be true or false, not '%s'", what, s);
	return OGM_ERR_PARSE;
}

int yamldoc_string(const struct yamldoc *d, const yaml_node_t *n,
                   const char *what, char *out, size_t cap)
{
	const char *s = scalar(n);

	if (!s) {
		yamldoc_error(d, n, "%s must be a string", what);
		return OGM_ERR_PARSE;
	}
	if (strlen(s) >= cap) {
		yamldoc_error(d, n, "%s is longer than %zu characters", what,
		              cap - 1);
		return OGM_ERR_RANGE;
	}
	strcpy(out, s);
	return OGM_OK;
}

int yamldoc_seconds(const struct yamldoc *d, const yaml_node_t *n,
                    const char *what, double *out)
{
	const char *s = plain(d, n, what, "a time in seconds");
	double a, b;
	char c;

	if (!s)
		return OGM_ERR_PARSE;
	if (sscanf(s, "%lf/%lf%c", &a, &b, &c) == 2) {
		if (!(a > 0) || !(b > 0)) {
			yamldoc_error(d, n, "%s = %s must be > 0", what, s);
			return OGM_ERR_RANGE;
		}
		*out = a / b;
		return OGM_OK;
	}
	return yamldoc_double(d, n, what, 1e-6, 3600, out);
}
