/* digest.c - SHA-256 of files (OpenSSL's libcrypto), checked as they are
 * read */
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <openssl/evp.h>

#include "common/digest.h"
#include "common/errmsg.h" // ogm_errmsg_set
#include "ogm_err.h"

struct ogm_digest {
	EVP_MD_CTX *md;
	int64_t size;    /* recorded size, < 0 unknown */
	char want[65];   /* recorded SHA-256, hex */
	uint64_t hashed; /* bytes [0, hashed) are in md */
	int finished;    /* ogm_digest_finish ran: its result is final */
	int result;
};

int ogm_digest_new(int64_t size, const char *sha256, struct ogm_digest **out,
                   char *msg, size_t len)
{
	struct ogm_digest *d;

	*out = NULL;
	if (!sha256 || strlen(sha256) != 64)
		return ogm_errmsg_set(msg, len, OGM_ERR_INVAL,
		                      "digest: not a SHA-256 hex string");
	d = calloc(1, sizeof(*d));
	if (!d || !(d->md = EVP_MD_CTX_new()) ||
	    !EVP_DigestInit_ex(d->md, EVP_sha256(), NULL)) {
		ogm_digest_free(d);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "digest: out of memory");
	}
	d->size = size;
	memcpy(d->want, sha256, 65);
	*out = d;
	return OGM_OK;
}

void ogm_digest_free(struct ogm_digest *d)
{
	if (!d)
		return;
	EVP_MD_CTX_free(d->md);
	free(d);
}

int ogm_digest_check_size(const struct ogm_digest *d, const char *path,
                          int64_t size, char *msg, size_t len)
{
	if (d->size >= 0 && size != d->size)
		return ogm_errmsg_set(msg, len, OGM_ERR_CRC,
		                      "%s: %" PRId64
		                      " bytes, the manifest says "
		                      "%" PRId64 " (file changed or corrupt)",
		                      path, size, d->size);
	return OGM_OK;
}

/* Hashes FD's bytes [d->hashed, end), or to EOF for end UINT64_MAX. */
static int hash_from_fd(struct ogm_digest *d, int fd, uint64_t end)
{
	unsigned char buf[1 << 16];

	while (d->hashed < end) {
		uint64_t want = end - d->hashed;
		ssize_t r =
		        pread(fd, buf, want < sizeof(buf) ? want : sizeof(buf),
		              (off_t)d->hashed);
		if (r < 0) {
			if (errno == EINTR)
				continue;
			return errno;
		}
		if (r == 0)
			break;
		EVP_DigestUpdate(d->md, buf, (size_t)r);
		d->hashed += (uint64_t)r;
	}
	return 0;
}

int ogm_digest_feed(struct ogm_digest *d, int fd, const void *buf, uint64_t off,
                    uint64_t n)
{
	if (off > d->hashed) {
		int e = hash_from_fd(d, fd, off);
		if (e)
			return e;
		if (d->hashed < off) /* the file ended before OFF */
			return 0;
	}
	if (off + n > d->hashed) {
		uint64_t skip = d->hashed - off;
		EVP_DigestUpdate(d->md, (const char *)buf + skip,
		                 (size_t)(n - skip));
		d->hashed = off + n;
	}
	return 0;
}

static void to_hex(const unsigned char *md, char hex[65])
{
	static const char digits[] = "0123456789abcdef";

	for (int i = 0; i < 32; i++) {
		hex[2 * i] = digits[md[i] >> 4];
		hex[2 * i + 1] = digits[md[i] & 15];
	}
	hex[64] = 0;
}

/* Hashes the rest of PATH into d and the final digest into HEX. */
static int hash_rest(struct ogm_digest *d, const char *path, char hex[65],
                     char *msg, size_t len)
{
	unsigned char md[EVP_MAX_MD_SIZE];
	unsigned int mdlen = 0;
	int fd, e;

	fd = open(path, O_RDONLY | O_CLOEXEC);
	if (fd < 0)
		return ogm_errmsg_set(msg, len,
		                      errno == ENOENT ? OGM_ERR_NOT_FOUND
		                                      : OGM_ERR_IO,
		                      "%s: %s", path, strerror(errno));
	e = hash_from_fd(d, fd, UINT64_MAX);
	close(fd);
	if (e)
		return ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: %s", path,
		                      strerror(e));
	if (!EVP_DigestFinal_ex(d->md, md, &mdlen) || mdlen != 32)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "%s: SHA-256 failed", path);
	to_hex(md, hex);
	return OGM_OK;
}

static int compare(struct ogm_digest *d, const char *path, char *msg,
                   size_t len)
{
	char hex[65];
	int err = hash_rest(d, path, hex, msg, len);

	if (err)
		return err;
	if ((err = ogm_digest_check_size(d, path, (int64_t)d->hashed, msg,
	                                 len)))
		return err;
	if (strcmp(hex, d->want))
		return ogm_errmsg_set(msg, len, OGM_ERR_CRC,
		                      "%s: SHA-256 differs from the manifest "
		                      "(file changed or corrupt)",
		                      path);
	return OGM_OK;
}

int ogm_digest_finish(struct ogm_digest *d, const char *path, char *msg,
                      size_t len)
{
	if (d->finished) {
		if (d->result)
			ogm_errmsg_set(msg, len, d->result,
			               "%s: does not match the manifest", path);
		return d->result;
	}
	d->result = compare(d, path, msg, len);
	d->finished = 1;
	return d->result;
}

int ogm_digest_file(const char *path, char hex[65], char *msg, size_t len)
{
	static const char zero[65] = "00000000000000000000000000000000000000000"
	                             "00000000000000000000000";
	struct ogm_digest *d;
	int err = ogm_digest_new(-1, zero, &d, msg, len);

	if (err)
		return err;
	err = hash_rest(d, path, hex, msg, len);
	ogm_digest_free(d);
	return err;
}
