/* port.c - template port: every board/ header function a new chip must
 * provide, with what each must do. Copy this folder to firmware/<chip>/,
 * fill in the register code, and keep the core sources unchanged.
 *
 * It compiles (natively, as a check that the HAL contract is complete and
 * the core builds against it) but does nothing: the bodies are the places
 * to write. Nothing here is run by any test.
 */
#include "board/clock.h"     // clock_now_us
#include "board/gpio.h"      // gpio_write
#include "board/irq.h"       // irq_save
#include "board/timer.h"     // timer_arm
#include "board/transport.h" // transport_read
#include "board/watchdog.h"  // watchdog_kick
#include "fw.h"              // fw_timer_isr

/* Extend a free-running 32-bit 1 MHz timer to 64 bits: read it with
 * IRQs masked, count wraps in its overflow interrupt. */
uint64_t clock_now_us(void)
{
	return 0;
}

/* Program the compare channel of the same 1 MHz timer to when_us; its
 * interrupt handler calls fw_timer_isr(). If when_us is already past,
 * pend the interrupt at once (never miss it: sched detects lateness). */
void timer_arm(uint64_t when_us)
{
	(void)when_us;
}

/* Disable the compare interrupt. */
void timer_disarm(void)
{
}

/* The compare interrupt of the step timer. */
void template_timer_irq(void);
void template_timer_irq(void)
{
	/* clear the compare flag here, then: */
	fw_timer_isr();
}

/* Map enum board_pin to a port/bit and the wiring's polarity; write the
 * logical level (1 = asserted). BSRR-style atomic writes: called from the
 * timer interrupt and the main loop. */
void gpio_write(enum board_pin pin, int val)
{
	(void)pin;
	(void)val;
}

/* Read the logical level (inputs debounced by hardware, if at all). */
int gpio_read(enum board_pin pin)
{
	(void)pin;
	return 0;
}

/* Cortex-M: cpsid i / cpsie i, PRIMASK save/restore, wfi. */
void irq_disable(void)
{
}

void irq_enable(void)
{
}

irqstatus_t irq_save(void)
{
	return 0;
}

void irq_restore(irqstatus_t flag)
{
	(void)flag;
}

void irq_wait(void)
{
}

/* Reload the independent watchdog (started before fw_init with a
 * timeout <= WATCHDOG_TIMEOUT_MS). */
void watchdog_kick(void)
{
}

/* Reset-cause register: 1 if the watchdog reset the chip (then clear
 * the flags so the next power-on reads 0). */
int watchdog_caused_reset(void)
{
	return 0;
}

/* Received bytes from the USB bulk OUT endpoint (or a UART), buffered
 * by the interrupt handler; never block. */
size_t transport_read(uint8_t *buf, size_t cap)
{
	(void)buf;
	(void)cap;
	return 0;
}

/* Free space in the bulk IN (or UART TX) buffer. */
size_t transport_write_room(void)
{
	return 0;
}

/* Queue bytes for the host; take at most transport_write_room(). */
size_t transport_write(const uint8_t *buf, size_t len)
{
	(void)buf;
	return len;
}
