/* ogm_msg.h - every wire message of the OGM rig, defined once
 *
 * OGM_MSG_TABLE is the single definition of the message set. From it
 * ogm_msg.c generates the encoder, the decoder (with bounds checks), the
 * message names and the dictionary string whose CRC-32 is the dictionary
 * hash the host compares at connect. docs/protocol.md is checked against
 * this table by tests/protocol/protodoc.c (ctest protocol.doc).
 *
 * Positions are in motor steps; angles in millidegrees (mdeg); times in
 * microseconds (us) of the controller's clock unless named otherwise.
 * Every host->controller command is answered by exactly one `result` event
 * (after any data event it produces), so the host always learns whether a
 * command was accepted and, if not, why.
 *
 * Freestanding: no heap, no stdio; only stdint.h, stddef.h, string.h.
 */
#ifndef OGM_MSG_H
#define OGM_MSG_H

#include <stddef.h>
#include <stdint.h>

#define OGM_PROTO_VERSION 1
#define OGM_NAXES 5
#define OGM_FW_VERSION_MAX 16 /* max chars of the firmware version string */
#define OGM_FAULT_TEXT_MAX 32 /* max chars of a fault's text */

/* Axis indices: fixed by the rig (docs/architecture.md). */
enum ogm_axis {
	OGM_AXIS_CAMERA = 0,    /* camera arm elevation theta_c */
	OGM_AXIS_STAGE = 1,     /* sample stage rotation about the normal */
	OGM_AXIS_LIGHT_EL = 2,  /* light arm elevation theta_i */
	OGM_AXIS_LIGHT_AZ = 3,  /* light arm azimuth phi_i */
	OGM_AXIS_POLARIZER = 4, /* rotating polarizer in front of the light */
};

/* Controller state machine (firmware/README, docs/firmware.md). */
#define OGM_STATE_TABLE(X)                                                     \
	X(OGM_STATE_BOOT, 0, "boot")                                           \
	X(OGM_STATE_HOMING_REQUIRED, 1, "homing required")                     \
	X(OGM_STATE_HOMING, 2, "homing")                                       \
	X(OGM_STATE_IDLE, 3, "idle")                                           \
	X(OGM_STATE_MOVING, 4, "moving")                                       \
	X(OGM_STATE_FAULT, 5, "fault")                                         \
	X(OGM_STATE_ESTOP, 6, "emergency stop")

/* Why the controller shut down (the `fault` event and status.fault). */
#define OGM_FAULT_TABLE(X)                                                     \
	X(OGM_FAULT_NONE, 0, "none")                                           \
	X(OGM_FAULT_ESTOP, 1, "emergency stop input")                          \
	X(OGM_FAULT_ESTOP_CMD, 2, "emergency stop command")                    \
	X(OGM_FAULT_LIMIT, 3, "unexpected limit switch")                       \
	X(OGM_FAULT_DEADMAN, 4, "host silent longer than the dead-man time")   \
	X(OGM_FAULT_TIMER_PAST, 5, "timer scheduled in the past")              \
	X(OGM_FAULT_WATCHDOG, 6, "watchdog reset")                             \
	X(OGM_FAULT_HOME_NOT_FOUND, 7, "home switch not found")                \
	X(OGM_FAULT_HOME_STUCK, 8, "home switch stuck")                        \
	X(OGM_FAULT_SHUTTER, 9, "shutter did not reach the commanded state")   \
	X(OGM_FAULT_INTERNAL, 10, "internal error")

enum ogm_state {
#define OGM_ENUM_(name, value, text) name = value,
	OGM_STATE_TABLE(OGM_ENUM_)
};
enum ogm_fault { OGM_FAULT_TABLE(OGM_ENUM_) };
#undef OGM_ENUM_

