/* clock.h - the host's timebase: monotonic microseconds, real or virtual
 *
 * Everything in the host that blocks goes through clock_wait(): the
 * controller link, cameras, settle times, operator-free pauses. With real
 * hardware the clock is CLOCK_MONOTONIC and clock_wait() is poll(). With
 * ogm-sim it is the simulator's virtual time: clock_wait() first checks the
 * descriptors without blocking, then asks the sim to run up to until_us
 * (WAIT) and returns at the NOW that ends it, which comes early when the
 * controller wrote bytes or a camera frame arrived (sim_endpoint.h). So a
 * 3.8 h capture runs in seconds, and all timeouts are in rig time.
 *
 * Pass a NULL clock anywhere for CLOCK_MONOTONIC.
 */
#ifndef OGM_CLOCK_H
#define OGM_CLOCK_H

#include <poll.h>
#include <stdint.h>

struct clock;
struct simlink;

/* CLOCK_MONOTONIC. The caller owns it: clock_free(). */
struct clock *clock_new_real(void);
/* The sim's virtual time; sl must outlive the clock. Reads the current
 * virtual time at once (a WAIT for time 0). NULL on error. */
struct clock *clock_new_sim(struct simlink *sl);
void clock_free(struct clock *c);

/* Current time, microseconds. Virtual: the time of the last NOW (virtual
 * time does not move while the host computes). */
uint64_t clock_now_us(struct clock *c);

/* Wait until one of fds[0..n) is readable or the time is until_us
 * (absolute; <= now only checks the fds). fds may be NULL with n 0.
 * Returns the number of fds with revents set (0: the time came, or the sim
 * ended the wait early for a FRAME: callers loop on their own condition),
 * OGM_ERR_INTERRUPTED when a signal arrived (the caller checks its flag),
 * OGM_ERR_DISCONNECTED when the sim went away, OGM_ERR_IO. */
int clock_wait(struct clock *c, struct pollfd *fds, unsigned n,
               uint64_t until_us);
/* clock_wait() with no fds for a duration; OGM_OK or the errors above.
 * Returns early only on error or signal. */
int clock_sleep_us(struct clock *c, uint64_t us);

#endif /* OGM_CLOCK_H */
