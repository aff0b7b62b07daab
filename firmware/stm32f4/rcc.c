/* rcc.c - clock tree: 25 MHz HSE -> PLL -> 96 MHz SYSCLK, 48 MHz USB
 *
 * RM0383 6.2 / 6.3.2. The PLL input is HSE/M = 1 MHz (the 1..2 MHz VCO
 * input range; 2 MHz is not reachable from 25 MHz with an integer M while
 * keeping both outputs exact):
 *
 *   F411: VCO = 1 MHz * 192 = 192 MHz; SYSCLK = VCO/2 = 96 MHz (max 100),
 *         USB = VCO/4 = 48 MHz exactly, as the OTG FS needs.
 *   F401: VCO = 1 MHz * 336 = 336 MHz; SYSCLK = VCO/4 = 84 MHz (its max),
 *         USB = VCO/7 = 48 MHz.
 *
 * AHB = SYSCLK, APB2 = SYSCLK, APB1 = SYSCLK/2 (max 50 / 42 MHz); the APB1
 * timers (TIM5) then run at 2 x APB1 = SYSCLK.
 */
#include <stdint.h>

#include "internal.h" // RCC_*_HZ
#include "stm32f4.h"

#ifdef OGM_STM32F401
#define PLL_N 336
#define PLL_P 4
#define PLL_Q 7
#define FLASH_WS 2 /* RM0368 table 6, 2.7-3.6 V: 64 < HCLK <= 84 MHz */
#else
#define PLL_N 192
#define PLL_P 2
#define PLL_Q 4
#define FLASH_WS 3 /* RM0383 table 5, 2.7-3.6 V: 90 < HCLK <= 100 MHz */
#endif
#define PLL_M (RCC_HSE_HZ / 1000000u)

_Static_assert(RCC_HSE_HZ / PLL_M * PLL_N / PLL_P == RCC_SYSCLK_HZ,
               "PLL P output is not SYSCLK");
_Static_assert(RCC_HSE_HZ / PLL_M * PLL_N / PLL_Q == 48000000u,
               "PLL Q output is not the 48 MHz the OTG FS needs");
_Static_assert(RCC_APB1_HZ <= 50000000u, "APB1 above its maximum");
_Static_assert((RCC_PLLCFGR_M(63) | RCC_PLLCFGR_N(511) | RCC_PLLCFGR_P(8) |
                RCC_PLLCFGR_SRC_HSE | RCC_PLLCFGR_Q(15)) == RCC_PLLCFGR_FIELDS,
               "PLLCFGR field mask");

/* Polls with a bound: the HSE crystal starts in about 2 ms, the PLL locks
 * in well under 1 ms; 500000 polls at 16 MHz HSI are far beyond both. */
#define STARTUP_POLLS 500000u

static int wait_set(volatile uint32_t *reg, uint32_t mask, uint32_t want)
{
	for (uint32_t i = 0; i < STARTUP_POLLS; i++)
		if ((*reg & mask) == want)
			return 0;
	return -1;
}

int rcc_init(void)
{
	/* Start from the reset clock tree even if something ran before us
	 * (the ROM DFU bootloader's "leave" jumps here with its own PLL
	 * running): SYSCLK back to HSI, PLL off, as PLLCFGR may only be
	 * written while the PLL is off. */
	RCC->cr |= RCC_CR_HSION;
	if (wait_set(&RCC->cr, RCC_CR_HSIRDY, RCC_CR_HSIRDY))
		return -1;
	RCC->cfgr = 0; /* SW = HSI, all prescalers 1 */
	if (wait_set(&RCC->cfgr, RCC_CFGR_SWS_MASK, 0))
		return -1;
	RCC->cr &= ~RCC_CR_PLLON;
	if (wait_set(&RCC->cr, RCC_CR_PLLRDY, 0))
		return -1;

	RCC->apb1enr |= RCC_APB1ENR_PWREN;
	(void)RCC->apb1enr; /* the enable takes effect before PWR is used */
#ifndef OGM_STM32F401
	/* Scale 1 for more than 84 MHz; the F401's reset value (scale 2)
	 * already allows its 84 MHz. */
	PWR->cr = (PWR->cr & ~PWR_CR_VOS_MASK) | PWR_CR_VOS_SCALE1;
#endif

	RCC->cr |= RCC_CR_HSEON;
	if (wait_set(&RCC->cr, RCC_CR_HSERDY, RCC_CR_HSERDY))
		return -1;

	/* Reserved bits keep their reset value (RM0383 6.3.2). */
	RCC->pllcfgr = (RCC->pllcfgr & ~RCC_PLLCFGR_FIELDS) |
	               RCC_PLLCFGR_SRC_HSE | RCC_PLLCFGR_M(PLL_M) |
	               RCC_PLLCFGR_N(PLL_N) | RCC_PLLCFGR_P(PLL_P) |
	               RCC_PLLCFGR_Q(PLL_Q);
	RCC->cr |= RCC_CR_PLLON;
	if (wait_set(&RCC->cr, RCC_CR_PLLRDY, RCC_CR_PLLRDY))
		return -1;
#ifndef OGM_STM32F401
	/* VOS takes effect once the PLL is on (RM0383 5.1.3). */
	if (wait_set(&PWR->csr, PWR_CSR_VOSRDY, PWR_CSR_VOSRDY))
		return -1;
#endif

	/* Wait states first, checked by reading back, then the switch. */
	FLASH->acr = FLASH_ACR_LATENCY(FLASH_WS) | FLASH_ACR_PRFTEN |
	             FLASH_ACR_ICEN | FLASH_ACR_DCEN;
	if (wait_set(&FLASH->acr, FLASH_ACR_LATENCY_MASK,
	             FLASH_ACR_LATENCY(FLASH_WS)))
		return -1;

	RCC->cfgr = RCC_CFGR_HPRE_DIV1 | RCC_CFGR_PPRE1_DIV2 |
	            RCC_CFGR_PPRE2_DIV1 | RCC_CFGR_SW_PLL;
	return wait_set(&RCC->cfgr, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL);
}
