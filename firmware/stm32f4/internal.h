/* internal.h - what the STM32F4 port's modules share, never the core
 *
 * The core sees only the firmware/board headers; these are the port's
 * own entry points (init order in main.c) and its clock constants.
 */
#ifndef STM32F4_INTERNAL_H
#define STM32F4_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

/* Clock tree (rcc.c): 25 MHz HSE -> PLL -> 96 MHz SYSCLK, 48 MHz USB. An
 * F401 build (OGM_STM32F401) runs at 84 MHz, its maximum. */
#define RCC_HSE_HZ 25000000u
#ifdef OGM_STM32F401
#define RCC_SYSCLK_HZ 84000000u
#else
#define RCC_SYSCLK_HZ 96000000u
#endif
#define RCC_APB1_HZ (RCC_SYSCLK_HZ / 2)   /* APB1 max 50 MHz (F401: 42) */
#define RCC_APB1_TIM_HZ (RCC_APB1_HZ * 2) /* x2 when APB1 prescaler > 1 */

/* Start HSE and the PLL, set flash wait states and switch SYSCLK to the
 * PLL. Returns 0, or -1 if the HSE or the PLL did not start (then the
 * MCU keeps running on the 16 MHz HSI and USB cannot work). */
int rcc_init(void);

/* TIM5 (tim5.c): the 1 MHz free-running 32-bit counter behind
 * clock_now_us() and the compare channel behind timer_arm(). */
void tim5_init(void);
void tim5_isr(void);
void tim5_delay_us(uint32_t us); /* busy wait, for init sequences */

/* GPIO (gpio.c): every pin of board/pins.h to its safe level. */
void gpio_init(void);
/* Drive the outputs to their safe levels with plain register writes;
 * safe to call from a fault handler with the core in any state. */
void gpio_force_safe(void);

/* Watchdog (watchdog.c): latch the reset cause, then start the IWDG. */
void watchdog_init(void);

/* USB OTG FS device (usb.c). */
void usb_init(void);
void usb_isr(void);
size_t usb_read(uint8_t *buf, size_t cap);
size_t usb_write_room(void);
size_t usb_write(const uint8_t *buf, size_t len);

/* Interrupt priorities (upper nibble used): the step timer preempts USB. */
#define IRQ_PRIO_TIM5 0x00u
#define IRQ_PRIO_OTG_FS 0x40u
void nvic_enable(unsigned irq, uint8_t prio);

#endif /* STM32F4_INTERNAL_H */
