/* events.h - controller->host messages: a FIFO and the link's sender side
 *
 * Everything the controller sends goes through one FIFO in order, so a
 * command's data event always precedes its `result`. Messages may be
 * pushed from the timer interrupt; they are encoded at once and sent from
 * the main loop when the transport has room for the whole frame.
 */
#ifndef EVENTS_H
#define EVENTS_H

#include <stdint.h>

#include "ogm_link.h" // struct ogm_link_ctrl

struct ogm_msg;

void events_init(void);
/* The link (owned by command.c) the events go out on. */
void events_set_link(struct ogm_link_ctrl *link);
/* Queue m. Returns OGM_OK, or OGM_ERR_OVERFLOW when the FIFO is full
 * (the event is dropped; counted by events_dropped()). */
int events_push(const struct ogm_msg *m);
/* Queue a `result` for command id cmd. */
void events_result(uint8_t cmd, int err, uint8_t axis, int32_t detail);
/* Main loop: send what fits into the transport. */
void events_flush(void);
uint32_t events_dropped(void);

#endif /* EVENTS_H */
