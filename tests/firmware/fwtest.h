/* fwtest.h - test bench for the firmware core on the sim port
 *
 * Not a mock: the real core runs on the sim port, driven through real
 * encoded protocol frames (ogm_link_host on the "host" side), against a
 * small plant that turns step/dir edges into axis positions and those into
 * home switch states, and the shutter output into its sense input after a
 * delay. Virtual time; one bench per process (the sim port is global).
 */
#ifndef FWTEST_H
#define FWTEST_H

#include <stddef.h>
#include <stdint.h>

#include "ogm_err.h"
#include "ogm_msg.h"
#include "sim_port.h"

#define FWT_MAX_EVENTS 8192

struct fwt_axis {
	int64_t pos;         /* physical position, steps */
	int64_t sw_edge;     /* switch closed at pos <= sw_edge (home_dir -1) */
	int64_t period;      /* > 0: index switch, repeats every period */
	int64_t index_width; /* index switch closed over this many steps */
	int stuck;           /* -1 normal, 0 stuck open, 1 stuck closed */
	int record;          /* 1: store step times in t[] */
	uint64_t *t;         /* step times (rig us), malloc'd */
	size_t n, cap;
	uint64_t dir_change;       /* rig time of the last DIR edge */
	uint32_t setup_violations; /* steps closer than FW_DIR_SETUP_US to a
	                              DIR change */
	uint64_t steps;            /* total steps seen */
};

struct fwt {
	struct fwt_axis ax[OGM_NAXES];
	uint64_t shutter_delay_us; /* sense follows the output this late */
	int shutter_broken;        /* 1: sense never changes */
	uint64_t shutter_due;      /* rig time the sense changes, 0 none */
	int shutter_target;
	uint64_t shutter_out_t; /* rig time of the last SHUTTER output edge */
	uint64_t trigger_t[2];  /* rig time of the last TRIGGER rise, fall */
	uint32_t triggers;      /* TRIGGER rising edges */
	uint32_t drop_every;   /* > 0: lose every n-th host->controller write */
	uint32_t dup_every;    /* > 0: deliver every n-th write twice */
	uint32_t writes;       /* host->controller writes so far */
	uint64_t heartbeat_us; /* > 0: send a heartbeat this often */
	uint64_t next_heartbeat;
	struct ogm_msg ev[FWT_MAX_EVENTS]; /* events received, in order */
	size_t nev;
	uint64_t ev_t[FWT_MAX_EVENTS]; /* rig time each arrived */
};

extern struct fwt fwt;

/* Fresh simulation and plant; the host link is reset. */
void fwt_init(void);
/* Configure all five axes and safety with the bench defaults below. */
#define FWT_SPR 32000         /* steps per revolution, every axis */
#define FWT_VMAX 4000         /* steps/s */
#define FWT_AMAX 8000         /* steps/s^2 */
#define FWT_HOME_OFFSET (-50) /* switch edge position, one-sided axes */
#define FWT_BACKOFF 100
/* Switch edge of each axis: the stage and the light azimuth run both
 * ways, so their switch sits just beyond the negative soft limit. */
int32_t fwt_home_offset(int axis);
/* Position after homing: the edge, backed off. */
#define FWT_HOMED(axis) (fwt_home_offset(axis) + FWT_BACKOFF)
void fwt_configure(uint32_t collision_mdeg, uint32_t deadman_ms,
                   uint32_t settle_us);
/* Home all axes and wait for `homed`; returns the home result. */
int fwt_home_all(void);

/* Send m (through the link), and wait up to 2 s of virtual time for its
 * result; returns result.err (or 1 if none came). *res gets the result. */
int fwt_cmd(const struct ogm_msg *m, struct ogm_msg_result *res);
/* Send without waiting for the result. */
void fwt_send(const struct ogm_msg *m);
/* Shorthands. */
int fwt_move(uint8_t mask, const int32_t pos[OGM_NAXES],
             struct ogm_msg_result *res);
int fwt_simple(uint8_t id, struct ogm_msg_result *res); /* no fields */
/* Advance virtual time to t (rig us), running plant and heartbeats. */
void fwt_run_until(uint64_t t);
/* Wait up to timeout_us for an event of this id received at index >=
 * *from; returns it (and *from after it) or NULL. */
const struct ogm_msg *fwt_wait(uint8_t id, size_t *from, uint64_t timeout_us);
/* 1 if the host link saw the controller reboot since the last call
 * (ogm_link_host_peer_reset: the BOOT flag), else 0. */
int fwt_peer_reset(void);
/* Latest status (get_status). */
struct ogm_msg_status fwt_status(void);
/* Index of the next event to arrive. */
size_t fwt_mark(void);

#endif /* FWTEST_H */
