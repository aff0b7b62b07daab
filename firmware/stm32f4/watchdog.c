/* watchdog.c - board/watchdog.h on the independent watchdog (IWDG)
 *
 * The IWDG counts the LSI oscillator, which the F401/F411 datasheets give
 * as 17..47 kHz (32 kHz typical). The reload is chosen for the slowest
 * LSI, so the timeout never exceeds WATCHDOG_TIMEOUT_MS; with the fastest
 * it is about 90 ms, which is the real deadline for the main loop.
 * Once started, the IWDG cannot be stopped except by a reset.
 */
#include <stdint.h>

#include "board/watchdog.h"
#include "internal.h" // watchdog_init
#include "stm32f4.h"

#define LSI_MIN_HZ 17000u
#define LSI_MAX_HZ 47000u
#define IWDG_PR_DIV4 0u /* prescaler 4 << PR */
#define IWDG_DIV 4u
/* Counts until reset: the largest that is <= the budget at LSI_MIN. */
#define IWDG_COUNTS (WATCHDOG_TIMEOUT_MS * (LSI_MIN_HZ / 1000u) / IWDG_DIV)
_Static_assert(IWDG_COUNTS >= 1 && IWDG_COUNTS <= 4096, "IWDG reload");
_Static_assert(IWDG_COUNTS *IWDG_DIV * 1000u / LSI_MAX_HZ >= 50,
               "IWDG shortest timeout below 50 ms");

#define POLLS 1000000u /* register update takes ~6 LSI periods (< 1 ms) */

static uint8_t reset_by_watchdog;

void watchdog_init(void)
{
	uint32_t csr = RCC->csr;
	reset_by_watchdog = (csr & RCC_CSR_IWDGRSTF) != 0;
	/* Clear every reset flag so the next reset reports only its own. */
	RCC->csr = csr | RCC_CSR_RMVF;
	DBGMCU->apb1_fz |= DBGMCU_APB1_FZ_IWDG; /* not while debug-halted */

	IWDG->kr = IWDG_KEY_START; /* also starts the LSI */
	IWDG->kr = IWDG_KEY_UNLOCK;
	IWDG->pr = IWDG_PR_DIV4;
	IWDG->rlr = IWDG_COUNTS - 1;
	for (uint32_t i = 0;
	     i < POLLS && (IWDG->sr & (IWDG_SR_PVU | IWDG_SR_RVU)); i++)
		;
	IWDG->kr = IWDG_KEY_RELOAD;
}

void watchdog_kick(void)
{
	IWDG->kr = IWDG_KEY_RELOAD;
}

int watchdog_caused_reset(void)
{
	return reset_by_watchdog;
}
