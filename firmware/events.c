/* events.c - FIFO of encoded events, drained into the link */
#include "events.h"

#include <string.h>

#include "board/irq.h"       // irq_save
#include "board/transport.h" // transport_write_room
#include "fwconfig.h"        // FW_EVENT_QUEUE
#include "ogm_err.h"         // OGM_ERR_OVERFLOW
#include "ogm_msg.h"         // ogm_msg_encode

struct slot {
	uint8_t len;
	uint8_t buf[OGM_MSG_MAX];
};

static struct slot fifo[FW_EVENT_QUEUE];
static uint8_t head, tail, count; /* head: next to send */
static uint32_t dropped;
static struct ogm_link_ctrl *link;

void events_init(void)
{
	head = tail = count = 0;
	dropped = 0;
	link = 0;
}

void events_set_link(struct ogm_link_ctrl *l)
{
	link = l;
}

int events_push(const struct ogm_msg *m)
{
	uint8_t buf[OGM_MSG_MAX];
	int n = ogm_msg_encode(m, buf, sizeof(buf));
	if (n < 0)
		return n;
	irqstatus_t f = irq_save();
	if (count >= FW_EVENT_QUEUE) {
		dropped++;
		irq_restore(f);
		return OGM_ERR_OVERFLOW;
	}
	fifo[tail].len = (uint8_t)n;
	memcpy(fifo[tail].buf, buf, (size_t)n);
	tail = (uint8_t)((tail + 1) % FW_EVENT_QUEUE);
	count++;
	irq_restore(f);
	return OGM_OK;
}

void events_result(uint8_t cmd, int err, uint8_t axis, int32_t detail)
{
	struct ogm_msg m;
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_result;
	m.u.result.cmd = cmd;
	m.u.result.err = (int16_t)err;
	m.u.result.axis = axis;
	m.u.result.detail = detail;
	events_push(&m);
}

void events_flush(void)
{
	while (link) {
		struct slot s;
		irqstatus_t f = irq_save();
		if (!count) {
			irq_restore(f);
			return;
		}
		s = fifo[head];
		irq_restore(f);
		if (transport_write_room() < (size_t)s.len + OGM_FRAME_MIN)
			return; /* keep it queued: events are not resent */
		ogm_link_ctrl_send(link, s.buf, s.len);
		f = irq_save();
		head = (uint8_t)((head + 1) % FW_EVENT_QUEUE);
		count--;
		irq_restore(f);
	}
}

uint32_t events_dropped(void)
{
	return dropped;
}
