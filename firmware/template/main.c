/* main.c - template port's entry: the order every port follows (fw.h) */
#include "fw.h" // fw_init, fw_poll

/* Clocks, GPIO at safe levels, the 1 MHz step timer, the transport, the
 * watchdog: all before fw_init(). */
static void board_init(void)
{
}

int main(void)
{
	board_init();
	fw_init();
	for (;;)
		fw_poll();
}
