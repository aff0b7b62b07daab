/* lock.h - one writer per dataset
 *
 * A command that writes into a dataset (capture, its resume) holds an
 * exclusive flock(2) on DIR/.ogm-lock for as long as it runs; commands that
 * read one hold a shared lock, so they never read a dataset while it is
 * being written. A second writer fails at once, naming the holder (its
 * PID, command and start time, which the holder writes into the file). The
 * kernel drops the lock of a process that dies, so a stale lock file of a
 * killed run never blocks: the next run takes it over and says so.
 */
#ifndef OGM_LOCK_H
#define OGM_LOCK_H

#include <stddef.h>

#define LOCK_FILE ".ogm-lock"

struct lock;

/* Takes dir's lock (exclusive when writing, else shared) for `ogm
 * command`. OGM_ERR_BUSY when another process holds it in a conflicting
 * mode (msg names it), OGM_ERR_NOT_FOUND when dir does not exist, OGM_ERR_IO
 * otherwise. A reader never creates the lock file: where there is none (no
 * writer ever ran) or it cannot be opened (a read-only dataset), *out is a
 * lock that holds nothing. The
 * caller frees *out with lock_release(). */
int lock_take(const char *dir, const char *command, int exclusive,
              struct lock **out, char *msg, size_t len);
/* Releases the lock (the file stays: removing it would race with a
 * process about to lock it). NULL is fine. */
void lock_release(struct lock *l);

#endif /* OGM_LOCK_H */
