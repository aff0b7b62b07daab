/* mkcorpus.c - writes the seed corpus of the protocol fuzz targets
 *
 *   fuzz_mkcorpus_protocol DIR   writes DIR/fuzz_frame/, DIR/fuzz_msg/,
 *                                DIR/fuzz_link/
 * Seeds are valid inputs (every message at its limits, frame streams with
 * every frame type, a link script exchanging commands), so the fuzzer
 * starts from deep inside the accepted formats. */
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "ogm_frame.h"
#include "ogm_msg.h"

static const char *root;
static int failed;

static void save(const char *target, const char *name, const uint8_t *b,
                 size_t n)
{
	char path[512];
	FILE *f;

	snprintf(path, sizeof(path), "%s/%s", root, target);
	if (mkdir(path, 0755) && errno != EEXIST) {
		perror(path);
		failed = 1;
		return;
	}
	snprintf(path, sizeof(path), "%s/%s/%s", root, target, name);
	f = fopen(path, "wb");
	if (!f || fwrite(b, 1, n, f) != n || fclose(f)) {
		perror(path);
		failed = 1;
	}
}

/* Every message, its fields at all-zero / all-ones bytes, strings max. */
static int msg_seed(int id, int ones, uint8_t *out)
{
	struct ogm_msg m;

	memset(&m, ones ? 0xff : 0, sizeof(m));
	m.id = (uint8_t)id;
	/* strings: fill to max length if the message has any */
	if (id == OGM_MSG_ID_identify_reply) {
		memset(m.u.identify_reply.fw_version, 'v', OGM_FW_VERSION_MAX);
		m.u.identify_reply.fw_version[ones ? OGM_FW_VERSION_MAX : 3] =
		        0;
	}
	if (id == OGM_MSG_ID_fault) {
		memset(m.u.fault.text, 't', OGM_FAULT_TEXT_MAX);
		m.u.fault.text[ones ? OGM_FAULT_TEXT_MAX : 0] = 0;
	}
	return ogm_msg_encode(&m, out, OGM_MSG_MAX);
}

int main(int argc, char **argv)
{
	uint8_t msg[OGM_MSG_MAX], stream[4096];
	char name[64];
	size_t n = 0;

	if (argc != 2) {
		fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
		return 2;
	}
	root = argv[1];
	if (mkdir(root, 0755) && errno != EEXIST) {
		perror(root);
		return 1;
	}
	for (int id = 0; id < 256; id++) {
		if (!ogm_msg_name(id))
			continue;
		for (int ones = 0; ones < 2; ones++) {
			int len = msg_seed(id, ones, msg);
			if (len < 0) {
				fprintf(stderr, "%s: %d\n", ogm_msg_name(id),
				        len);
				return 1;
			}
			snprintf(name, sizeof(name), "%s_%s", ogm_msg_name(id),
			         ones ? "max" : "zero");
			save("fuzz_msg", name, msg, (size_t)len);
			/* the frame stream: one DATA frame per message */
			if (ones && n + OGM_FRAME_MAX < sizeof(stream))
				n += (size_t)ogm_frame_encode(
				        stream + n, sizeof(stream) - n,
				        (uint8_t)id, (uint8_t)(id * 3),
				        OGM_FRAME_DATA, msg, (size_t)len);
		}
	}
	/* fuzz_frame's first byte chooses the split; then the stream */
	uint8_t fr[sizeof(stream) + 1];
	fr[0] = 6;
	memcpy(fr + 1, stream, n);
	save("fuzz_frame", "all_messages", fr, n + 1);
	size_t k = 1;
	k += (size_t)ogm_frame_encode(fr + k, sizeof(fr) - k, 1, 2,
	                              OGM_FRAME_ACK, NULL, 0);
	k += (size_t)ogm_frame_encode(fr + k, sizeof(fr) - k, 3, 4,
	                              OGM_FRAME_NAK, NULL, 0);
	fr[k++] = OGM_FRAME_SYNC; /* idle fill */
	uint8_t big[OGM_FRAME_PAYLOAD_MAX];
	memset(big, OGM_FRAME_SYNC, sizeof(big));
	k += (size_t)ogm_frame_encode(fr + k, sizeof(fr) - k, 255, 0,
	                              OGM_FRAME_DATA, big, sizeof(big));
	save("fuzz_frame", "ack_nak_sync_max", fr, k);
	/* a corrupted frame between two good ones */
	k = 1;
	k += (size_t)ogm_frame_encode(fr + k, sizeof(fr) - k, 7, 0,
	                              OGM_FRAME_DATA, (const uint8_t *)"abc",
	                              3);
	size_t bad = k + 5;
	k += (size_t)ogm_frame_encode(fr + k, sizeof(fr) - k, 8, 0,
	                              OGM_FRAME_DATA, (const uint8_t *)"defg",
	                              4);
	fr[bad] ^= 0x20;
	k += (size_t)ogm_frame_encode(fr + k, sizeof(fr) - k, 9, 0,
	                              OGM_FRAME_DATA, (const uint8_t *)"h", 1);
	save("fuzz_frame", "corrupted_middle", fr, k);
	/* the link's flag bits in the TYPE byte (BOOT handshake) */
	k = 1;
	k += (size_t)ogm_frame_encode(fr + k, sizeof(fr) - k, 0, 0,
	                              OGM_FRAME_DATA | OGM_FRAME_F_BOOT |
	                                      OGM_FRAME_F_NOACK,
	                              (const uint8_t *)"boot", 4);
	k += (size_t)ogm_frame_encode(fr + k, sizeof(fr) - k, 1, 5,
	                              OGM_FRAME_ACK | OGM_FRAME_F_BOOT, NULL,
	                              0);
	k += (size_t)ogm_frame_encode(fr + k, sizeof(fr) - k, 5, 1,
	                              OGM_FRAME_DATA | OGM_FRAME_F_BOOT,
	                              (const uint8_t *)"seen", 4);
	save("fuzz_frame", "boot_flags", fr, k);

	/* fuzz_link scripts (ops: 0 send, 3 carry h->c, 4 carry c->h,
	 * 5 time, 6 event): a clean exchange, then one with a lost frame */
	static const uint8_t clean[] = {0,          3, 4, 0, 0, 0, 3,         4,
	                                6 | 3 << 3, 1, 2, 3, 4, 4, 5 | 1 << 3};
	save("fuzz_link", "clean", clean, sizeof(clean));
	static const uint8_t lossy[] = {
	        0, 3,           4, 0, 0, 3 | 1 << 3,  0, 3,
	        4, 5 | 10 << 3, 3, 4, 4, 5 | 31 << 3, 3, 4};
	save("fuzz_link", "lossy", lossy, sizeof(lossy));
	/* a clean exchange, a controller restart (7), its boot event, then
	 * the host's next commands through the BOOT handshake */
	static const uint8_t reboot[] = {0, 3, 4, 0, 0, 3, 4, 7, 6 | 3 << 3,
	                                 4, 0, 3, 4, 0, 0, 3, 4, 5 | 2 << 3};
	save("fuzz_link", "reboot", reboot, sizeof(reboot));
	return failed;
}