/* status.inputs bits */
#define OGM_IN_ESTOP (1u << 0)        /* e-stop input asserted */
#define OGM_IN_SHUTTER_OPEN (1u << 1) /* shutter sensed open */
#define OGM_IN_SHUTTER_CMD (1u << 2)  /* shutter commanded open */
#define OGM_IN_TRIGGER (1u << 3)      /* camera trigger output active */
#define OGM_IN_STROBE (1u << 4)       /* camera "exposure active" strobe */
/* config_axis.flags bits */
#define OGM_AXIS_F_ENABLED (1u << 0)    /* axis is fitted and configured */
#define OGM_AXIS_F_CONTINUOUS (1u << 1) /* rotation axis, no end stops */
/* trigger.mode */
#define OGM_TRIG_PULSE 0 /* short pulse; camera times its own exposure */
#define OGM_TRIG_LEVEL 1 /* level held for exposure_us (bulb) */

/* Direction of a message. */
#define OGM_H2C 0 /* host -> controller command */
#define OGM_C2H 1 /* controller -> host event */

/*
 * MSG(name, id, dir, doc, fields) - one message.
 * F(type, name, doc)             - scalar field: u8 i8 u16 i16 u32 i32 u64
 * A(type, name, count, doc)      - fixed-length array of scalars
 * S(name, max, doc)              - string, at most `max` chars (length byte
 *                                  on the wire, NUL-terminated in the struct)
 * All integers are little-endian on the wire.
 */
#define OGM_AXIS_CONFIG_FIELDS(F)                                              \
	F(u8, axis, "axis index")                                              \
	F(u8, flags, "OGM_AXIS_F_* bits")                                      \
	F(u32, steps_per_rev, "motor steps per 360 degrees of the axis")       \
	F(i32, min_pos, "soft limit, lowest position (steps)")                 \
	F(i32, max_pos, "soft limit, highest position (steps)")                \
	F(u32, max_speed, "max speed (steps/s)")                               \
	F(u32, max_accel, "max acceleration (steps/s^2)")                      \
	F(i8, home_dir, "direction towards the switch: -1, +1; 0 no switch")   \
	F(i32, home_offset, "position of the switch edge (steps)")             \
	F(u32, home_travel, "max travel searching the switch (steps)")         \
	F(u32, home_fast, "fast approach speed (steps/s)")                     \
	F(u32, home_slow, "slow approach speed (steps/s)")                     \
	F(u32, home_backoff, "back-off distance (steps)")

