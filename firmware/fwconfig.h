/* fwconfig.h - compile-time constants of the firmware core
 *
 * Every static array of the core is sized here, and the timing constants
 * that the HAL contract depends on live here, so a port can read them.
 */
#ifndef FWCONFIG_H
#define FWCONFIG_H

#define FW_STEP_PULSE_US 2      /* step pulse high time */
#define FW_DIR_SETUP_US 5       /* dir stable before the first step */
#define FW_MOVE_LEAD_US 200     /* a move's first step is at least this late */
#define FW_MAX_STEP_RATE 50000u /* steps/s per axis (>= 20 us per step) */
#define FW_MAX_MOVE_STEPS (1u << 24) /* per axis and move */
#define FW_MAX_MOVE_US 4000000000u   /* a move's duration (about 66 min) */
#define FW_SCHED_MAX_LATE_US 500     /* a timer run later than this: shutdown */
#define FW_EVENT_QUEUE 16            /* controller->host messages in flight */
#define FW_SHUTDOWN_HANDLERS 8
#define FW_COLLISION_MAX_ITER 4096    /* path samples of the collision check */
#define FW_MAX_EXPOSURE_US 600000000u /* 10 min, longest trigger level */

/* config_safety defaults until the host sends its own. */
#define FW_DEFAULT_COLLISION_MDEG 0u /* off */
#define FW_DEFAULT_DEADMAN_MS 0u     /* off */
#define FW_DEFAULT_SETTLE_US 50000u
#define FW_DEFAULT_SHUTTER_TIMEOUT_MS 1000u

#ifndef OGM_FW_BUILD_ID
#define OGM_FW_BUILD_ID 0u
#endif
#ifndef OGM_FW_VERSION
#define OGM_FW_VERSION "0.0.0"
#endif

#endif /* FWCONFIG_H */
