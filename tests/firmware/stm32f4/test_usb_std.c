/* test_usb_std.c - the STM32F4 port's USB standard requests and
 * descriptors, natively: every answer an enumerating host (Linux, libusb,
 * Windows' first 64-byte GET_DESCRIPTOR) depends on, and every request
 * that must stall. */
#include <stdint.h>
#include <string.h>

#include "check.h"
#include "ogm_usb.h"
#include "usb_desc.h"
#include "usb_std.h"

static struct usb_std_state st;
static uint8_t buf[USB_STD_BUF];

static struct usb_std_result req(uint8_t type, uint8_t request, uint16_t value,
                                 uint16_t index, uint16_t length)
{
	uint8_t raw[8] = {type,
	                  request,
	                  (uint8_t)value,
	                  (uint8_t)(value >> 8),
	                  (uint8_t)index,
	                  (uint8_t)(index >> 8),
	                  (uint8_t)length,
	                  (uint8_t)(length >> 8)};
	struct usb_setup s;
	struct usb_std_result r;
	usb_std_parse(&s, raw);
	usb_std_request(&st, &s, buf, &r);
	return r;
}

#define GET_DESC(type, index, lang, len)                                       \
	req(0x80, 6, (uint16_t)((type) << 8 | (index)), lang, len)

/* A string descriptor equals the ASCII text in UTF-16LE. */
static void check_string(struct usb_std_result r, const char *text)
{
	size_t n = strlen(text);
	CHECK_EQ(r.action, USB_STD_REPLY);
	CHECK_EQ(r.len, 2 + 2 * n);
	CHECK_EQ(r.data[0], 2 + 2 * n);
	CHECK_EQ(r.data[1], USB_DESC_STRING);
	for (size_t i = 0; i < n && 2 + 2 * i + 1 < r.len; i++) {
		CHECK_EQ(r.data[2 + 2 * i], (uint8_t)text[i]);
		CHECK_EQ(r.data[3 + 2 * i], 0);
	}
}

static void test_device_descriptor(void)
{
	struct usb_std_result r = GET_DESC(USB_DESC_DEVICE, 0, 0, 64);
	CHECK_EQ(r.action, USB_STD_REPLY);
	CHECK_EQ(r.len, 18);
	CHECK_EQ(r.zlp, 0);
	const uint8_t *d = r.data;
	CHECK_EQ(d[0], 18);
	CHECK_EQ(d[1], USB_DESC_DEVICE);
	CHECK_EQ(d[2] | d[3] << 8, 0x0200);
	CHECK_EQ(d[4], 0); /* class per interface */
	CHECK_EQ(d[7], 64);
	CHECK_EQ(d[8] | d[9] << 8, 0x1209);
	CHECK_EQ(d[10] | d[11] << 8, 0x4f47);
	CHECK_EQ(d[14], OGM_USB_STR_MANUFACTURER);
	CHECK_EQ(d[15], OGM_USB_STR_PRODUCT);
	CHECK_EQ(d[16], OGM_USB_STR_SERIAL);
	CHECK_EQ(d[17], 1);

	/* Cut to wLength (Linux asks for 8 bytes first). */
	r = GET_DESC(USB_DESC_DEVICE, 0, 0, 8);
	CHECK_EQ(r.action, USB_STD_REPLY);
	CHECK_EQ(r.len, 8);
	CHECK_EQ(r.zlp, 0);
	CHECK_EQ(GET_DESC(USB_DESC_DEVICE, 1, 0, 18).action, USB_STD_STALL);
	/* Device qualifier / other speed: full-speed-only devices stall. */
	CHECK_EQ(GET_DESC(6, 0, 0, 10).action, USB_STD_STALL);
	CHECK_EQ(GET_DESC(7, 0, 0, 9).action, USB_STD_STALL);
}

static void test_config_descriptor(void)
{
	struct usb_std_result r = GET_DESC(USB_DESC_CONFIGURATION, 0, 0, 9);
	CHECK_EQ(r.len, 9);
	CHECK_EQ(r.data[2] | r.data[3] << 8, 32);

	r = GET_DESC(USB_DESC_CONFIGURATION, 0, 0, 255);
	CHECK_EQ(r.action, USB_STD_REPLY);
	CHECK_EQ(r.len, 32);
	CHECK_EQ(r.zlp, 0);
	const uint8_t *d = r.data;
	CHECK_EQ(d[4], 1);                    /* one interface */
	CHECK_EQ(d[5], OGM_USB_CONFIG_VALUE); /* bConfigurationValue */
	CHECK_EQ(d[7] & 0xe0, 0x80);          /* bus powered, no wakeup */
	CHECK_EQ(d[8], OGM_USB_MAX_POWER_MA / 2);

	/* Walk the chain: every bLength lands on the next descriptor. */
	int intf = 0, eps = 0, out_ok = 0, in_ok = 0;
	for (size_t o = 0; o < r.len; o += d[o]) {
		CHECK(d[o] >= 2);
		if (d[o] < 2)
			break;
		if (d[o + 1] == USB_DESC_INTERFACE) {
			intf++;
			CHECK_EQ(d[o + 2], OGM_USB_INTERFACE);
			CHECK_EQ(d[o + 4], 2);
			CHECK_EQ(d[o + 5], 0xff);
		} else if (d[o + 1] == USB_DESC_ENDPOINT) {
			eps++;
			CHECK_EQ(d[o], 7);
			CHECK_EQ(d[o + 3], 0x02); /* bulk */
			CHECK_EQ(d[o + 4] | d[o + 5] << 8, 64);
			out_ok += d[o + 2] == 0x01;
			in_ok += d[o + 2] == 0x81;
		}
	}
	CHECK_EQ(intf, 1);
	CHECK_EQ(eps, 2);
	CHECK_EQ(out_ok, 1);
	CHECK_EQ(in_ok, 1);
}

