/* yamldoc.c - libyaml documents with file:line errors (see yamldoc.h) */
#include "rig/yamldoc.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/number.h" // ogm_number_parse
#include "util/log.h"
#include "ogm_err.h"

struct yamldoc {
	char path[1024];
	yaml_document_t doc;
};

/* Deeper than this is not a plan or a rig file but an attack or an
 * accident; refused while streaming, so the check is linear in the file. */
#define MAX_DEPTH 32

/* The keys of one open mapping, to find duplicates when it closes. */
struct keys {
	char **key;
	size_t *line;
	size_t n, cap;
	int want_key; /* the next node of this mapping is a key */
};

/* Indices into one mapping's keys (ctx), by key, then by position, so the
 * first of equal keys is the earliest. */
static int key_cmp(const void *a, const void *b, void *ctx)
{
	char *const *key = ctx;
	size_t i = *(const size_t *)a, j = *(const size_t *)b;
	int c = strcmp(key[i], key[j]);
	return c ? c : (i > j) - (i < j);
}

/* The mapping closed: report the earliest repetition of a key, naming the
 * line of its first occurrence. O(n log n) in the mapping's size. */
static int keys_close(const char *path, struct keys *k)
{
	int err = OGM_OK;
	size_t *idx = malloc((k->n ? k->n : 1) * sizeof *idx);
	size_t dup = SIZE_MAX, first = 0;

	if (!idx) {
		err = OGM_ERR_NOMEM;
	} else {
		for (size_t i = 0; i < k->n; i++)
			idx[i] = i;
		qsort_r(idx, k->n, sizeof *idx, key_cmp, k->key);
		for (size_t i = 1, g = 0; i < k->n; i++) {
			if (strcmp(k->key[idx[i]], k->key[idx[g]])) {
				g = i; /* a new group of equal keys */
				continue;
			}
			if (idx[i] < dup) {
				dup = idx[i];
				first = idx[g];
			}
		}
		if (dup != SIZE_MAX) {
			log_error("%s:%zu: duplicate key '%s' (first at line "
			          "%zu)",
			          path, k->line[dup], k->key[dup],
			          k->line[first]);
			err = OGM_ERR_PARSE;
		}
	}
	free(idx);
	for (size_t i = 0; i < k->n; i++)
		free(k->key[i]);
	free(k->key);
	free(k->line);
	memset(k, 0, sizeof *k);
	return err;
}

static int keys_add(struct keys *k, const char *s, size_t line)
{
	if (k->n == k->cap) {
		size_t cap = k->cap ? 2 * k->cap : 16;
		char **nk = realloc(k->key, cap * sizeof *nk);
		if (!nk)
			return OGM_ERR_NOMEM;
		k->key = nk;
		size_t *nl = realloc(k->line, cap * sizeof *nl);
		if (!nl)
			return OGM_ERR_NOMEM;
		k->line = nl;
		k->cap = cap;
	}
	if (!(k->key[k->n] = strdup(s)))
		return OGM_ERR_NOMEM;
	k->line[k->n++] = line;
	return OGM_OK;
}

/* A node starts (scalar, mapping or sequence) inside the innermost
 * container: a mapping alternates key, value. Keys must be plain
 * scalars. */
static int node_start(const char *path, struct keys *stack, int depth,
                      const yaml_event_t *ev)
{
	struct keys *k = depth > 0 ? &stack[depth - 1] : NULL;
	size_t line = ev->start_mark.line + 1;

	if (!k || k->want_key < 0)
		return OGM_OK; /* a document root or a sequence item */
	if (!k->want_key) {
		k->want_key = 1;
		return OGM_OK;
	}
	k->want_key = 0;
	if (ev->type != YAML_SCALAR_EVENT) {
		log_error("%s:%zu: a key must be a plain word, not a %s", path,
		          line,
		          ev->type == YAML_MAPPING_START_EVENT ? "mapping"
		                                               : "list");
		return OGM_ERR_PARSE;
	}
	return keys_add(k, (const char *)ev->data.scalar.value, line);
}

/* What libyaml accepts but a plan or rig file must not contain: a second
 * document, tags, anchors and aliases, duplicate keys, complex keys and
 * nesting deeper than MAX_DEPTH. One streaming pass over the events, each
 * problem logged with its line. */
