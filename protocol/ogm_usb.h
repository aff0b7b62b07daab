/* ogm_usb.h - USB identity of the OGM rig controller
 *
 * The controller is a USB 2.0 full-speed device with one vendor-specific
 * interface (no class driver binds to it; the host opens it with libusb)
 * carrying two bulk endpoints. The frames of ogm_frame.h travel over them
 * as a plain byte stream: a frame may span packets and a packet may hold
 * several frames, exactly as on a serial line, so the frame decoder's
 * resynchronisation is the only framing.
 *
 * Users: the STM32F4 firmware's descriptors (firmware/stm32f4/usb_desc.c),
 * the host's libusb transport, and ogm-sim's FunctionFS gadget.
 *
 * The device ends every IN transfer with a short packet (a zero-length one
 * after a full 64-byte packet when nothing more is queued), so a host read
 * of any size returns as soon as the controller has nothing more to say.
 *
 * Freestanding: macros only, no includes.
 */
#ifndef OGM_USB_H
#define OGM_USB_H

/* pid.codes test range (VID 0x1209); a lab that registers its own pair
 * changes these two lines, nothing else. */
#define OGM_USB_VID 0x1209
#define OGM_USB_PID 0x4f47
#define OGM_USB_BCD_DEVICE 0x0100 /* device release 1.00, BCD */
#define OGM_USB_BCD_USB 0x0200    /* USB 2.0 (full speed only) */

#define OGM_USB_EP0_SIZE 64 /* control endpoint max packet size */

/* The one configuration; bus-powered logic (the motors have their own
 * supply), so the draw is the MCU board's. */
#define OGM_USB_CONFIG_VALUE 1
#define OGM_USB_MAX_POWER_MA 100

/* The vendor-specific interface with the byte stream. */
#define OGM_USB_INTERFACE 0
#define OGM_USB_CLASS 0xff /* vendor specific */
#define OGM_USB_SUBCLASS 0x00
#define OGM_USB_PROTOCOL 0x00
#define OGM_USB_EP_OUT 0x01 /* bulk, host -> controller */
#define OGM_USB_EP_IN 0x81  /* bulk, controller -> host */
#define OGM_USB_PACKET 64   /* bulk max packet size (full speed) */

/* String descriptors: indices and texts (ASCII; sent as UTF-16LE). */
#define OGM_USB_LANGID 0x0409 /* English (United States) */
#define OGM_USB_STR_MANUFACTURER 1
#define OGM_USB_STR_PRODUCT 2
#define OGM_USB_STR_SERIAL 3
#define OGM_USB_MANUFACTURER "OGM project"
#define OGM_USB_PRODUCT "OGM rig controller"
/* The serial number is per device: upper-case hex of the MCU's unique id
 * (STM32: 96 bits -> 24 characters), so a host can tell several
 * controllers apart. OGM_USB_SERIAL_LEN is the longest serial a device
 * sends. */
#define OGM_USB_SERIAL_LEN 24

#endif /* OGM_USB_H */
