/* test_watchdog.c - the STM32F4 port's IWDG setup and reset-cause latch
 * (watchdog.c) against the register model: the reset cause is taken from
 * RCC_CSR before the flags are cleared, and the IWDG is started with a
 * reload that keeps the timeout within WATCHDOG_TIMEOUT_MS for the slowest
 * LSI (17 kHz) and above 50 ms for the fastest (47 kHz).
 */
#include <stdint.h>

#include "board/watchdog.h"
#include "check.h"
#include "internal.h"
#include "regmodel.h"
#include "stm32f4.h"

static void boot(uint32_t csr)
{
	model_reset();
	RCC->csr = csr;
	watchdog_init();
}

int main(void)
{
	/* Power-on: not a watchdog reset; flags cleared for the next one. */
	boot(RCC_CSR_PORRSTF | RCC_CSR_PINRSTF | RCC_CSR_LSIRDY);
	CHECK_EQ(watchdog_caused_reset(), 0);
	CHECK(RCC->csr & RCC_CSR_RMVF);
	/* Prescaler /4, reload 1061: 1062 counts. */
	CHECK_EQ(IWDG->pr, 0);
	CHECK_EQ(IWDG->rlr, 1061);
	unsigned counts = IWDG->rlr + 1, div = 4u << IWDG->pr;
	CHECK(counts * div * 1000u / 17000u <= WATCHDOG_TIMEOUT_MS);
	CHECK(counts * div * 1000u / 47000u >= 50);
	CHECK_EQ(IWDG->kr, IWDG_KEY_RELOAD); /* last key: started, reloaded */
	CHECK(DBGMCU->apb1_fz & DBGMCU_APB1_FZ_IWDG);

	/* A watchdog reset (the pin flag is set with it on STM32). */
	boot(RCC_CSR_IWDGRSTF | RCC_CSR_PINRSTF);
	CHECK_EQ(watchdog_caused_reset(), 1);
	/* A software reset is not a watchdog reset. */
	boot(RCC_CSR_SFTRSTF | RCC_CSR_PINRSTF);
	CHECK_EQ(watchdog_caused_reset(), 0);

	IWDG->kr = 0;
	watchdog_kick();
	CHECK_EQ(IWDG->kr, IWDG_KEY_RELOAD);
	return check_report();
}
