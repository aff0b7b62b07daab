/* usb_gadget.h - ogm-sim's controller link as a real USB device
 *
 * Presents the simulated controller through Linux's USB gadget stack
 * (configfs + FunctionFS) with the same identity, interface and bulk
 * endpoints as the STM32F4 firmware (protocol/ogm_usb.h), so the host's
 * libusb transport meets a real kernel: on a machine with a UDC, or with
 * dummy_hcd in the VM tier (tests/vm). Needs root, configfs mounted at
 * /sys/kernel/config and the usb_f_fs module.
 *
 * FunctionFS endpoint files block and cannot be polled, so three threads
 * (ep0 events, OUT reader, IN writer) bridge them to one end of a
 * socketpair; the caller sees the link as an ordinary stream socket, exactly
 * like ogm-sim's link socket. Bytes written while the host has not enabled
 * the interface are dropped, as on a real unplugged cable; the protocol's
 * retransmission recovers.
 */
#ifndef OGM_USB_GADGET_H
#define OGM_USB_GADGET_H

struct usb_gadget;

/* Create gadget `name` bound to UDC `udc` (e.g. "dummy_udc.0"), with USB
 * serial `serial`. Returns OGM_OK and *out, or a negative ogm_err with a
 * message on stderr. Free with usb_gadget_free(). */
int usb_gadget_new(struct usb_gadget **out, const char *name, const char *udc,
                   const char *serial);
/* The stream socket carrying the link's bytes; owned by the gadget. */
int usb_gadget_fd(const struct usb_gadget *g);
/* 1 while the host has the interface configured (ENABLE seen, no DISABLE). */
int usb_gadget_enabled(const struct usb_gadget *g);
/* Detach from / attach to the UDC: an unplug and a replug for the host. */
int usb_gadget_unbind(struct usb_gadget *g);
int usb_gadget_bind(struct usb_gadget *g);
/* Unbind, stop the threads, unmount and remove the gadget. NULL is fine. */
void usb_gadget_free(struct usb_gadget *g);

#endif /* OGM_USB_GADGET_H */
