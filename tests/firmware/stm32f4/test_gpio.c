/* test_gpio.c - the STM32F4 port's pin map (gpio.c) against the register
 * model and against the pin map table in docs/stm32f4.md
 *
 * The map is recovered from behaviour, not read from the source: which
 * port/bit a gpio_write() sets or resets, and which IDR bit a gpio_read()
 * follows. The test then requires the map to be one-to-one, to leave the
 * USB (PA11/PA12) and SWD (PA13/PA14) pins alone, to configure every pin
 * as the wiring needs, and to equal the documented table row by row
 * (pin and polarity), so the wiring table cannot drift from the firmware.
 *
 * Usage: test_gpio DOCS/stm32f4.md
 */
#include <stdio.h>
#include <string.h>

#include "board/gpio.h"
#include "board/pins.h"
#include "check.h"
#include "internal.h"
#include "regmodel.h"
#include "stm32f4.h"

#define NPORTS 3 /* A, B, C */

struct phys {
	int port; /* 0 = A; -1 not found */
	int pin;
	int active_low;
};

static struct phys map[BOARD_PIN_COUNT];

static const char *const names[BOARD_PIN_COUNT] = {
        "STEP0",   "STEP1", "STEP2",         "STEP3",  "STEP4",  "DIR0",
        "DIR1",    "DIR2",  "DIR3",          "DIR4",   "ENABLE", "SHUTTER",
        "TRIGGER", "LED",   "HOME0",         "HOME1",  "HOME2",  "HOME3",
        "HOME4",   "ESTOP", "SHUTTER_SENSE", "STROBE",
};
_Static_assert(BOARD_PIN_COUNT == 22, "names[] follows board/pins.h");

static void clear_bsrr(void)
{
	for (int p = 0; p < NPORTS; p++)
		GPIO_PORT(p)->bsrr = 0;
}

/* Output: the BSRR store of gpio_write(pin, 1) names port, bit, level. */
static struct phys find_output(enum board_pin pin)
{
	struct phys r = {-1, -1, 0};
	clear_bsrr();
	gpio_write(pin, 1);
	for (int p = 0; p < NPORTS; p++) {
		uint32_t v = GPIO_PORT(p)->bsrr;
		if (!v)
			continue;
		CHECK(r.port < 0); /* exactly one port written */
		CHECK((v & (v - 1)) == 0);
		for (int b = 0; b < 32; b++)
			if (v == 1u << b)
				r = (struct phys){p, b % 16, b >= 16};
	}
	return r;
}

/* Input: the one IDR bit whose change changes gpio_read(pin). */
static struct phys find_input(enum board_pin pin)
{
	struct phys r = {-1, -1, 0};
	for (int p = 0; p < NPORTS; p++)
		GPIO_PORT(p)->idr = 0;
	int idle = gpio_read(pin);
	for (int p = 0; p < NPORTS; p++)
		for (int b = 0; b < 16; b++) {
			GPIO_PORT(p)->idr = 1u << b;
			if (gpio_read(pin) != idle) {
				CHECK(r.port < 0);
				r = (struct phys){p, b, idle == 1};
			}
			GPIO_PORT(p)->idr = 0;
		}
	return r;
}

static void test_map(void)
{
	model_reset();
	gpio_init();
	CHECK_EQ(RCC->ahb1enr & 7u, 7u); /* GPIOA..C clocked */
	for (int p = 0; p < BOARD_PIN_COUNT; p++) {
		map[p] =
		        BOARD_PIN_IS_OUTPUT(p) ? find_output(p) : find_input(p);
		CHECK(map[p].port >= 0);
		if (map[p].port < 0)
			continue;
		volatile struct gpio_regs *g = GPIO_PORT(map[p].port);
		unsigned sh = 2u * (unsigned)map[p].pin;
		if (BOARD_PIN_IS_OUTPUT(p)) {
			CHECK_EQ((g->moder >> sh) & 3u, GPIO_MODE_OUT);
			CHECK_EQ((g->otyper >> map[p].pin) & 1u,
			         0); /* push-pull */
		} else {
			CHECK_EQ((g->moder >> sh) & 3u, GPIO_MODE_IN);
			CHECK_EQ((g->pupdr >> sh) & 3u, GPIO_PULL_UP);
		}
		for (int q = 0; q < p; q++)
			if (map[q].port == map[p].port &&
			    map[q].pin == map[p].pin) {
				fprintf(stderr, "%s and %s share a pin\n",
				        names[p], names[q]);
				check_failures++;
			}
		int reserved = map[p].port == 0 && map[p].pin >= 11 &&
		               map[p].pin <= 14;
		CHECK(!reserved); /* USB and SWD */
	}
	/* USB and SWD pins untouched by gpio_init (reset value 0 here). */
	CHECK_EQ((GPIO_PORT(0)->moder >> 22) & 0xffu, 0);
}