#define OGM_MSG_TABLE(MSG, F, A, S)                                            \
	MSG(identify, 0x01, OGM_H2C,                                           \
	    "who are you; answered by identify_reply",                         \
	    F(u16, proto_version, "host's OGM_PROTO_VERSION"))                 \
	MSG(get_axis, 0x02, OGM_H2C, "read one axis's configuration",          \
	    F(u8, axis, "axis index"))                                         \
	MSG(config_axis, 0x03, OGM_H2C,                                        \
	    "configure one axis (idle or unhomed)", OGM_AXIS_CONFIG_FIELDS(F)) \
	MSG(config_safety, 0x04, OGM_H2C, "configure the safety limits",       \
	    F(u32, collision_mdeg, "min angle light-camera direction (mdeg)")  \
	            F(u32, deadman_ms,                                         \
	              "max host silence before shutdown; 0 off")               \
	                    F(u32, settle_us,                                  \
	                      "settle time after the last step")               \
	                            F(u32, shutter_timeout_ms,                 \
	                              "max time for the shutter to move"))     \
	MSG(home, 0x05, OGM_H2C, "home the axes in mask",                      \
	    F(u8, mask, "bit per axis"))                                       \
	MSG(move, 0x06, OGM_H2C,                                               \
	    "coordinated absolute move, axes arrive together",                 \
	    F(u8, mask, "bit per axis that moves")                             \
	            A(i32, pos, OGM_NAXES, "target positions (steps)"))        \
	MSG(stop, 0x07, OGM_H2C, "decelerate and stop the axes in mask",       \
	    F(u8, mask, "bit per axis"))                                       \
	MSG(estop, 0x08, OGM_H2C, "emergency stop: shutdown at once", )        \
	MSG(clear_fault, 0x09, OGM_H2C,                                        \
	    "clear a latched fault; homing follows", )                         \
	MSG(get_status, 0x0a, OGM_H2C, "answered by status", )                 \
	MSG(set_shutter, 0x0b, OGM_H2C, "open or close the light shutter",     \
	    F(u8, open, "1 open, 0 closed"))                                   \
	MSG(set_polarizer, 0x0c, OGM_H2C, "rotate the polarizer to an angle",  \
	    F(i32, angle_mdeg, "polarizer angle (mdeg)"))                      \
	MSG(trigger, 0x0d, OGM_H2C,                                            \
	    "fire the camera once settled; trigger_done",                      \
	    F(u32, token, "host's id for this exposure")                       \
	            F(u8, mode, "OGM_TRIG_PULSE or OGM_TRIG_LEVEL") F(         \
	                    u32, exposure_us,                                  \
	                    "exposure (level) or pulse length (pulse)")        \
	                    F(u8, dark,                                        \
	                      "1: dark frame, shutter must be closed"))        \
	MSG(heartbeat, 0x0e, OGM_H2C, "keeps the dead-man timer from firing",  \
	    F(u32, host_ms, "host's clock, for logs"))                         \
	MSG(clock_sync, 0x0f, OGM_H2C, "answered by clock",                    \
	    F(u64, host_us, "host time when sent"))                            \
	MSG(identify_reply, 0x81, OGM_C2H, "answer to identify",               \
	    F(u16, proto_version, "controller's OGM_PROTO_VERSION") F(         \
	            u32, dict_hash, "CRC-32 of the message dictionary")        \
	            F(u32, build_id, "firmware build id") F(u8, naxes,         \
	                                                    "number of axes")  \
	                    F(u8, reset_cause,                                 \
	                      "OGM_FAULT_WATCHDOG after a watchdog reset, "    \
	                      "else 0") S(fw_version, OGM_FW_VERSION_MAX,      \
	                                  "firmware version"))                 \
	MSG(axis_config, 0x82, OGM_C2H, "answer to get_axis",                  \
	    OGM_AXIS_CONFIG_FIELDS(F))                                         \
	MSG(status, 0x83, OGM_C2H, "answer to get_status",                     \
	    F(u8, state, "enum ogm_state") F(u8, fault,                        \
	                                     "enum ogm_fault, latched reason") \
	            F(u8, homed, "bit per homed axis") F(                      \
	                    u8, moving, "bit per moving axis")                 \
	                    F(u8, switches,                                    \
	                      "bit per axis whose home switch is closed")      \
	                            F(u8, inputs, "OGM_IN_* bits") A(          \
	                                    i32, pos, OGM_NAXES,               \
	                                    "commanded positions (steps)")     \
	                                    F(i32, polarizer_mdeg,             \
	                                      "polarizer angle (mdeg)")        \
	                                            F(u64, time_us,            \
	                                              "controller time"))      \
	MSG(result, 0x84, OGM_C2H, "outcome of one command",                   \
	    F(u8, cmd, "id of the command answered")                           \
	            F(i16, err, "OGM_OK or a negative enum ogm_err") F(        \
	                    u8, axis, "axis the error concerns, 0xff none")    \
	                    F(i32, detail,                                     \
	                      "limit or value that was broken, if any"))       \
	MSG(move_done, 0x85, OGM_C2H, "a move finished",                       \
	    F(u8, mask, "axes that moved")                                     \
	            A(i32, pos, OGM_NAXES, "final positions (steps)")          \
	                    F(u64, time_us, "time of the last step"))          \
	MSG(homed, 0x86, OGM_C2H, "homing finished",                           \
	    F(u8, mask, "axes homed")                                          \
	            A(i32, pos, OGM_NAXES, "positions after homing (steps)"))  \
	MSG(limit_hit, 0x87, OGM_C2H, "a switch closed outside homing",        \
	    F(u8, axis, "axis index") A(i32, pos, OGM_NAXES,                   \
	                                "positions when it was seen (steps)")) \
	MSG(fault, 0x88, OGM_C2H, "the controller shut down",                  \
	    F(u8, reason, "enum ogm_fault")                                    \
	            F(u8, axis, "axis concerned, 0xff none")                   \
	                    F(u64, time_us, "controller time")                 \
	                            S(text, OGM_FAULT_TEXT_MAX,                \
	                              "short human-readable reason"))          \
	MSG(trigger_done, 0x89, OGM_C2H, "an exposure finished",               \
	    F(u32, token, "the trigger command's token")                       \
	            F(u64, start_us, "trigger asserted") F(u64, end_us,        \
	                                                   "trigger released") \
	                    F(u8, dark, "1 if taken with the shutter closed")) \
	MSG(clock, 0x8a, OGM_C2H, "answer to clock_sync",                      \
	    F(u64, host_us, "echo of clock_sync.host_us")                      \
	            F(u64, ctrl_us, "controller time when answered"))

