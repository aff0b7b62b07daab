/* test_msg.c - every message of OGM_MSG_TABLE: round trip at the limits of
 * every field, exact wire layout, exact error codes for bad input. */
#include <stdint.h>
#include <string.h>

#include "../check.h"
#include "ogm_err.h"
#include "ogm_frame.h"
#include "ogm_msg.h"

enum fill { FILL_ZERO, FILL_MIN, FILL_MAX, FILL_RANDOM };

static unsigned long long rng = 0x6f676d2d6d7367ull;

/* The value of one scalar of `bytes` size and signedness for a fill. */
static uint64_t limit(enum fill how, int is_signed, size_t bytes)
{
	uint64_t all = bytes == 8 ? ~0ull : (1ull << (8 * bytes)) - 1;

	switch (how) {
	case FILL_ZERO:
		return 0;
	case FILL_MIN: /* INTn_MIN as a bit pattern, or 0 */
		return is_signed ? ~(all >> 1) : 0;
	case FILL_MAX:
		return is_signed ? all >> 1 : all;
	case FILL_RANDOM:
		return check_rand(&rng);
	}
	return 0;
}

#define SIGNED_u8 0
#define SIGNED_u16 0
#define SIGNED_u32 0
#define SIGNED_u64 0
#define SIGNED_i8 1
#define SIGNED_i16 1
#define SIGNED_i32 1

/* Fill a message's struct: scalars at a limit, strings empty (ZERO, MIN),
 * at max length (MAX) or of random length; returns the encoded length
 * computed independently of the encoder. */
