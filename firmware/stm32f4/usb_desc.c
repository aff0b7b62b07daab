/* usb_desc.c - device, configuration and string descriptors
 *
 * USB 2.0 chapter 9.6. One configuration with one vendor-specific
 * interface (no class driver claims it; the host opens it with libusb)
 * and its two bulk endpoints, all numbers from protocol/ogm_usb.h.
 */
#include <stddef.h>
#include <stdint.h>

#include "ogm_usb.h"
#include "usb_desc.h"

#define LO(x) ((uint8_t)((x)&0xff))
#define HI(x) ((uint8_t)(((x) >> 8) & 0xff))

static const uint8_t device_desc[18] = {
        18,                  /* bLength */
        USB_DESC_DEVICE,     /* bDescriptorType */
        LO(OGM_USB_BCD_USB), /* bcdUSB */
        HI(OGM_USB_BCD_USB),
        0x00,             /* bDeviceClass: per interface */
        0x00,             /* bDeviceSubClass */
        0x00,             /* bDeviceProtocol */
        OGM_USB_EP0_SIZE, /* bMaxPacketSize0 */
        LO(OGM_USB_VID),  /* idVendor */
        HI(OGM_USB_VID),
        LO(OGM_USB_PID), /* idProduct */
        HI(OGM_USB_PID),
        LO(OGM_USB_BCD_DEVICE), /* bcdDevice */
        HI(OGM_USB_BCD_DEVICE),
        OGM_USB_STR_MANUFACTURER, /* iManufacturer */
        OGM_USB_STR_PRODUCT,      /* iProduct */
        OGM_USB_STR_SERIAL,       /* iSerialNumber */
        1,                        /* bNumConfigurations */
};

#define CONFIG_TOTAL (9 + 9 + 7 + 7)

static const uint8_t config_desc[CONFIG_TOTAL] = {
        /* configuration */
        9,                      /* bLength */
        USB_DESC_CONFIGURATION, /* bDescriptorType */
        LO(CONFIG_TOTAL),       /* wTotalLength */
        HI(CONFIG_TOTAL),
        1,                        /* bNumInterfaces */
        OGM_USB_CONFIG_VALUE,     /* bConfigurationValue */
        0,                        /* iConfiguration */
        0x80,                     /* bmAttributes: bus powered, no wakeup */
        OGM_USB_MAX_POWER_MA / 2, /* bMaxPower, 2 mA units */
        /* interface */
        9,                   /* bLength */
        USB_DESC_INTERFACE,  /* bDescriptorType */
        OGM_USB_INTERFACE,   /* bInterfaceNumber */
        0,                   /* bAlternateSetting */
        2,                   /* bNumEndpoints */
        OGM_USB_CLASS,       /* bInterfaceClass: vendor specific */
        OGM_USB_SUBCLASS,    /* bInterfaceSubClass */
        OGM_USB_PROTOCOL,    /* bInterfaceProtocol */
        OGM_USB_STR_PRODUCT, /* iInterface */
        /* bulk OUT */
        7,                  /* bLength */
        USB_DESC_ENDPOINT,  /* bDescriptorType */
        OGM_USB_EP_OUT,     /* bEndpointAddress */
        0x02,               /* bmAttributes: bulk */
        LO(OGM_USB_PACKET), /* wMaxPacketSize */
        HI(OGM_USB_PACKET),
        0, /* bInterval: unused for bulk */
        /* bulk IN: as OUT */
        7,
        USB_DESC_ENDPOINT,
        OGM_USB_EP_IN,
        0x02,
        LO(OGM_USB_PACKET),
        HI(OGM_USB_PACKET),
        0,
};

/* An ASCII text as a string descriptor (UTF-16LE). */
static size_t ascii_string(uint8_t *buf, const char *s)
{
	size_t n = 2;
	for (; *s && n + 2 <= USB_DESC_STRING_MAX; s++) {
		buf[n++] = (uint8_t)*s;
		buf[n++] = 0;
	}
	buf[0] = (uint8_t)n;
	buf[1] = USB_DESC_STRING;
	return n;
}

static char serial[OGM_USB_SERIAL_LEN + 1]; /* set by usb_desc_set_serial */

void usb_desc_set_serial(const uint8_t *uid, size_t uid_len)
{
	static const char hex[] = "0123456789ABCDEF";
	if (uid_len > OGM_USB_SERIAL_LEN / 2)
		uid_len = OGM_USB_SERIAL_LEN / 2;
	for (size_t i = 0; i < uid_len; i++) {
		serial[2 * i] = hex[uid[i] >> 4];
		serial[2 * i + 1] = hex[uid[i] & 0xf];
	}
	serial[2 * uid_len] = 0;
}

const uint8_t *usb_desc_get(uint8_t type, uint8_t index, uint16_t langid,
                            uint8_t *buf, size_t *len)
{
	switch (type) {
	case USB_DESC_DEVICE:
		if (index != 0)
			return NULL;
		*len = sizeof(device_desc);
		return device_desc;
	case USB_DESC_CONFIGURATION:
		if (index != 0)
			return NULL;
		*len = sizeof(config_desc);
		return config_desc;
	case USB_DESC_STRING:
		if (index == 0) { /* the list of supported languages */
			buf[0] = 4;
			buf[1] = USB_DESC_STRING;
			buf[2] = LO(OGM_USB_LANGID);
			buf[3] = HI(OGM_USB_LANGID);
			*len = 4;
			return buf;
		}
		/* Only the one language; Windows sometimes asks with 0. */
		if (langid != OGM_USB_LANGID && langid != 0)
			return NULL;
		if (index == OGM_USB_STR_MANUFACTURER)
			*len = ascii_string(buf, OGM_USB_MANUFACTURER);
		else if (index == OGM_USB_STR_PRODUCT)
			*len = ascii_string(buf, OGM_USB_PRODUCT);
		else if (index == OGM_USB_STR_SERIAL && serial[0])
			*len = ascii_string(buf, serial);
		else
			return NULL;
		return buf;
	default: /* device qualifier etc.: a full-speed-only device stalls */
		return NULL;
	}
}
