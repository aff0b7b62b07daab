/* usb_desc.h - the controller's USB descriptors (from protocol/ogm_usb.h)
 *
 * No hardware access: usb.c passes the unique id in, so the descriptors
 * are tested natively with the request logic (usb_std.h). */
#ifndef USB_DESC_H
#define USB_DESC_H

#include <stddef.h>
#include <stdint.h>

#define USB_DESC_DEVICE 1
#define USB_DESC_CONFIGURATION 2
#define USB_DESC_STRING 3
#define USB_DESC_INTERFACE 4
#define USB_DESC_ENDPOINT 5

#define USB_DESC_STRING_MAX 64 /* longest string descriptor, bytes */

/* Sets the serial number string from the chip's unique id (uid_len
 * bytes, upper-case hex, at most OGM_USB_SERIAL_LEN / 2 bytes used). */
void usb_desc_set_serial(const uint8_t *uid, size_t uid_len);
/* Descriptor (type, index) for GET_DESCRIPTOR. Device and configuration
 * descriptors are constant; strings are rendered into buf (at least
 * USB_DESC_STRING_MAX bytes). Returns the descriptor and its length in
 * *len, or NULL if there is no such descriptor (the request stalls). */
const uint8_t *usb_desc_get(uint8_t type, uint8_t index, uint16_t langid,
                            uint8_t *buf, size_t *len);

#endif /* USB_DESC_H */
