/* stm32f4-sections.ld - output sections of the OGM STM32F4 firmware
 *
 * INCLUDEd by the chip's script (stm32f411.ld, stm32f401.ld), which
 * defines the FLASH and RAM regions. Layout:
 *
 *   FLASH  .isr_vector (first: the core fetches SP and reset from 0x08000000)
 *          .text, .rodata, .ARM.exidx, then the load image of .data
 *   RAM    .data, .bss, free space, the main stack growing down from the top
 *
 * Static RAM (.data + .bss) is what scripts/firmware-size.sh budgets; the
 * stack is the rest of RAM, and the link fails if less than STACK_MIN
 * would remain.
 */
ENTRY(reset_handler)

STACK_MIN = 4K;

SECTIONS
{
	.isr_vector ORIGIN(FLASH) :
	{
		KEEP(*(.isr_vector))
	} > FLASH

	.text :
	{
		*(.text .text.*)
		*(.glue_7 .glue_7t .vfp11_veneer .v4_bx)
		. = ALIGN(4);
	} > FLASH

	.rodata :
	{
		*(.rodata .rodata.*)
		. = ALIGN(4);
	} > FLASH

	/* Unwind tables libgcc may carry; kept so the link does not warn. */
	.ARM.exidx :
	{
		*(.ARM.exidx* .gnu.linkonce.armexidx.*)
	} > FLASH

	.data :
	{
		. = ALIGN(4);
		_sdata = .;
		*(.data .data.*)
		. = ALIGN(4);
		_edata = .;
	} > RAM AT > FLASH
	_sidata = LOADADDR(.data);

	.bss (NOLOAD) :
	{
		. = ALIGN(4);
		_sbss = .;
		*(.bss .bss.*)
		*(COMMON)
		. = ALIGN(4);
		_ebss = .;
	} > RAM

	/* Full-descending stack, 8-byte aligned as AAPCS requires. */
	_estack = ORIGIN(RAM) + LENGTH(RAM);
	ASSERT(_estack - _ebss >= STACK_MIN, "stm32f4: RAM left for the stack is below STACK_MIN")
	ASSERT((_estack & 7) == 0, "stm32f4: stack top not 8-byte aligned")

	/* No heap: malloc would need `end`, which is not defined, so a
	 * stray malloc (or printf) fails the link instead of the rig. */
	/DISCARD/ :
	{
		*(.init .fini .preinit_array .init_array .fini_array)
	}
}