static void test_levels(void)
{
	model_reset();
	gpio_init();
	/* Outputs read back what they drive (ODR), through the polarity. */
	for (int p = 0; p < (int)BOARD_PIN_HOME0; p++) {
		volatile struct gpio_regs *g = GPIO_PORT(map[p].port);
		g->odr = map[p].active_low ? 0 : 1u << map[p].pin;
		CHECK_EQ(gpio_read(p), 1);
		g->odr = map[p].active_low ? 1u << map[p].pin : 0;
		CHECK_EQ(gpio_read(p), 0);
		clear_bsrr();
		gpio_write(p, 0);
		CHECK_EQ(g->bsrr, map[p].active_low ? 1u << map[p].pin
		                                    : 1u << (16 + map[p].pin));
	}
	/* Writes to inputs and out-of-range ids are ignored. */
	clear_bsrr();
	gpio_write(BOARD_PIN_ESTOP, 1);
	gpio_write(BOARD_PIN_COUNT, 1);
	for (int port = 0; port < NPORTS; port++)
		CHECK_EQ(GPIO_PORT(port)->bsrr, 0);
	CHECK_EQ(gpio_read(BOARD_PIN_COUNT), 0);

	/* gpio_force_safe: one store per port, every output at logical 0. */
	uint32_t want[NPORTS] = {0};
	for (int p = 0; p < (int)BOARD_PIN_HOME0; p++)
		want[map[p].port] |= map[p].active_low
		                             ? 1u << map[p].pin
		                             : 1u << (16 + map[p].pin);
	clear_bsrr();
	gpio_force_safe();
	for (int port = 0; port < NPORTS; port++)
		CHECK_EQ(GPIO_PORT(port)->bsrr, want[port]);
	/* ENABLE and LED are the active-low outputs (drivers' /EN, LED to
	 * 3.3 V); the e-stop is active high (normally closed to GND). */
	CHECK_EQ(map[BOARD_PIN_ENABLE].active_low, 1);
	CHECK_EQ(map[BOARD_PIN_LED].active_low, 1);
	CHECK_EQ(map[BOARD_PIN_STEP0].active_low, 0);
	CHECK_EQ(map[BOARD_PIN_ESTOP].active_low, 0);
}

/* Every row "| NAME ... | Pxn | dir | level ... |" of the doc's table. */
static void test_doc(const char *path)
{
	FILE *f = fopen(path, "r");
	CHECK(f != NULL);
	if (!f)
		return;
	char line[512];
	int seen[BOARD_PIN_COUNT] = {0};
	while (fgets(line, sizeof(line), f)) {
		char name[64], pin[16], dir[64], level[128];
		if (sscanf(line,
		           "| %63[A-Z_0-9] %*[^|]| %15s | %63[^|]| %127[^|]",
		           name, pin, dir, level) != 4 &&
		    sscanf(line, "| %63[A-Z_0-9] | %15s | %63[^|]| %127[^|]",
		           name, pin, dir, level) != 4)
			continue;
		int id = -1;
		for (int p = 0; p < BOARD_PIN_COUNT; p++)
			if (strcmp(name, names[p]) == 0)
				id = p;
		if (id < 0 || pin[0] != 'P' || pin[1] < 'A' || pin[1] > 'C')
			continue;
		seen[id]++;
		int port = pin[1] - 'A', num = -1;
		sscanf(pin + 2, "%d", &num);
		int doc_low = strstr(level, "low") != NULL;
		if (port != map[id].port || num != map[id].pin ||
		    doc_low != map[id].active_low) {
			fprintf(stderr,
			        "%s: doc says %s (%s), firmware has P%c%d "
			        "(active %s)\n",
			        names[id], pin,
			        doc_low ? "active low" : "active high",
			        'A' + map[id].port, map[id].pin,
			        map[id].active_low ? "low" : "high");
			check_failures++;
		}
	}
	fclose(f);
	for (int p = 0; p < BOARD_PIN_COUNT; p++)
		if (seen[p] != 1) {
			fprintf(stderr, "%s: %d rows in the doc's pin map\n",
			        names[p], seen[p]);
			check_failures++;
		}
}

int main(int argc, char **argv)
{
	test_map();
	test_levels();
	CHECK_EQ(argc, 2);
	if (argc == 2)
		test_doc(argv[1]);
	return check_report();
}
