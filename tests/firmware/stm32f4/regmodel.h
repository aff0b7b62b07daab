/* regmodel.h - a memory-backed stand-in for the STM32F4 registers that
 * usb.c, tim5.c, gpio.c and watchdog.c touch, for the native port tests
 * (test_usb.c, test_tim5.c, test_gpio.c, test_watchdog.c)
 *
 * Registers are plain memory (stm32f4.h maps them here when built with
 * STM32F4_MODEL); the test plays the hardware: it queues what the OTG core
 * would put in the RX FIFO, sets the interrupt bits, calls usb_isr(), and
 * reads back what the driver programmed and pushed into the TX FIFOs. It
 * checks the driver's logic against RM0383's programming model as this
 * project reads it; it cannot show that the silicon agrees.
 */
#ifndef REGMODEL_H
#define REGMODEL_H

#include <stddef.h>
#include <stdint.h>

/* Zero every register and FIFO; OTG AHBIDL reads 1 (an idle core). */
void model_reset(void);
/* What the core queues for one SETUP: a SETUP-data entry with its 8
 * bytes, then SETUP-done; sets GINTSTS.RXFLVL. */
void model_rx_setup(const uint8_t setup[8]);
/* One OUT packet on endpoint ep: OUT-data with n bytes, then OUT-done. */
void model_rx_out(unsigned ep, const uint8_t *data, unsigned n);
/* Unread RX FIFO entries (status words). */
unsigned model_rx_pending(void);
/* Bytes the driver pushed into endpoint ep's TX FIFO since the last call;
 * copies up to cap into buf and returns the count (pushes are words: the
 * count is a multiple of 4, padding included). */
size_t model_tx_take(unsigned ep, uint8_t *buf, size_t cap);

#endif /* REGMODEL_H */
