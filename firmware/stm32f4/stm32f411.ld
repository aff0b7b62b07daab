/* stm32f411.ld - STM32F411xE (e.g. the WeAct "Black Pill" F411CEU6):
 * 512 KiB flash, 128 KiB SRAM (RM0383 2.3). The project budgets itself
 * far below that (64 KiB flash, 24 KiB static RAM, scripts/firmware-size.sh). */
MEMORY
{
	FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 512K
	RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
INCLUDE stm32f4-sections.ld
