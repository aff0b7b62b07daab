/* board/irq.h - interrupt masking
 *
 * The core shares state between the timer interrupt (fw_timer_isr) and the
 * main loop (fw_poll); the main loop touches it only inside
 * irq_save()/irq_restore() sections, which the core keeps short (no
 * transport I/O inside).
 */
#ifndef BOARD_IRQ_H
#define BOARD_IRQ_H

#include <stdint.h>

typedef uint32_t irqstatus_t; /* opaque saved mask, port-defined meaning */

void irq_disable(void);
void irq_enable(void);
/* Disable interrupts and return the previous state (nests). */
irqstatus_t irq_save(void);
void irq_restore(irqstatus_t flag);
/* Sleep until the next interrupt (main loop idle); may return at once. */
void irq_wait(void);

#endif /* BOARD_IRQ_H */