static void test_strings(void)
{
	struct usb_std_result r = GET_DESC(USB_DESC_STRING, 0, 0, 255);
	CHECK_EQ(r.action, USB_STD_REPLY);
	CHECK_EQ(r.len, 4);
	CHECK(memcmp(r.data, "\x04\x03\x09\x04", 4) == 0);

	check_string(GET_DESC(USB_DESC_STRING, 1, 0x0409, 255), "OGM project");
	check_string(GET_DESC(USB_DESC_STRING, 2, 0x0409, 255),
	             "OGM rig controller");
	static const uint8_t uid[12] = {0x01, 0x23, 0x45, 0x67, 0x89, 0xab,
	                                0xcd, 0xef, 0x00, 0x5a, 0xa5, 0xff};
	usb_desc_set_serial(uid, sizeof(uid));
	check_string(GET_DESC(USB_DESC_STRING, 3, 0x0409, 255),
	             "0123456789ABCDEF005AA5FF");
	CHECK_EQ(strlen("0123456789ABCDEF005AA5FF"), OGM_USB_SERIAL_LEN);
	/* langid 0 is accepted (some hosts), another language is not. */
	check_string(GET_DESC(USB_DESC_STRING, 1, 0, 255), "OGM project");
	CHECK_EQ(GET_DESC(USB_DESC_STRING, 1, 0x0407, 255).action,
	         USB_STD_STALL);
	CHECK_EQ(GET_DESC(USB_DESC_STRING, 4, 0x0409, 255).action,
	         USB_STD_STALL);
	/* Cut: a 2-byte read gives the header only. */
	r = GET_DESC(USB_DESC_STRING, 2, 0x0409, 2);
	CHECK_EQ(r.len, 2);
	CHECK_EQ(r.data[0], 2 + 2 * strlen(OGM_USB_PRODUCT));
}

static void test_zlp_rule(void)
{
	CHECK_EQ(usb_std_needs_zlp(64, 255, 64), 1);  /* ends on boundary */
	CHECK_EQ(usb_std_needs_zlp(128, 255, 64), 1); /* two full packets */
	CHECK_EQ(usb_std_needs_zlp(64, 64, 64), 0);   /* exactly asked */
	CHECK_EQ(usb_std_needs_zlp(50, 255, 64), 0);  /* short packet ends */
	CHECK_EQ(usb_std_needs_zlp(0, 2, 64), 1);     /* empty reply */
}

static void test_address_and_configuration(void)
{
	usb_std_reset(&st);
	struct usb_std_result r = req(0x00, 5, 42, 0, 0);
	CHECK_EQ(r.action, USB_STD_ACK);
	CHECK_EQ(r.set_address, 1);
	CHECK_EQ(r.address, 42);
	CHECK_EQ(req(0x00, 5, 128, 0, 0).action, USB_STD_STALL);
	CHECK_EQ(req(0x00, 5, 3, 0, 0).set_address, 1);

	r = req(0x80, 8, 0, 0, 1); /* GET_CONFIGURATION */
	CHECK_EQ(r.action, USB_STD_REPLY);
	CHECK_EQ(r.len, 1);
	CHECK_EQ(r.data[0], 0);
	/* Interface and bulk endpoints do not exist before configuration. */
	CHECK_EQ(req(0x81, 10, 0, 0, 1).action, USB_STD_STALL);
	CHECK_EQ(req(0x82, 0, 0, 0x81, 2).action, USB_STD_STALL);

	r = req(0x00, 9, 1, 0, 0); /* SET_CONFIGURATION 1 */
	CHECK_EQ(r.action, USB_STD_ACK);
	CHECK_EQ(r.reconfigure, 1);
	CHECK_EQ(st.configured, 1);
	CHECK_EQ(req(0x80, 8, 0, 0, 1).data[0], 1);
	r = req(0x00, 9, 2, 0, 0); /* no such configuration */
	CHECK_EQ(r.action, USB_STD_STALL);
	CHECK_EQ(r.reconfigure, 0);
	CHECK_EQ(st.configured, 1);

	r = req(0x81, 10, 0, 0, 1); /* GET_INTERFACE */
	CHECK_EQ(r.action, USB_STD_REPLY);
	CHECK_EQ(r.data[0], 0);
	CHECK_EQ(req(0x81, 10, 0, 1, 1).action, USB_STD_STALL);
	CHECK_EQ(req(0x01, 11, 0, 0, 0).reconfigure, 1); /* SET_INTERFACE */
	CHECK_EQ(req(0x01, 11, 1, 0, 0).action, USB_STD_STALL);

	r = req(0x00, 9, 0, 0, 0); /* back to the address state */
	CHECK_EQ(r.action, USB_STD_ACK);
	CHECK_EQ(r.reconfigure, 1);
	CHECK_EQ(st.configured, 0);
}

