/* protodoc.c - the generated parts of docs/protocol.md
 *
 * Prints the message table (from OGM_MSG_TABLE) and the error table (from
 * OGM_ERR_TABLE) as Markdown, and checks or rewrites the sections of a
 * Markdown file between the markers
 *     <!-- BEGIN GENERATED messages -->  ...  <!-- END GENERATED messages -->
 *     <!-- BEGIN GENERATED errors -->    ...  <!-- END GENERATED errors -->
 *
 *   protodoc messages|errors       print one section
 *   protodoc --check FILE          exit 1 if FILE's sections differ
 *   protodoc --write FILE          rewrite FILE's sections in place
 * The ctest protocol.doc runs --check on docs/protocol.md; the build target
 * `protocol-doc` runs --write. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ogm_err.h"
#include "ogm_frame.h"
#include "ogm_msg.h"

/* A growing string (host tool: heap and stdio are fine here). */
struct buf {
	char *s;
	size_t len, cap;
};

static void put(struct buf *b, const char *fmt, ...)
        __attribute__((format(printf, 2, 3)));

static void put(struct buf *b, const char *fmt, ...)
{
	va_list ap;
	int n;

	for (;;) {
		va_start(ap, fmt);
		n = vsnprintf(b->s ? b->s + b->len : NULL,
		              b->s ? b->cap - b->len : 0, fmt, ap);
		va_end(ap);
		if (n < 0)
			abort();
		if (b->s && b->len + (size_t)n < b->cap)
			break;
		b->cap = (b->cap + (size_t)n + 1) * 2;
		b->s = realloc(b->s, b->cap);
		if (!b->s)
			abort();
	}
	b->len += (size_t)n;
}

#define STR_(x) #x
#define XSTR(x) STR_(x)

/* Summary: one row per message. */
#define SUM_MSG(name, id, dir, doc, fields)                                    \
	put(b, "| `" #id "` | `%s` | %s | %zu | %s |\n", #name,                \
	    (dir) == OGM_H2C ? "host → ctrl" : "ctrl → host",                  \
	    ogm_msg_max_len(id), doc);

/* Field table per message. */
#define ROW_F(type, name, doc)                                                 \
	put(b, "| `%s` | %s | %s |\n", #name, #type, doc);
#define ROW_A(type, name, count, doc)                                          \
	put(b, "| `%s` | %s[%d] | %s |\n", #name, #type, (int)(count), doc);
#define ROW_S(name, max, doc)                                                  \
	put(b, "| `%s` | str, ≤ %d chars | %s |\n", #name, (int)(max), doc);
#define FIELDS_MSG(name, id, dir, doc, fields)                                 \
	put(b, "\n#### `" #id "` %s\n\n%s; %s, %zu bytes at most.\n\n", #name, \
	    doc,                                                               \
	    (dir) == OGM_H2C ? "command, host → controller"                  \
	                     : "event, controller → host",                     \
	    ogm_msg_max_len(id));                                              \
	if (ogm_msg_max_len(id) > 1) {                                         \
		put(b, "| field | type | meaning |\n|---|---|---|\n");         \
		fields                                                         \
	} else {                                                               \
		put(b, "No fields: the id byte alone.\n");                     \
	}

static void gen_messages(struct buf *b)
{
	put(b,
	    "Protocol version %d, dictionary hash `0x%08x` "
	    "(CRC-32 of `ogm_msg_dict()`).\n\n",
	    OGM_PROTO_VERSION, (unsigned)ogm_msg_dict_hash());
	put(b, "| id | message | direction | max bytes | meaning |\n"
	       "|---|---|---|---|---|\n");
	OGM_MSG_TABLE(SUM_MSG, , , )
	OGM_MSG_TABLE(FIELDS_MSG, ROW_F, ROW_A, ROW_S)
}

static void gen_errors(struct buf *b)
{
	put(b, "| code | name | meaning |\n|---|---|---|\n");
#define ERR_ROW(name, value, text)                                             \
	put(b, "| %d | `%s` | %s |\n", value, #name, text);
	OGM_ERR_TABLE(ERR_ROW)
#undef ERR_ROW
}

static const struct section {
	const char *name;
	void (*gen)(struct buf *);
} sections[] = {
        {"messages", gen_messages},
        {"errors", gen_errors},
};
#define NSECTIONS (sizeof(sections) / sizeof(sections[0]))

static char *slurp(const char *path, size_t *len)
{
	FILE *f = fopen(path, "rb");
	struct buf b = {0};
	char chunk[4096];
	size_t n;

	if (!f) {
		perror(path);
		return NULL;
	}
	put(&b, "%s", "");
	while ((n = fread(chunk, 1, sizeof(chunk), f)) > 0)
		put(&b, "%.*s", (int)n, chunk);
	fclose(f);
	*len = b.len;
	return b.s;
}

/* Check (write == 0) or rewrite the generated sections of path. */
static int process(const char *path, int write)
{
	size_t len;
	char *doc = slurp(path, &len);
	struct buf out = {0};
	int differ = 0;

	if (!doc)
		return 2;
	put(&out, "%s", "");
	const char *p = doc;
	for (size_t i = 0; i < NSECTIONS; i++) {
		char begin[128], end[128];
		snprintf(begin, sizeof(begin), "<!-- BEGIN GENERATED %s -->\n",
		         sections[i].name);
		snprintf(end, sizeof(end), "<!-- END GENERATED %s -->",
		         sections[i].name);
		const char *b = strstr(p, begin),
		           *e = b ? strstr(b, end) : NULL;
		if (!b || !e) {
			fprintf(stderr,
			        "%s: no section '%s' (markers %s ... %s)\n",
			        path, sections[i].name, begin, end);
			free(doc);
			free(out.s);
			return 2;
		}
		b += strlen(begin);
		struct buf gen = {0};
		put(&gen, "%s", "");
		sections[i].gen(&gen);
		int d = (size_t)(e - b) != gen.len || memcmp(b, gen.s, gen.len);
		differ |= d;
		if (d && !write) {
			fprintf(stderr,
			        "%s: section '%s' differs from the code; "
			        "regenerate it with `cmake --build BUILD "
			        "--target protocol-doc`. Expected:\n%s",
			        path, sections[i].name, gen.s);
		}
		put(&out, "%.*s%s", (int)(b - p), p, gen.s);
		p = e;
		free(gen.s);
	}
	put(&out, "%s", p);
	int rc = differ && !write;
	if (write && differ) {
		FILE *f = fopen(path, "wb");
		if (!f || fwrite(out.s, 1, out.len, f) != out.len ||
		    fclose(f)) {
			perror(path);
			rc = 2;
		} else {
			fprintf(stderr, "%s: rewritten\n", path);
		}
	}
	free(doc);
	free(out.s);
	return rc;
}

int main(int argc, char **argv)
{
	if (argc == 3 && !strcmp(argv[1], "--check"))
		return process(argv[2], 0);
	if (argc == 3 && !strcmp(argv[1], "--write"))
		return process(argv[2], 1);
	for (size_t i = 0; argc == 2 && i < NSECTIONS; i++) {
		if (strcmp(argv[1], sections[i].name))
			continue;
		struct buf b = {0};
		put(&b, "%s", "");
		sections[i].gen(&b);
		fputs(b.s, stdout);
		free(b.s);
		return 0;
	}
	fprintf(stderr,
	        "usage: %s messages|errors | --check FILE | --write FILE\n",
	        argv[0]);
	return 2;
}
