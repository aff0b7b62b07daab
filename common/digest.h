/* digest.h - SHA-256 of files, and checking a file against a recorded one
 * as it is read
 *
 * A dataset's manifest records each file's size and SHA-256. Readers check
 * a file against them without reading it twice: the reader's stream hands
 * every block it reads to ogm_digest_feed (common/exr.c does, for EXR
 * files), which hashes the bytes in file order; bytes the decoder skips
 * (none for a whole-image read, the chunks outside the rows of a partial
 * read) are read for the hash only, once. ogm_digest_finish hashes what
 * was not read and compares.
 *
 * The bytes hashed are the bytes the decoder received: a file that changes
 * while it is read fails the check; it cannot pass with other contents
 * than those decoded.
 *
 * Errors: OGM_ERR_CRC for a file that is not what was recorded (message
 * "PATH: SHA-256 differs from the manifest (file changed or corrupt)" or
 * the two sizes), OGM_ERR_NOT_FOUND / OGM_ERR_IO for a file that cannot be
 * read, OGM_ERR_NOMEM; the reason in the caller's msg, len.
 */
#ifndef OGM_DIGEST_H
#define OGM_DIGEST_H

#include <stddef.h>
#include <stdint.h>

struct ogm_digest; /* one file's check in progress; opaque */

/* A check for a file of SIZE bytes (< 0: size not recorded) and SHA256
 * (64 lowercase hex digits). */
int ogm_digest_new(int64_t size, const char *sha256, struct ogm_digest **out,
                   char *msg, size_t len);
void ogm_digest_free(struct ogm_digest *d);

/* OGM_ERR_CRC unless SIZE (the file's size now) is the recorded one: the
 * cheap check before any decoding. PATH names the file in the message. */
int ogm_digest_check_size(const struct ogm_digest *d, const char *path,
                          int64_t size, char *msg, size_t len);
/* A reader got bytes [off, off + n) of the file open as FD into BUF. Bytes
 * before OFF not yet hashed are read from FD first; bytes hashed before
 * are not hashed again. 0, or the errno of a failed read. */
int ogm_digest_feed(struct ogm_digest *d, int fd, const void *buf, uint64_t off,
                    uint64_t n);
/* Hashes the rest of PATH (all of it if nothing was fed) and compares size
 * and SHA-256 with the recorded ones. The result is final: later feeds are
 * ignored and later calls return it again (a file read again after it was
 * checked, by a later pass). */
int ogm_digest_finish(struct ogm_digest *d, const char *path, char *msg,
                      size_t len);

/* The SHA-256 of the whole file PATH as 64 lowercase hex digits + NUL. */
int ogm_digest_file(const char *path, char hex[65], char *msg, size_t len);

#endif /* OGM_DIGEST_H */
