/* usb_std.c - the standard requests this device answers (USB 2.0 9.4)
 *
 * One configuration (OGM_USB_CONFIG_VALUE), one interface with one
 * alternate setting, two bulk endpoints; bus powered without remote
 * wakeup. Every class or vendor request, every request with an OUT data
 * stage and every request the state does not allow (interface or bulk
 * endpoint queries before SET_CONFIGURATION) is a request error: STALL.
 */
#include <stddef.h>
#include <stdint.h>

#include "ogm_usb.h"
#include "usb_desc.h" // usb_desc_get
#include "usb_std.h"

_Static_assert(USB_STD_BUF >= USB_DESC_STRING_MAX, "reply buffer");

#define REQ_GET_STATUS 0
#define REQ_CLEAR_FEATURE 1
#define REQ_SET_FEATURE 3
#define REQ_SET_ADDRESS 5
#define REQ_GET_DESCRIPTOR 6
#define REQ_GET_CONFIGURATION 8
#define REQ_SET_CONFIGURATION 9
#define REQ_GET_INTERFACE 10
#define REQ_SET_INTERFACE 11
#define FEATURE_ENDPOINT_HALT 0
#define RT_DIR_IN 0x80
#define RT_TYPE_MASK 0x60
#define RT_TYPE_STANDARD 0x00
#define RT_RECIP_MASK 0x1f
#define RT_RECIP_DEVICE 0
#define RT_RECIP_INTERFACE 1
#define RT_RECIP_ENDPOINT 2

void usb_std_parse(struct usb_setup *s, const uint8_t raw[8])
{
	s->bm_request_type = raw[0];
	s->b_request = raw[1];
	s->w_value = (uint16_t)(raw[2] | raw[3] << 8);
	s->w_index = (uint16_t)(raw[4] | raw[5] << 8);
	s->w_length = (uint16_t)(raw[6] | raw[7] << 8);
}

void usb_std_reset(struct usb_std_state *st)
{
	st->configured = 0;
	st->halt_out = 0;
	st->halt_in = 0;
}

int usb_std_needs_zlp(uint16_t len, uint16_t w_length, uint16_t max_packet)
{
	return len < w_length && len % max_packet == 0;
}

static void reply(struct usb_std_result *r, const uint8_t *data, size_t len,
                  uint16_t w_length)
{
	if (len > w_length)
		len = w_length;
	r->action = USB_STD_REPLY;
	r->data = data;
	r->len = (uint16_t)len;
	r->zlp = (uint8_t)usb_std_needs_zlp(r->len, w_length, OGM_USB_EP0_SIZE);
}

/* The halt flag of the endpoint wIndex names: NULL for EP0 (never halted
 * by request), *bad = 1 for an endpoint this state does not have. */
static uint8_t *halt_of(struct usb_std_state *st, uint16_t w_index,
                        uint8_t *bit, int *bad)
{
	*bad = 0;
	if ((w_index & 0x7f) == 0)
		return NULL;
	if (st->configured && w_index == OGM_USB_EP_OUT) {
		*bit = USB_STD_HALT_OUT;
		return &st->halt_out;
	}
	if (st->configured && w_index == OGM_USB_EP_IN) {
		*bit = USB_STD_HALT_IN;
		return &st->halt_in;
	}
	*bad = 1;
	return NULL;
}

static void set_configured(struct usb_std_state *st, uint8_t value,
                           struct usb_std_result *r)
{
	st->configured = value;
	st->halt_out = 0;
	st->halt_in = 0;
	r->reconfigure = 1;
	r->action = USB_STD_ACK;
}

static void standard(struct usb_std_state *st, const struct usb_setup *s,
                     uint8_t *buf, struct usb_std_result *r)
{
	uint8_t recip = s->bm_request_type & RT_RECIP_MASK;
	uint8_t *halt, bit = 0;
	int bad;

	switch (s->b_request) {
	case REQ_GET_STATUS:
		buf[0] = 0; /* bus powered, no remote wakeup / not halted */
		buf[1] = 0;
		if (recip == RT_RECIP_ENDPOINT) {
			halt = halt_of(st, s->w_index, &bit, &bad);
			if (bad)
				return;
			buf[0] = halt ? *halt : 0;
		} else if (recip == RT_RECIP_INTERFACE) {
			if (!st->configured || s->w_index != OGM_USB_INTERFACE)
				return;
		} else if (recip != RT_RECIP_DEVICE) {
			return;
		}
		reply(r, buf, 2, s->w_length);
		return;
	case REQ_CLEAR_FEATURE:
	case REQ_SET_FEATURE:
		/* Only ENDPOINT_HALT: no remote wakeup, no test modes. */
		if (recip != RT_RECIP_ENDPOINT ||
		    s->w_value != FEATURE_ENDPOINT_HALT)
			return;
		halt = halt_of(st, s->w_index, &bit, &bad);
		if (bad)
			return;
		if (halt) {
			*halt = s->b_request == REQ_SET_FEATURE;
			r->halt_changed = bit;
		}
		r->action = USB_STD_ACK;
		return;
	case REQ_SET_ADDRESS:
		if (recip != RT_RECIP_DEVICE || s->w_value > 127 ||
		    s->w_index != 0)
			return;
		r->set_address = 1;
		r->address = (uint8_t)s->w_value;
		r->action = USB_STD_ACK;
		return;
	case REQ_GET_DESCRIPTOR: {
		size_t len;
		const uint8_t *d = usb_desc_get((uint8_t)(s->w_value >> 8),
		                                (uint8_t)s->w_value, s->w_index,
		                                buf, &len);
		if (d)
			reply(r, d, len, s->w_length);
		return;
	}
	case REQ_GET_CONFIGURATION:
		buf[0] = st->configured;
		reply(r, buf, 1, s->w_length);
		return;
	case REQ_SET_CONFIGURATION:
		/* Setting the current value again still resets the
		 * endpoints (USB 2.0 9.1.1.5: toggles back to DATA0). */
		if (s->w_value == 0 || s->w_value == OGM_USB_CONFIG_VALUE)
			set_configured(st, (uint8_t)s->w_value, r);
		return;
	case REQ_GET_INTERFACE:
		if (!st->configured || s->w_index != OGM_USB_INTERFACE)
			return;
		buf[0] = 0; /* the only alternate setting */
		reply(r, buf, 1, s->w_length);
		return;
	case REQ_SET_INTERFACE:
		if (!st->configured || s->w_index != OGM_USB_INTERFACE ||
		    s->w_value != 0)
			return;
		set_configured(st, st->configured, r);
		return;
	default:
		return;
	}
}

void usb_std_request(struct usb_std_state *st, const struct usb_setup *s,
                     uint8_t *buf, struct usb_std_result *r)
{
	*r = (struct usb_std_result){.action = USB_STD_STALL};
	if ((s->bm_request_type & RT_TYPE_MASK) != RT_TYPE_STANDARD)
		return;
	/* Host-to-device with data (SET_DESCRIPTOR): not supported. */
	if (!(s->bm_request_type & RT_DIR_IN) && s->w_length != 0)
		return;
	/* A device-to-host request must have the IN direction bit and vice
	 * versa; a mismatch is a malformed request. */
	int want_in = s->b_request == REQ_GET_STATUS ||
	              s->b_request == REQ_GET_DESCRIPTOR ||
	              s->b_request == REQ_GET_CONFIGURATION ||
	              s->b_request == REQ_GET_INTERFACE;
	if (want_in != ((s->bm_request_type & RT_DIR_IN) != 0))
		return;
	standard(st, s, buf, r);
}
