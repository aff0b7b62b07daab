/* ogm_err.h - the one error enum of the OGM project
 *
 * Shared by firmware, host and simulator: OGM_OK is 0, every error is
 * negative, and ogm_strerror() names it. Firmware sends these codes to the
 * host unchanged (in the `result` event), so values are part of the wire
 * protocol: append new codes at the end, never renumber.
 */
#ifndef OGM_ERR_H
#define OGM_ERR_H

/* X(name, value, text) */
#define OGM_ERR_TABLE(X)                                                       \
	X(OGM_OK, 0, "success")                                                \
	X(OGM_ERR_INVAL, -1, "invalid argument")                               \
	X(OGM_ERR_RANGE, -2, "value out of range")                             \
	X(OGM_ERR_NOMEM, -3, "out of memory")                                  \
	X(OGM_ERR_IO, -4, "input/output error")                                \
	X(OGM_ERR_TIMEOUT, -5, "timed out")                                    \
	X(OGM_ERR_CRC, -6, "CRC mismatch")                                     \
	X(OGM_ERR_FRAME, -7, "malformed frame")                                \
	X(OGM_ERR_SEQ, -8, "sequence number out of order")                     \
	X(OGM_ERR_OVERFLOW, -9, "buffer too small")                            \
	X(OGM_ERR_UNKNOWN_MSG, -10, "unknown message")                         \
	X(OGM_ERR_VERSION, -11, "protocol version or dictionary mismatch")     \
	X(OGM_ERR_BUSY, -12, "busy")                                           \
	X(OGM_ERR_STATE, -13, "not allowed in the current state")              \
	X(OGM_ERR_NOT_HOMED, -14, "axis not homed")                            \
	X(OGM_ERR_FAULT, -15, "fault latched")                                 \
	X(OGM_ERR_ESTOP, -16, "emergency stop active")                         \
	X(OGM_ERR_SOFT_LIMIT, -17, "outside the axis soft limits")             \
	X(OGM_ERR_COLLISION, -18, "light arm too close to camera arm")         \
	X(OGM_ERR_NOT_SETTLED, -19, "axes not settled")                        \
	X(OGM_ERR_SHUTTER, -20, "shutter not in the required state")           \
	X(OGM_ERR_NODEV, -21, "no such device")                                \
	X(OGM_ERR_NOT_SUPPORTED, -22, "not supported")                         \
	X(OGM_ERR_FORMAT, -23, "bad file or data format")                      \
	X(OGM_ERR_PARSE, -24, "parse error")                                   \
	X(OGM_ERR_EXISTS, -25, "already exists")                               \
	X(OGM_ERR_INTERRUPTED, -26, "interrupted")                             \
	X(OGM_ERR_DISCONNECTED, -27, "link disconnected")                      \
	X(OGM_ERR_CAMERA, -28, "camera error")                                 \
	X(OGM_ERR_DROPPED, -29, "frame dropped")                               \
	X(OGM_ERR_NOT_FOUND, -30, "not found")                                 \
	X(OGM_ERR_AXIS, -31, "no such axis or axis not configured")

enum ogm_err {
#define OGM_ERR_ENUM_(name, value, text) name = value,
	OGM_ERR_TABLE(OGM_ERR_ENUM_)
#undef OGM_ERR_ENUM_
};

/* Human-readable text for an error code; never NULL, static storage. */
const char *ogm_strerror(int err);
/* The enum's name ("OGM_ERR_TIMEOUT"); never NULL, static storage. */
const char *ogm_errname(int err);

#endif /* OGM_ERR_H */
