/* faultscript.h - the fault-injection language of ogm-sim, and its schedule
 *
 * One fault per line (docs/hil.md "Fault injection" is the reference):
 *
 *   [WHEN] ACTION [ARGS] [for DURATION]      # comment
 *
 *   WHEN     at TIME          rig time since the sim started
 *            at +TIME         after the line was loaded (default: at +0)
 *            on cmd NAME [N] [+TIME]
 *                             the Nth (default 1st) host command NAME
 *                             (ogm_msg.h names: move, home, trigger, ...)
 *                             the controller receives after loading
 *   TIME     a decimal number with a unit: us, ms, s, min, h
 *
 *   link corrupt P [rx|tx|both]   flip one bit of a byte with probability P
 *   link loss P [rx|tx|both]      drop a byte with probability P
 *   link dup P [rx|tx|both]       send a byte twice with probability P
 *   link drop                     close the link connection; reconnects are
 *                                 refused until the fault ends (default 1 s)
 *   host silent                   discard every host->controller byte
 *   reset                         controller power loss (instant)
 *   hang                          controller main loop hangs (watchdog)
 *   timer late TIME               next timer interrupt TIME late (instant)
 *   stall AXIS                    axis motor blocked: every step lost
 *   switch AXIS stuck 0|1         home switch input held
 *   switch AXIS bounce TIME [N]   N (default 3) bounces over TIME per change
 *   shutter jam                   the shutter fails to open
 *   estop                         e-stop pressed (released when it ends)
 *   camera drop [N]               the next N (default 1) frames never come
 *   camera late TIME [N]          the next N frames come TIME late
 *   camera stale [N]              the next N frames ignore an exposure
 *                                 change (keep the previous exposure)
 *
 * rx = host -> controller, tx = controller -> host; P in [0, 1]. AXIS is
 * 0..4 or camera, stage, light_el, light_az, polarizer. "for DURATION"
 * ends the fault after that long (undoing it); without it a lasting
 * fault lasts until the sim exits.
 *
 * The parser reports the first error of a line with its line number and
 * column-free wording ("line 3: unknown action 'foo'"); a script is
 * loaded only when every line parses.
 */
#ifndef HIL_FAULTSCRIPT_H
#define HIL_FAULTSCRIPT_H

#include <stddef.h>
#include <stdint.h>

#define FAULTSCRIPT_MAX 256 /* faults per script (and loaded at run time) */

enum faultscript_action {
	FAULTSCRIPT_LINK_CORRUPT,
	FAULTSCRIPT_LINK_LOSS,
	FAULTSCRIPT_LINK_DUP,
	FAULTSCRIPT_LINK_DROP,
	FAULTSCRIPT_HOST_SILENT,
	FAULTSCRIPT_RESET,
	FAULTSCRIPT_HANG,
	FAULTSCRIPT_TIMER_LATE,
	FAULTSCRIPT_STALL,
	FAULTSCRIPT_SWITCH_STUCK,
	FAULTSCRIPT_SWITCH_BOUNCE,
	FAULTSCRIPT_SHUTTER_JAM,
	FAULTSCRIPT_ESTOP,
	FAULTSCRIPT_CAMERA_DROP,
	FAULTSCRIPT_CAMERA_LATE,
	FAULTSCRIPT_CAMERA_STALE,
	FAULTSCRIPT_CAMERA_REPEAT,
	FAULTSCRIPT_CAMERA_PIXFMT,
};
/* The last action (the fuzz target checks parsed actions against it):
 * move it with a new action. */
#define FAULTSCRIPT_ACTION_LAST FAULTSCRIPT_CAMERA_PIXFMT

enum faultscript_when {
	FAULTSCRIPT_AT,     /* absolute rig time */
	FAULTSCRIPT_AFTER,  /* relative to loading */
	FAULTSCRIPT_ON_CMD, /* on the Nth host command */
};

/* Link direction bits. */
#define FAULTSCRIPT_RX 1u /* host -> controller */
#define FAULTSCRIPT_TX 2u /* controller -> host */

enum faultscript_phase {
	FAULTSCRIPT_WAITING, /* its time or command has not come */
	FAULTSCRIPT_ACTIVE,  /* started, ends at end_us */
	FAULTSCRIPT_DONE,
};

struct faultscript_fault {
	int line; /* source line (1-based) */
	enum faultscript_when when;
	uint64_t t_us;  /* AT/AFTER time, ON_CMD delay */
	int cmd;        /* ON_CMD: message id */
	uint32_t count; /* ON_CMD: Nth command */
	enum faultscript_action action;
	int axis;        /* stall, switch */
	double prob;     /* link corrupt/loss/dup */
	unsigned dir;    /* FAULTSCRIPT_RX | FAULTSCRIPT_TX */
	int level;       /* switch stuck */
	uint64_t arg_us; /* bounce/late/timer durations */
	uint32_t n;      /* bounce count, camera frames */
	uint64_t dur_us; /* "for": 0 = no end */
	/* schedule */
	enum faultscript_phase phase;
	uint32_t seen;   /* ON_CMD: matching commands seen so far */
	uint64_t due_us; /* start time once known, else UINT64_MAX */
	uint64_t end_us; /* end time when active, UINT64_MAX none */
};

/* Starts or ends a fault: on = 1 at its start, 0 at its end (only for
 * faults with a duration, and link drop, which always ends). */
typedef void (*faultscript_apply_fn)(void *ctx,
                                     const struct faultscript_fault *f, int on,
                                     uint64_t t_us);

struct faultscript;

struct faultscript *faultscript_new(faultscript_apply_fn apply, void *ctx);
void faultscript_free(struct faultscript *fs);

/* Parse one line (no newline needed) into *f. Returns 1 for a fault, 0 for
 * a blank or comment line, or OGM_ERR_PARSE with "line N: ..." in err. */
int faultscript_parse_line(const char *text, int line,
                           struct faultscript_fault *f, char *err,
                           size_t errlen);
/* Parse a whole script text and add its faults at time now_us (relative
 * times count from now_us). All or nothing: OGM_OK, OGM_ERR_PARSE (err
 * names the line), OGM_ERR_RANGE (more than FAULTSCRIPT_MAX). */
int faultscript_load(struct faultscript *fs, const char *text, uint64_t now_us,
                     char *err, size_t errlen);
/* faultscript_load() of a file. OGM_ERR_IO if it cannot be read. */
int faultscript_load_file(struct faultscript *fs, const char *path,
                          uint64_t now_us, char *err, size_t errlen);

/* Next time something starts or ends, or UINT64_MAX. */
uint64_t faultscript_next_us(const struct faultscript *fs);
/* Start/end everything due at or before t_us (calls apply). */
void faultscript_advance(struct faultscript *fs, uint64_t t_us);
/* The controller received host command msg_id at t_us (ON_CMD triggers;
 * a fault with no delay starts at once). */
void faultscript_command(struct faultscript *fs, int msg_id, uint64_t t_us);

/* Faults loaded and not yet done. */
unsigned faultscript_pending(const struct faultscript *fs);
/* Fault i (0-based, load order), or NULL. */
const struct faultscript_fault *faultscript_get(const struct faultscript *fs,
                                                unsigned i);
/* "link corrupt", "stall", ...; static storage. */
const char *faultscript_action_name(enum faultscript_action a);

#endif /* HIL_FAULTSCRIPT_H */