static void test_status_and_halt(void)
{
	usb_std_reset(&st);
	req(0x00, 9, 1, 0, 0);
	struct usb_std_result r = req(0x80, 0, 0, 0, 2); /* device status */
	CHECK_EQ(r.action, USB_STD_REPLY);
	CHECK_EQ(r.len, 2);
	CHECK_EQ(r.data[0] | r.data[1] << 8, 0); /* bus powered, no wakeup */
	CHECK_EQ(req(0x81, 0, 0, 0, 2).action, USB_STD_REPLY);
	CHECK_EQ(req(0x81, 0, 0, 1, 2).action, USB_STD_STALL);
	CHECK_EQ(req(0x80, 0, 0, 0, 1).len, 1); /* cut to wLength */

	CHECK_EQ(req(0x82, 0, 0, 0x81, 2).data[0], 0);
	r = req(0x02, 3, 0, 0x81, 0); /* SET_FEATURE(HALT) bulk IN */
	CHECK_EQ(r.action, USB_STD_ACK);
	CHECK_EQ(r.halt_changed, USB_STD_HALT_IN);
	CHECK_EQ(st.halt_in, 1);
	CHECK_EQ(st.halt_out, 0);
	CHECK_EQ(req(0x82, 0, 0, 0x81, 2).data[0], 1);
	CHECK_EQ(req(0x82, 0, 0, 0x01, 2).data[0], 0);
	r = req(0x02, 1, 0, 0x81, 0); /* CLEAR_FEATURE(HALT) */
	CHECK_EQ(r.action, USB_STD_ACK);
	CHECK_EQ(r.halt_changed, USB_STD_HALT_IN);
	CHECK_EQ(st.halt_in, 0);
	r = req(0x02, 3, 0, 0x01, 0);
	CHECK_EQ(r.halt_changed, USB_STD_HALT_OUT);
	CHECK_EQ(st.halt_out, 1);
	/* SET_CONFIGURATION clears halts. */
	CHECK_EQ(req(0x00, 9, 1, 0, 0).reconfigure, 1);
	CHECK_EQ(st.halt_out, 0);
	/* EP0 halt requests are accepted without effect; others stall. */
	r = req(0x02, 1, 0, 0x80, 0);
	CHECK_EQ(r.action, USB_STD_ACK);
	CHECK_EQ(r.halt_changed, 0);
	CHECK_EQ(req(0x02, 3, 0, 0x02, 0).action, USB_STD_STALL);
	CHECK_EQ(req(0x02, 3, 0, 0x82, 0).action, USB_STD_STALL);
	/* Remote wakeup and test mode: not supported. */
	CHECK_EQ(req(0x00, 3, 1, 0, 0).action, USB_STD_STALL);
	CHECK_EQ(req(0x00, 3, 2, 0, 0).action, USB_STD_STALL);
	CHECK_EQ(req(0x00, 1, 1, 0, 0).action, USB_STD_STALL);
	/* Bus reset forgets everything. */
	usb_std_reset(&st);
	CHECK_EQ(st.configured, 0);
	CHECK_EQ(req(0x82, 0, 0, 0x81, 2).action, USB_STD_STALL);
}

static void test_stalls(void)
{
	usb_std_reset(&st);
	req(0x00, 9, 1, 0, 0);
	/* Vendor and class requests: no handler on this device. */
	CHECK_EQ(req(0xc0, 0x01, 0, 0, 16).action, USB_STD_STALL);
	CHECK_EQ(req(0x40, 0x01, 0, 0, 0).action, USB_STD_STALL);
	CHECK_EQ(req(0xa1, 0x01, 0, 0, 1).action, USB_STD_STALL);
	/* An OUT data stage (SET_DESCRIPTOR) is never accepted. */
	CHECK_EQ(req(0x00, 7, 0x0100, 0, 18).action, USB_STD_STALL);
	/* Direction bit contradicting the request. */
	CHECK_EQ(req(0x00, 6, 0x0100, 0, 0).action, USB_STD_STALL);
	CHECK_EQ(req(0x80, 9, 1, 0, 0).action, USB_STD_STALL);
	/* Unknown standard request (SYNCH_FRAME on a bulk endpoint). */
	CHECK_EQ(req(0x82, 12, 0, 0x81, 2).action, USB_STD_STALL);
	/* Nothing stalled changes state. */
	CHECK_EQ(st.configured, 1);
}

int main(void)
{
	test_device_descriptor();
	test_config_descriptor();
	test_strings();
	test_zlp_rule();
	test_address_and_configuration();
	test_status_and_halt();
	test_stalls();
	return check_report();
}
