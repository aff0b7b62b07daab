/* vcd.h - Value Change Dump (IEEE 1364) trace of one-bit signals
 *
 * For logic-analyser style debugging of the controller's pins in GTKWave
 * or sigrok/PulseView: `ogm-sim serve --vcd trace.vcd`. Timescale 1 us.
 * Only changes are written; times must not go backwards (an earlier time
 * is written as the last one and counted in vcd_reordered()).
 */
#ifndef HIL_VCD_H
#define HIL_VCD_H

#include <stdint.h>

#define VCD_MAX_SIGNALS 64

struct vcd;

/* Create the file (truncating it). NULL with errno set on failure. */
struct vcd *vcd_open(const char *path);
/* Declare a signal before the first vcd_change(); returns its id (>= 0) or
 * OGM_ERR_RANGE when full, OGM_ERR_STATE after the first change. Names are
 * copied; use [A-Za-z0-9_]. initial is its level at time 0. */
int vcd_add_signal(struct vcd *v, const char *name, int initial);
/* Signal id changed to level at t_us. Writes the header on first use. */
void vcd_change(struct vcd *v, int id, int level, uint64_t t_us);
/* Times that had to be clamped (0 in a correct trace). */
uint64_t vcd_reordered(const struct vcd *v);
/* Flush and close; returns OGM_OK or OGM_ERR_IO (a write failed). NULL
 * is fine. */
int vcd_close(struct vcd *v);

#endif /* HIL_VCD_H */
