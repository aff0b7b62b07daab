/* command.h - the host link and the dispatch of every host command
 *
 * Frames from board/transport.h go through ogm_link_ctrl (acks, naks,
 * duplicates); each new in-order command is decoded and executed, and
 * answered by exactly one `result` event, queued after the command's data
 * event if it has one (identify_reply, axis_config, status, clock). For
 * commands that start something (home, move, set_polarizer, trigger) the
 * result says whether it was accepted; the completion comes later as its
 * own event (homed, move_done, trigger_done) or as a `fault`. So results
 * always come in command order, each right after its command.
 */
#ifndef COMMAND_H
#define COMMAND_H

#include <stddef.h>
#include <stdint.h>

void command_init(void);
/* Reported in identify_reply.reset_cause (0 or OGM_FAULT_WATCHDOG). */
void command_set_reset_cause(uint8_t cause);
/* Feed bytes read from the transport. */
void command_rx(const uint8_t *buf, size_t n);
/* Main loop: report a finished move (move_done, state back to idle). */
void command_poll(void);

#endif /* COMMAND_H */