static int strict_pass(const char *path, FILE *f)
{
	yaml_parser_t parser;
	yaml_event_t ev;
	struct keys stack[MAX_DEPTH + 1];
	int depth = 0, docs = 0, err = OGM_OK, done = 0;

	memset(stack, 0, sizeof stack);
	yaml_parser_initialize(&parser);
	yaml_parser_set_input_file(&parser, f);
	while (!done && err == OGM_OK) {
		if (!yaml_parser_parse(&parser, &ev))
			break; /* the loader reports malformed YAML */
		size_t line = ev.start_mark.line + 1;
		const yaml_char_t *tag = NULL, *anchor = NULL;
		switch (ev.type) {
		case YAML_DOCUMENT_START_EVENT:
			if (++docs > 1) {
				log_error("%s:%zu: a second YAML document "
				          "('---'): the file must hold one",
				          path, line);
				err = OGM_ERR_PARSE;
			}
			break;
		case YAML_ALIAS_EVENT:
			log_error(
			        "%s:%zu: aliases ('*%s') are not allowed here",
			        path, line, (const char *)ev.data.alias.anchor);
			err = OGM_ERR_PARSE;
			break;
		case YAML_SCALAR_EVENT:
			tag = ev.data.scalar.tag;
			anchor = ev.data.scalar.anchor;
			err = node_start(path, stack, depth, &ev);
			break;
		case YAML_SEQUENCE_START_EVENT:
		case YAML_MAPPING_START_EVENT:
			tag = ev.type == YAML_MAPPING_START_EVENT
			              ? ev.data.mapping_start.tag
			              : ev.data.sequence_start.tag;
			anchor = ev.type == YAML_MAPPING_START_EVENT
			                 ? ev.data.mapping_start.anchor
			                 : ev.data.sequence_start.anchor;
			err = node_start(path, stack, depth, &ev);
			if (err == OGM_OK && depth == MAX_DEPTH) {
				log_error(
				        "%s:%zu: nested deeper than %d levels",
				        path, line, MAX_DEPTH);
				err = OGM_ERR_PARSE;
				break;
			}
			if (err == OGM_OK)
				stack[depth++].want_key =
				        ev.type == YAML_MAPPING_START_EVENT
				                ? 1
				                : -1;
			break;
		case YAML_SEQUENCE_END_EVENT:
		case YAML_MAPPING_END_EVENT:
			err = keys_close(path, &stack[--depth]);
			break;
		case YAML_STREAM_END_EVENT:
			done = 1;
			break;
		default:
			break;
		}
		if (err == OGM_OK && tag) {
			log_error("%s:%zu: tags ('%s') are not allowed here",
			          path, line, (const char *)tag);
			err = OGM_ERR_PARSE;
		}
		if (err == OGM_OK && anchor) {
			log_error(
			        "%s:%zu: anchors ('&%s') are not allowed here",
			        path, line, (const char *)anchor);
			err = OGM_ERR_PARSE;
		}
		yaml_event_delete(&ev);
	}
	while (depth > 0)
		keys_close(path, &stack[--depth]);
	yaml_parser_delete(&parser);
	return err;
}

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
	if ((ok = strict_pass(path, f)) != OGM_OK || fseek(f, 0, SEEK_SET)) {
		free(d);
		fclose(f);
		return ok != OGM_OK ? ok : OGM_ERR_IO;
	}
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

size_t yamldoc_map_len(const yaml_node_t *map)
{
	if (!map || map->type != YAML_MAPPING_NODE)
		return 0;
	return (size_t)(map->data.mapping.pairs.top -
	                map->data.mapping.pairs.start);
}

void yamldoc_map_pair(struct yamldoc *d, const yaml_node_t *map, size_t i,
                      yaml_node_t **key, yaml_node_t **value)
{
	const yaml_node_pair_t *p = map->data.mapping.pairs.start + i;

	*key = yaml_document_get_node(&d->doc, p->key);
	*value = yaml_document_get_node(&d->doc, p->value);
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
	double v;

	if (!s)
		return OGM_ERR_PARSE;
	if (ogm_number_parse(s, &v)) {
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
	if (!*s || *end || errno) {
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
	const char *slash = s ? strchr(s, '/') : NULL;
	char num[64];
	double a, b;

	if (!s)
		return OGM_ERR_PARSE;
	if (slash) { /* A/B: sscanf's %lf would take "inf" and hexadecimal */
		snprintf(num, sizeof num, "%.*s", (int)(slash - s), s);
		if ((size_t)(slash - s) >= sizeof num ||
		    ogm_number_parse(num, &a) ||
		    ogm_number_parse(slash + 1, &b)) {
			yamldoc_error(d, n,
			              "%s must be a number or A/B, not '%s'",
			              what, s);
			return OGM_ERR_PARSE;
		}
		if (!(a > 0) || !(b > 0) || !(a / b >= 1e-6 && a / b <= 3600)) {
			yamldoc_error(d, n, "%s = %s is outside 1e-06..3600 s",
			              what, s);
			return OGM_ERR_RANGE;
		}
		*out = a / b;
		return OGM_OK;
	}
	return yamldoc_double(d, n, what, 1e-6, 3600, out);
}
