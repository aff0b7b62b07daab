/* demo.h - `ogm demo`: the whole pipeline against the simulated rig
 *
 * Starts build/bin/ogm-sim serve as a child with sockets in a fresh
 * temporary directory, captures the default plan (the paper's 648
 * directions x 6 exposures, dark + white + sample) on the simulated
 * "silk-red" sample at a small ROI in virtual time, then runs
 * `ogm separate` and `ogm report` on it and prints where the report is.
 */
#ifndef OGM_DEMO_H
#define OGM_DEMO_H

#include <sys/types.h>

/* A running ogm-sim serve child with its sockets (also used by tests). */
struct demo_sim {
	pid_t pid;
	char dir[256];    /* temporary directory holding the sockets */
	char link[300];   /* controller link socket */
	char socket[300]; /* endpoint socket */
};

/* Start `ogm_sim serve --link .. --socket .. extra...` (extra may be
 * NULL-terminated list or NULL) and wait until both sockets accept.
 * OGM_OK, OGM_ERR_NOT_FOUND (no binary), OGM_ERR_TIMEOUT. */
int demo_sim_start(struct demo_sim *d, const char *ogm_sim,
                   const char *const *extra);
/* SIGTERM, wait, remove the sockets and the directory. */
void demo_sim_stop(struct demo_sim *d);
/* Path of ogm-sim next to the running ogm (buf of cap bytes). */
int demo_find_sim(char *buf, size_t cap);

int cmd_demo(int argc, char **argv);

#endif /* OGM_DEMO_H */
