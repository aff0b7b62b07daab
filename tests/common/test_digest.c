/* test_digest.c - checking a file against its recorded SHA-256 as it is
 * read, whatever order the reader reads in
 *
 * The recorded digest comes from OpenSSL's one-shot SHA256() over the
 * whole file (an implementation this module does not use); the feeds
 * imitate decoders: in order, with gaps (chunks skipped), overlaps and
 * re-reads (a header read again), reads past the end, and nothing at all.
 * A file changed in a byte, one byte longer, or replaced after the reads
 * must fail with OGM_ERR_CRC; ogm_digest_file must agree with SHA256(). */
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <openssl/sha.h>

#include "common/digest.h"
#include "ogm_err.h"
#include "../check.h"

#define N 300001 /* not a multiple of any block size */

static unsigned char data[N];
static char path[] = "/tmp/test_digest.XXXXXX";

static void hex_of(const unsigned char *buf, size_t n, char hex[65])
{
	unsigned char md[32];
	SHA256(buf, n, md);
	for (int i = 0; i < 32; i++)
		sprintf(hex + 2 * i, "%02x", md[i]);
}

/* Feeds the reads [off[i], off[i] + len[i]) of the file, then finishes. */
static int run(const char *want, int64_t size, const uint64_t *off,
               const uint64_t *len, int n)
{
	struct ogm_digest *d;
	char msg[512];
	int fd = open(path, O_RDONLY), err;

	CHECK(fd >= 0, "open");
	CHECK(ogm_digest_new(size, want, &d, msg, sizeof msg) == OGM_OK, "new");
	for (int i = 0; i < n; i++) {
		uint64_t end = off[i] + len[i] > N ? N : off[i] + len[i];
		uint64_t got = off[i] < end ? end - off[i] : 0;
		CHECK(ogm_digest_feed(d, fd, data + (off[i] < N ? off[i] : 0),
		                      off[i], got) == 0,
		      "feed %d", i);
	}
	err = ogm_digest_finish(d, path, msg, sizeof msg);
	/* the result is final */
	CHECK(ogm_digest_finish(d, path, NULL, 0) == err, "second finish");
	ogm_digest_free(d);
	close(fd);
	return err;
}

int main(void)
{
	char want[65], got[65];
	int fd = mkstemp(path), err;

	srand(7);
	for (size_t i = 0; i < N; i++)
		data[i] = (unsigned char)rand();
	CHECK(fd >= 0 && write(fd, data, N) == N, "write");
	close(fd);
	hex_of(data, N, want);

	CHECK(ogm_digest_file(path, got, NULL, 0) == OGM_OK &&
	              !strcmp(got, want),
	      "ogm_digest_file %s, want %s", got, want);
	/* in order, whole */
	err = run(want, N, (uint64_t[]){0, 1000, 70000},
	          (uint64_t[]){1000, 69000, N}, 3);
	CHECK(err == OGM_OK, "in order");
	/* nothing fed: finish reads it all */
	err = run(want, N, NULL, NULL, 0);
	CHECK(err == OGM_OK, "no feed");
	/* gaps, a header read again, an overlap, a read past the end */
	err = run(want, N, (uint64_t[]){0, 5000, 0, 4000, 200000, 299990},
	          (uint64_t[]){300, 1000, 600, 3000, 50000, 100}, 6);
	CHECK(err == OGM_OK, "gaps and re-reads");
	/* only the end: everything before is filled in */
	err = run(want, N, (uint64_t[]){N - 10}, (uint64_t[]){10}, 1);
	CHECK(err == OGM_OK, "tail only");
	/* size unknown (-1) still checks the hash */
	err = run(want, -1, NULL, NULL, 0);
	CHECK(err == OGM_OK, "size unknown");

	/* the recorded size differs */
	err = run(want, N + 1, NULL, NULL, 0);
	CHECK(err == OGM_ERR_CRC, "size");
	{
		struct ogm_digest *d;
		char msg[256];
		CHECK(ogm_digest_new(N, want, &d, NULL, 0) == OGM_OK, "new");
		CHECK(ogm_digest_check_size(d, "f", N - 1, msg, sizeof msg) ==
		                      OGM_ERR_CRC &&
		              strstr(msg, "the manifest says 300001"),
		      "check_size: %s", msg);
		ogm_digest_free(d);
	}
	/* another recorded hash */
	{
		char other[65];
		memcpy(other, want, 65);
		other[0] = other[0] == 'a' ? 'b' : 'a';
		err = run(other, N, (uint64_t[]){0}, (uint64_t[]){N}, 1);
		CHECK(err == OGM_ERR_CRC, "other hash");
	}
	/* one byte changed in a part the reader skipped */
	fd = open(path, O_WRONLY);
	CHECK(pwrite(fd, "\xff", 1, 150000) == 1, "pwrite");
	close(fd);
	if (data[150000] != 0xff)
		err = run(want, N, (uint64_t[]){0, 200000},
		          (uint64_t[]){1000, 1000}, 2);
	CHECK(err == OGM_ERR_CRC, "changed byte in a gap");
	/* a byte appended after the reads */
	fd = open(path, O_WRONLY);
	CHECK(pwrite(fd, data + 150000, 1, 150000) == 1, "restore");
	CHECK(pwrite(fd, "x", 1, N) == 1, "append");
	close(fd);
	err = run(want, -1, (uint64_t[]){0}, (uint64_t[]){N}, 1);
	CHECK(err == OGM_ERR_CRC, "appended");
	/* bad arguments */
	{
		struct ogm_digest *d = (void *)1;
		CHECK(ogm_digest_new(N, "abc", &d, NULL, 0) == OGM_ERR_INVAL &&
		              !d,
		      "short hex");
	}
	unlink(path);
	CHECK(ogm_digest_file(path, got, NULL, 0) == OGM_ERR_NOT_FOUND,
	      "missing file");
	return check_report();
}
