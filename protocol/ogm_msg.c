/* ogm_msg.c - encoders, decoders, names and dictionary, all generated from
 * OGM_MSG_TABLE (ogm_msg.h) so the two ends cannot disagree. */
#include "ogm_msg.h"

#include <string.h> /* memchr, memcpy, memset */

#include "ogm_err.h"
#include "ogm_frame.h" /* ogm_crc32, OGM_FRAME_PAYLOAD_MAX */

#define STR_(x) #x
#define XSTR(x) STR_(x)
#define CAT_(a, b) a##b
#define XCAT(a, b) CAT_(a, b)

/* ---- sizes, checked at compile time ---- */

#define LEN_F(type, name, doc) +sizeof(ogm_##type)
#define LEN_A(type, name, count, doc) +sizeof(ogm_##type) * (count)
#define LEN_S(name, max, doc) +1 + (max)
#define CHECK_MSG(name, id, dir, doc, fields)                                  \
	_Static_assert(1 fields <= OGM_MSG_MAX, #name " exceeds OGM_MSG_MAX"); \
	_Static_assert(1 fields <= OGM_FRAME_PAYLOAD_MAX,                      \
	               #name " does not fit a frame");                         \
	_Static_assert((dir) == OGM_H2C ? (id) < 0x80 : (id) >= 0x80,          \
	               #name ": commands use ids < 0x80, events >= 0x80");
OGM_MSG_TABLE(CHECK_MSG, LEN_F, LEN_A, LEN_S)
_Static_assert(OGM_FW_VERSION_MAX <= 255 && OGM_FAULT_TEXT_MAX <= 255,
               "string length is one byte");

size_t ogm_msg_max_len(int id)
{
	switch (id) {
#define MAXLEN_MSG(name, id, dir, doc, fields)                                 \
	case id:                                                               \
		return 1 fields;
		OGM_MSG_TABLE(MAXLEN_MSG, LEN_F, LEN_A, LEN_S)
#undef MAXLEN_MSG
	}
	return 0;
}

/* ---- encoder ---- */

struct writer {
	uint8_t *buf;
	size_t cap;
	size_t len;
	int err; /* first error, OGM_OK while none */
};

/* Append the low n bytes of v, little-endian. */
static void put(struct writer *w, uint64_t v, size_t n)
{
	if (w->err)
		return;
	if (w->cap - w->len < n) {
		w->err = OGM_ERR_OVERFLOW;
		return;
	}
	for (size_t i = 0; i < n; i++)
		w->buf[w->len++] = (uint8_t)(v >> (8 * i));
}

/* A NUL-terminated string of at most max chars: length byte + chars. */
static void put_str(struct writer *w, const char *s, size_t max)
{
	const char *nul = memchr(s, 0, max + 1);

	if (w->err)
		return;
	if (!nul) {
		w->err = OGM_ERR_RANGE;
		return;
	}
	size_t n = (size_t)(nul - s);
	if (w->cap - w->len < n + 1) {
		w->err = OGM_ERR_OVERFLOW;
		return;
	}
	w->buf[w->len++] = (uint8_t)n;
	memcpy(w->buf + w->len, s, n);
	w->len += n;
}

#define ENC_F(type, name, doc) put(&w, (uint64_t)b->name, sizeof(b->name));
#define ENC_A(type, name, count, doc)                                          \
	for (size_t i_ = 0; i_ < (count); i_++)                                \
		put(&w, (uint64_t)b->name[i_], sizeof(b->name[0]));
#define ENC_S(name, max, doc) put_str(&w, b->name, (max));

int ogm_msg_encode(const struct ogm_msg *m, uint8_t *buf, size_t cap)
{
	struct writer w = {buf, cap, 0, OGM_OK};

	put(&w, m->id, 1);
	switch (m->id) {
#define ENC_MSG(name, id, dir, doc, fields)                                    \
	case id: {                                                             \
		const struct ogm_msg_##name *b = &m->u.name;                   \
		(void)b;                                                       \
		fields break;                                                  \
	}
		OGM_MSG_TABLE(ENC_MSG, ENC_F, ENC_A, ENC_S)
#undef ENC_MSG
	default:
		return OGM_ERR_UNKNOWN_MSG;
	}
	return w.err ? w.err : (int)w.len;
}

/* ---- decoder ---- */

struct reader {
	const uint8_t *buf;
	size_t len;
	size_t pos;
	int err;
};

/* Read n bytes little-endian; 0 and OGM_ERR_FRAME when the input is short. */
static uint64_t get(struct reader *r, size_t n)
{
	uint64_t v = 0;

	if (r->err)
		return 0;
	if (r->len - r->pos < n) {
		r->err = OGM_ERR_FRAME;
		return 0;
	}
	for (size_t i = 0; i < n; i++)
		v |= (uint64_t)r->buf[r->pos++] << (8 * i);
	return v;
}

/* Strings with an embedded NUL are refused: they would not re-encode to
 * the same bytes, and no sender produces them. */
static void get_str(struct reader *r, char *s, size_t max)
{
	size_t n = (size_t)get(r, 1);

	if (r->err)
		return;
	if (n > max || r->len - r->pos < n || memchr(r->buf + r->pos, 0, n)) {
		r->err = OGM_ERR_FRAME;
		return;
	}
	memcpy(s, r->buf + r->pos, n);
	s[n] = 0;
	r->pos += n;
}

#define DEC_F(type, name, doc) b->name = (ogm_##type)get(&r, sizeof(b->name));
#define DEC_A(type, name, count, doc)                                          \
	for (size_t i_ = 0; i_ < (count); i_++)                                \
		b->name[i_] = (ogm_##type)get(&r, sizeof(b->name[0]));
#define DEC_S(name, max, doc) get_str(&r, b->name, (max));

int ogm_msg_decode(struct ogm_msg *m, const uint8_t *buf, size_t len)
{
	struct reader r = {buf, len, 0, OGM_OK};

	memset(m, 0, sizeof(*m));
	if (len < 1)
		return OGM_ERR_FRAME;
	m->id = (uint8_t)get(&r, 1);
	switch (m->id) {
#define DEC_MSG(name, id, dir, doc, fields)                                    \
	case id: {                                                             \
		struct ogm_msg_##name *b = &m->u.name;                         \
		(void)b;                                                       \
		fields break;                                                  \
	}
		OGM_MSG_TABLE(DEC_MSG, DEC_F, DEC_A, DEC_S)
#undef DEC_MSG
	default:
		return OGM_ERR_UNKNOWN_MSG;
	}
	if (r.err)
		return r.err;
	return r.pos == len ? OGM_OK : OGM_ERR_FRAME;
}

/* ---- names and directions ---- */

const char *ogm_msg_name(int id)
{
	switch (id) {
#define NAME_MSG(name, id, dir, doc, fields)                                   \
	case id:                                                               \
		return #name;
		OGM_MSG_TABLE(NAME_MSG, , , )
#undef NAME_MSG
	}
	return NULL;
}

int ogm_msg_dir(int id)
{
	switch (id) {
#define DIR_MSG(name, id, dir, doc, fields)                                    \
	case id:                                                               \
		return dir;
		OGM_MSG_TABLE(DIR_MSG, , , )
#undef DIR_MSG
	}
	return -1;
}

/* ---- dictionary ----
 * One line per message, e.g.
 *   "move 0x06 h2c u8 mask i32[5] pos;\n"
 * Array counts and string maxima are expanded to numbers, so changing a
 * size (a wire-format change) changes the hash too. */
#define DIR_NAME_0 "h2c"
#define DIR_NAME_1 "c2h"
_Static_assert(OGM_H2C == 0 && OGM_C2H == 1, "DIR_NAME_* follow OGM_H2C/C2H");
#define DICT_F(type, name, doc) " " #type " " #name
#define DICT_A(type, name, count, doc) " " #type "[" XSTR(count) "] " #name
#define DICT_S(name, max, doc) " str[" XSTR(max) "] " #name
#define DICT_MSG(name, id, dir, doc, fields)                                   \
#name " " #id " " XCAT(DIR_NAME_, dir) fields ";\n"

static const char dict[] = OGM_MSG_TABLE(DICT_MSG, DICT_F, DICT_A, DICT_S);

const char *ogm_msg_dict(void)
{
	return dict;
}

uint32_t ogm_msg_dict_hash(void)
{
	return ogm_crc32((const uint8_t *)dict, sizeof(dict) - 1);
}

const char *ogm_state_name(int state)
{
	switch (state) {
#define NAME_(name, value, text)                                               \
	case value:                                                            \
		return text;
		OGM_STATE_TABLE(NAME_)
	}
	return "unknown";
}

const char *ogm_fault_name(int fault)
{
	switch (fault) {
		OGM_FAULT_TABLE(NAME_)
#undef NAME_
	}
	return "unknown";
}