#define FILL_F(type, name, doc)                                                \
	b->name = (ogm_##type)limit(how, SIGNED_##type, sizeof(b->name));      \
	len += sizeof(b->name);
#define FILL_A(type, name, count, doc)                                         \
	for (size_t i_ = 0; i_ < (count); i_++)                                \
		b->name[i_] = (ogm_##type)limit(how, SIGNED_##type,            \
		                                sizeof(b->name[0]));           \
	len += sizeof(b->name);
#define FILL_S(name, max, doc)                                                 \
	{                                                                      \
		size_t n_ = how == FILL_MAX ? (max)                            \
		            : how == FILL_RANDOM                               \
		                    ? check_rand(&rng) % ((max) + 1)           \
		                    : 0;                                       \
		for (size_t i_ = 0; i_ < n_; i_++)                             \
			b->name[i_] = (char)(' ' + (i_ * 7 + n_) % 95);        \
		len += 1 + n_;                                                 \
	}
#define FILL_MSG(name, id, dir, doc, fields)                                   \
	case id: {                                                             \
		struct ogm_msg_##name *b = &m->u.name;                         \
		(void)b;                                                       \
		fields break;                                                  \
	}

static size_t fill(struct ogm_msg *m, int id, enum fill how)
{
	size_t len = 1;

	memset(m, 0, sizeof(*m));
	m->id = (uint8_t)id;
	switch (id) {
		OGM_MSG_TABLE(FILL_MSG, FILL_F, FILL_A, FILL_S)
	}
	return len;
}

static const int ids[] = {
#define ID_MSG(name, id, dir, doc, fields) id,
        OGM_MSG_TABLE(ID_MSG, , , )
#undef ID_MSG
};
#define NIDS (sizeof(ids) / sizeof(ids[0]))

static void test_round_trip(void)
{
	for (size_t k = 0; k < NIDS; k++) {
		for (int how = FILL_ZERO; how <= FILL_RANDOM; how++) {
			int reps = how == FILL_RANDOM ? 200 : 1;
			for (int r = 0; r < reps; r++) {
				struct ogm_msg m, back;
				uint8_t buf[OGM_MSG_MAX + 8];
				size_t want = fill(&m, ids[k], (enum fill)how);
				int n = ogm_msg_encode(&m, buf, sizeof(buf));

				CHECK_EQ(n, want);
				if (n < 0)
					continue;
				CHECK((size_t)n <= OGM_MSG_MAX);
				CHECK_EQ(buf[0], ids[k]);
				CHECK_EQ(ogm_msg_decode(&back, buf, (size_t)n),
				         OGM_OK);
				if (memcmp(&m, &back, sizeof(m))) {
					fprintf(stderr, "%s fill %d differs\n",
					        ogm_msg_name(ids[k]), how);
					check_failures++;
				}
				/* and exactly fits a frame */
				uint8_t fr[OGM_FRAME_MAX];
				CHECK_EQ(ogm_frame_encode(fr, sizeof(fr), 0, 0,
				                          OGM_FRAME_DATA, buf,
				                          (size_t)n),
				         n + OGM_FRAME_MIN);
			}
		}
		/* the largest encoding is what ogm_msg_max_len promises */
		struct ogm_msg m;
		uint8_t buf[OGM_MSG_MAX];
		CHECK_EQ(ogm_msg_encode(&m, buf, fill(&m, ids[k], FILL_MAX)),
		         ogm_msg_max_len(ids[k]));
	}
}

/* The largest message fits OGM_MSG_MAX and a frame. */
static void test_sizes(void)
{
	size_t largest = 0;

	for (size_t k = 0; k < NIDS; k++) {
		struct ogm_msg m;
		uint8_t buf[256];
		size_t want = fill(&m, ids[k], FILL_MAX);
		CHECK_EQ(ogm_msg_encode(&m, buf, sizeof(buf)), want);
		if (want > largest)
			largest = want;
	}
	CHECK(largest <= OGM_MSG_MAX);
	CHECK(largest <= OGM_FRAME_PAYLOAD_MAX);
	CHECK(OGM_MSG_MAX <= OGM_FRAME_PAYLOAD_MAX);
	CHECK_EQ(largest, 44); /* config_axis, axis_config and fault */
	CHECK_EQ(ogm_msg_max_len(0x00), 0);
	printf("largest message %zu bytes, OGM_MSG_MAX %d, frame payload %d\n",
	       largest, OGM_MSG_MAX, OGM_FRAME_PAYLOAD_MAX);
}

/* Exact bytes on the wire, written out by hand from the table. */
static void test_layout(void)
{
	struct ogm_msg m;
	uint8_t buf[OGM_MSG_MAX];

	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_move;
	m.u.move.mask = 0x15;
	m.u.move.pos[0] = 1;
	m.u.move.pos[1] = -1;
	m.u.move.pos[2] = 0x12345678;
	m.u.move.pos[3] = INT32_MIN;
	m.u.move.pos[4] = INT32_MAX;
	static const uint8_t move[] = {
	        0x06, 0x15, 0x01, 0x00, 0x00, 0x00, 0xff, 0xff,
	        0xff, 0xff, 0x78, 0x56, 0x34, 0x12, 0x00, 0x00,
	        0x00, 0x80, 0xff, 0xff, 0xff, 0x7f,
	};
	CHECK_EQ(ogm_msg_encode(&m, buf, sizeof(buf)), sizeof(move));
	CHECK(!memcmp(buf, move, sizeof(move)));

	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_fault;
	m.u.fault.reason = OGM_FAULT_DEADMAN;
	m.u.fault.axis = 0xff;
	m.u.fault.time_us = 0x0102030405060708ull;
	strcpy(m.u.fault.text, "dead");
	static const uint8_t fault[] = {
	        0x88, 0x04, 0xff, 0x08, 0x07, 0x06, 0x05, 0x04,
	        0x03, 0x02, 0x01, 0x04, 'd',  'e',  'a',  'd',
	};
	CHECK_EQ(ogm_msg_encode(&m, buf, sizeof(buf)), sizeof(fault));
	CHECK(!memcmp(buf, fault, sizeof(fault)));

	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_result;
	m.u.result.cmd = OGM_MSG_ID_move;
	m.u.result.err = OGM_ERR_SOFT_LIMIT;
	m.u.result.axis = 2;
	m.u.result.detail = -1000;
	static const uint8_t result[] = {0x84, 0x06, 0xef, 0xff, 0x02,
	                                 0x18, 0xfc, 0xff, 0xff};
	CHECK_EQ(ogm_msg_encode(&m, buf, sizeof(buf)), sizeof(result));
	CHECK(!memcmp(buf, result, sizeof(result)));

	m.id = OGM_MSG_ID_estop; /* no fields: the id alone */
	CHECK_EQ(ogm_msg_encode(&m, buf, sizeof(buf)), 1);
	CHECK_EQ(buf[0], 0x08);
}

static void test_decode_errors(void)
{
	struct ogm_msg m;
	uint8_t buf[OGM_MSG_MAX + 2] = {0};

	CHECK_EQ(ogm_msg_decode(&m, buf, 0), OGM_ERR_FRAME);
	for (size_t k = 0; k < NIDS; k++) {
		struct ogm_msg full;
		int n = ogm_msg_encode(&full, buf,
		                       fill(&full, ids[k], FILL_MAX) + 1);
		CHECK(n > 0);
		/* every truncation is refused */
		for (int cut = 1; cut < n; cut++)
			CHECK_EQ(ogm_msg_decode(&m, buf, (size_t)cut),
			         OGM_ERR_FRAME);
		/* one byte too many is refused */
		buf[n] = 0;
		CHECK_EQ(ogm_msg_decode(&m, buf, (size_t)n + 1), OGM_ERR_FRAME);
		CHECK_EQ(ogm_msg_decode(&m, buf, (size_t)n), OGM_OK);
	}
	/* unknown ids, both ways */
	int unknown = 0;
	for (int id = 0; id < 256; id++) {
		if (ogm_msg_name(id))
			continue;
		unknown++;
		buf[0] = (uint8_t)id;
		CHECK_EQ(ogm_msg_decode(&m, buf, 1), OGM_ERR_UNKNOWN_MSG);
		CHECK_EQ(ogm_msg_dir(id), -1);
		CHECK_EQ(ogm_msg_max_len(id), 0);
		memset(&m, 0, sizeof(m));
		m.id = (uint8_t)id;
		CHECK_EQ(ogm_msg_encode(&m, buf, sizeof(buf)),
		         OGM_ERR_UNKNOWN_MSG);
	}
	CHECK_EQ(unknown, 256 - (int)NIDS);

	/* strings: the length byte may not exceed the max, no NUL inside */
	uint8_t rep[40] = {
	        OGM_MSG_ID_identify_reply, 1, 0, 1, 2, 3, 4, 5, 6, 7, 8, 5, 0};
	size_t fixed = 13; /* id + u16 + u32 + u32 + u8 + u8 */
	rep[fixed] = 0;
	CHECK_EQ(ogm_msg_decode(&m, rep, fixed + 1), OGM_OK);
	CHECK_EQ(m.u.identify_reply.fw_version[0], 0);
	CHECK_EQ(m.u.identify_reply.naxes, 5);
	rep[fixed] = OGM_FW_VERSION_MAX + 1;
	memset(rep + fixed + 1, 'x', OGM_FW_VERSION_MAX + 1);
	CHECK_EQ(ogm_msg_decode(&m, rep, fixed + 2 + OGM_FW_VERSION_MAX),
	         OGM_ERR_FRAME);
	rep[fixed] = OGM_FW_VERSION_MAX;
	CHECK_EQ(ogm_msg_decode(&m, rep, fixed + 1 + OGM_FW_VERSION_MAX),
	         OGM_OK);
	CHECK_EQ(strlen(m.u.identify_reply.fw_version), OGM_FW_VERSION_MAX);
	rep[fixed + 3] = 0; /* embedded NUL */
	CHECK_EQ(ogm_msg_decode(&m, rep, fixed + 1 + OGM_FW_VERSION_MAX),
	         OGM_ERR_FRAME);
	/* the length byte promises more than there is */
	rep[fixed] = 4;
	CHECK_EQ(ogm_msg_decode(&m, rep, fixed + 3), OGM_ERR_FRAME);
}

static void test_encode_errors(void)
{
	struct ogm_msg m;
	uint8_t buf[OGM_MSG_MAX + 16];

	/* overlong strings: no NUL within max + 1 chars */
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_fault;
	memset(m.u.fault.text, 'a', sizeof(m.u.fault.text));
	CHECK_EQ(ogm_msg_encode(&m, buf, sizeof(buf)), OGM_ERR_RANGE);
	m.u.fault.text[OGM_FAULT_TEXT_MAX] = 0; /* exactly max: fine */
	CHECK_EQ(ogm_msg_encode(&m, buf, sizeof(buf)),
	         1 + 1 + 1 + 8 + 1 + OGM_FAULT_TEXT_MAX);
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_identify_reply;
	memset(m.u.identify_reply.fw_version, '1',
	       sizeof(m.u.identify_reply.fw_version));
	CHECK_EQ(ogm_msg_encode(&m, buf, sizeof(buf)), OGM_ERR_RANGE);

	/* every cap below the length overflows and writes nothing past cap */
	for (size_t k = 0; k < NIDS; k++) {
		size_t want = fill(&m, ids[k], FILL_MAX);
		for (size_t cap = 0; cap < want; cap++) {
			memset(buf, 0xa5, sizeof(buf));
			CHECK_EQ(ogm_msg_encode(&m, buf, cap),
			         OGM_ERR_OVERFLOW);
			for (size_t i = cap; i < sizeof(buf); i++)
				if (buf[i] != 0xa5) {
					fprintf(stderr,
					        "%s: wrote past cap %zu\n",
					        ogm_msg_name(ids[k]), cap);
					check_failures++;
					break;
				}
		}
		CHECK_EQ(ogm_msg_encode(&m, buf, want), want);
	}
}

static void test_names(void)
{
	CHECK(!strcmp(ogm_msg_name(OGM_MSG_ID_move), "move"));
	CHECK(!strcmp(ogm_msg_name(OGM_MSG_ID_trigger_done), "trigger_done"));
	CHECK(ogm_msg_name(0x00) == NULL);
	CHECK(ogm_msg_name(-1) == NULL);
	CHECK_EQ(ogm_msg_dir(OGM_MSG_ID_identify), OGM_H2C);
	CHECK_EQ(ogm_msg_dir(OGM_MSG_ID_identify_reply), OGM_C2H);
	for (size_t k = 0; k < NIDS; k++)
		CHECK_EQ(ogm_msg_dir(ids[k]),
		         ids[k] >= 0x80 ? OGM_C2H : OGM_H2C);
	CHECK(!strcmp(ogm_state_name(OGM_STATE_IDLE), "idle"));
	CHECK(!strcmp(ogm_state_name(99), "unknown"));
	CHECK(!strcmp(ogm_fault_name(OGM_FAULT_DEADMAN),
	              "host silent longer than the dead-man time"));
	CHECK(!strcmp(ogm_fault_name(-3), "unknown"));
}

static void test_dict(void)
{
	const char *d = ogm_msg_dict();

	CHECK_EQ(ogm_msg_dict_hash(), ogm_crc32((const uint8_t *)d, strlen(d)));
	/* one line per message, in table order */
	size_t lines = 0;
	for (const char *p = d; *p; p++)
		lines += *p == '\n';
	CHECK_EQ(lines, NIDS);
	CHECK(!strncmp(d, "identify 0x01 h2c u16 proto_version;\n", 37));
	CHECK(strstr(d, "\nmove 0x06 h2c u8 mask i32[5] pos;\n") != NULL);
	CHECK(strstr(d, " str[16] fw_version;\n") != NULL);
	CHECK(strstr(d, " str[32] text;\n") != NULL);
	printf("dictionary %zu bytes, hash 0x%08x\n", strlen(d),
	       (unsigned)ogm_msg_dict_hash());
}

int main(void)
{
	test_sizes();
	test_round_trip();
	test_layout();
	test_decode_errors();
	test_encode_errors();
	test_names();
	test_dict();
	return check_report();
}