/* Message ids: OGM_MSG_MOVE, OGM_MSG_STATUS, ... */
enum ogm_msg_id {
#define OGM_MSG_ID_(name, id, dir, doc, fields) OGM_MSG_ID_##name = id,
	OGM_MSG_TABLE(OGM_MSG_ID_, , , )
#undef OGM_MSG_ID_
};

typedef uint8_t ogm_u8;
typedef int8_t ogm_i8;
typedef uint16_t ogm_u16;
typedef int16_t ogm_i16;
typedef uint32_t ogm_u32;
typedef int32_t ogm_i32;
typedef uint64_t ogm_u64;

/* One struct per message: struct ogm_msg_move { uint8_t mask; int32_t pos[5]; } */
#define OGM_F_DECL_(type, name, doc) ogm_##type name;
#define OGM_A_DECL_(type, name, count, doc) ogm_##type name[count];
#define OGM_S_DECL_(name, max, doc) char name[(max) + 1];
#define OGM_MSG_DECL_(name, id, dir, doc, fields)                              \
	struct ogm_msg_##name {                                                \
		fields                                                         \
	};
OGM_MSG_TABLE(OGM_MSG_DECL_, OGM_F_DECL_, OGM_A_DECL_, OGM_S_DECL_)
#undef OGM_MSG_DECL_

/* Any message: id selects the union member named after the message. */
struct ogm_msg {
	uint8_t id; /* enum ogm_msg_id */
	union {
#define OGM_MSG_MEMBER_(name, id, dir, doc, fields) struct ogm_msg_##name name;
		OGM_MSG_TABLE(OGM_MSG_MEMBER_, OGM_F_DECL_, OGM_A_DECL_,
		              OGM_S_DECL_)
#undef OGM_MSG_MEMBER_
	} u;
};
#undef OGM_F_DECL_
#undef OGM_A_DECL_
#undef OGM_S_DECL_

#define OGM_MSG_MAX                                                            \
	80 /* largest encoded message (id + fields), checked by tests */

/* Encode m into buf (id byte first). Returns the length, or a negative
 * ogm_err: OGM_ERR_UNKNOWN_MSG, OGM_ERR_OVERFLOW, OGM_ERR_RANGE (string too long).
 * The first error in field order wins; nothing past cap is written. */
int ogm_msg_encode(const struct ogm_msg *m, uint8_t *buf, size_t cap);
/* Decode exactly len bytes into m (zeroed first). Returns OGM_OK,
 * OGM_ERR_UNKNOWN_MSG, or OGM_ERR_FRAME (empty, short, long, or a string
 * longer than its max or containing a NUL byte: a decoded message always
 * re-encodes to the same bytes). */
int ogm_msg_decode(struct ogm_msg *m, const uint8_t *buf, size_t len);
/* Largest encoded length of message id (strings at their max), 0 if the id
 * is unknown. Every value is <= OGM_MSG_MAX (checked at compile time). */
size_t ogm_msg_max_len(int id);
/* "move", "status"...; NULL for an unknown id. Static storage. */
const char *ogm_msg_name(int id);
/* OGM_H2C, OGM_C2H, or -1 for an unknown id. */
int ogm_msg_dir(int id);
/* CRC-32 of the dictionary string (names, ids, directions, field types and
 * names, in table order): equal on both ends iff they speak the same messages. */
uint32_t ogm_msg_dict_hash(void);
/* The dictionary string itself (for docs and debugging). */
const char *ogm_msg_dict(void);

const char *ogm_state_name(int state); /* "idle"...; "unknown" otherwise */
const char *ogm_fault_name(int fault); /* reason text; "unknown" otherwise */

#endif /* OGM_MSG_H */
