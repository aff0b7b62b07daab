/* stm32f401.ld - STM32F401xC (e.g. the "Black Pill" F401CCU6): 256 KiB
 * flash, 64 KiB SRAM (RM0368 2.3). Selected by -DOGM_STM32_CHIP=F401. */
MEMORY
{
	FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 256K
	RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 64K
}
INCLUDE stm32f4-sections.ld
