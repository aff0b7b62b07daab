/* usb_std.h - USB 2.0 chapter 9 standard requests, without hardware
 *
 * usb.c pops a SETUP packet and hands it here; usb_std_request() decides
 * the answer (a reply for the IN data stage, a bare status ACK, or a
 * STALL) and which side effects the driver must carry out (new address,
 * bulk endpoints (de)configured, endpoint halt changed). Keeping this free
 * of registers lets the request logic be tested natively
 * (tests/firmware/stm32f4/test_usb_std.c), like TinyUSB's usbd/dcd split.
 */
#ifndef USB_STD_H
#define USB_STD_H

#include <stdint.h>

#define USB_STD_BUF 64 /* scratch for replies built on the fly */

struct usb_setup {
	uint8_t bm_request_type; /* direction, type, recipient */
	uint8_t b_request;
	uint16_t w_value;
	uint16_t w_index;
	uint16_t w_length; /* most the host takes in the data stage */
};

/* Device state that survives between requests. */
struct usb_std_state {
	uint8_t configured; /* bConfigurationValue in use, 0 = address state */
	uint8_t halt_out;   /* bulk OUT endpoint halted (SET_FEATURE) */
	uint8_t halt_in;    /* bulk IN endpoint halted */
};

enum usb_std_action {
	USB_STD_STALL = 0, /* request error: stall EP0 */
	USB_STD_REPLY,     /* send data[0..len) in the IN data stage */
	USB_STD_ACK,       /* no data stage: send the status ZLP */
};

#define USB_STD_HALT_OUT 0x01u /* usb_std_result.halt_changed bits */
#define USB_STD_HALT_IN 0x02u

struct usb_std_result {
	uint8_t action;       /* enum usb_std_action */
	uint8_t zlp;          /* REPLY: end the data stage with a ZLP */
	uint16_t len;         /* REPLY: bytes, already cut to wLength */
	const uint8_t *data;  /* REPLY: static or in the caller's buf */
	uint8_t set_address;  /* 1: program `address` before the status */
	uint8_t address;      /* SET_ADDRESS value */
	uint8_t reconfigure;  /* 1: reset the bulk endpoints (DATA0, no
	                         halt), enabled iff state->configured */
	uint8_t halt_changed; /* USB_STD_HALT_*: apply state->halt_*; a
	                         cleared halt also resets the toggle */
};

/* The 8 bytes of a SETUP packet, little-endian fields. */
void usb_std_parse(struct usb_setup *s, const uint8_t raw[8]);
/* Back to the default state (bus reset). */
void usb_std_reset(struct usb_std_state *st);
/* Decide the answer to one SETUP; buf (USB_STD_BUF bytes) holds a reply
 * built on the fly until the data stage is sent. */
void usb_std_request(struct usb_std_state *st, const struct usb_setup *s,
                     uint8_t *buf, struct usb_std_result *r);
/* Whether an IN data stage of len bytes, when the host asked for
 * w_length, must end with a zero-length packet (USB 2.0 8.5.3.2). */
int usb_std_needs_zlp(uint16_t len, uint16_t w_length, uint16_t max_packet);

#endif /* USB_STD_H */
