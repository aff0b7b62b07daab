/* board/transport.h - the byte stream to the host
 *
 * The frames of protocol/ogm_frame.h travel over it unchanged: USB bulk
 * endpoints on the STM32F4 port (protocol/ogm_usb.h), a byte queue the
 * harness fills and drains on the sim port. Both calls are made only from
 * the main loop (fw_poll), never from an interrupt, and never block.
 */
#ifndef BOARD_TRANSPORT_H
#define BOARD_TRANSPORT_H

#include <stddef.h>
#include <stdint.h>

/* Copy up to cap received bytes into buf; returns how many (0: none). */
size_t transport_read(uint8_t *buf, size_t cap);
/* Bytes transport_write() would take right now. The core writes a frame
 * only when it fits whole, and keeps events queued until then. */
size_t transport_write_room(void);
/* Queue len bytes for the host; returns how many were taken (a short
 * count drops the rest: the link layer recovers lost commands, but lost
 * events are only counted by the host, so ports should buffer at least
 * one OGM_FRAME_MAX). */
size_t transport_write(const uint8_t *buf, size_t len);

#endif /* BOARD_TRANSPORT_H */
