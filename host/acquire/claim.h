/* claim.h - a capture's dataset directory: checked, created, locked
 *
 * Before a capture writes anything it claims its directory DIR
 * (docs/formats.md "Guarantees"):
 * - DIR must not be, or contain, a file the capture reads (the plan, the
 *   rig file): paths are compared resolved (symlinks, `..`).
 * - A new capture takes only a DIR that does not exist, is empty, or is a
 *   dataset of ogm in which nothing was recorded yet (a start that was
 *   killed: its files are removed). Any other non-empty DIR is refused and
 *   left untouched; a dataset with records needs --resume.
 * - --resume takes only a DIR with a capture journal.
 * - One writer per dataset: the claim holds DIR's exclusive lock
 *   (files/lock.h) until released; a second claim fails at once naming the
 *   holder. A new DIR is created with mkdir, which one process wins.
 * - A resumed DIR loses the temporary files a killed run left.
 * - A new dataset in which nothing was recorded is removed again when the
 *   claim is released (DIR is left as it was found), so a failed start
 *   leaves nothing a later run trips on.
 */
#ifndef OGM_ACQUIRE_CLAIM_H
#define OGM_ACQUIRE_CLAIM_H

#include <stddef.h>

struct claim;

/* Whether a capture (resume: of the dataset in dir) may claim dir, given
 * the files it reads (ninputs entries of inputs; NULL and "" are skipped).
 * Nothing is created, locked or removed. */
int claim_check(const char *dir, int resume, const char *const *inputs,
                size_t ninputs, char *msg, size_t len);
/* Claims dir as above: created if new, locked, leftovers cleaned. */
int claim_take(const char *dir, int resume, const char *const *inputs,
               size_t ninputs, struct claim **out, char *msg, size_t len);
/* Something was recorded: the dataset stays whatever happens next. */
void claim_keep(struct claim *cl);
/* 1 if releasing cl now would remove the dataset (a new one with nothing
 * kept). */
int claim_discards(const struct claim *cl);
/* Removes a new dataset that was not kept, releases the lock, frees cl.
 * NULL is fine. */
void claim_release(struct claim *cl);

#endif /* OGM_ACQUIRE_CLAIM_H */
