/* sim_port.c - board/ headers on a PC, in virtual time (see sim_port.h) */
#include "sim_port.h"

#include <string.h>

#include "board/clock.h"     // clock_now_us
#include "board/gpio.h"      // gpio_write
#include "board/irq.h"       // irq_save
#include "board/timer.h"     // timer_arm
#include "board/transport.h" // transport_read
#include "board/watchdog.h"  // watchdog_kick
#include "fw.h"              // fw_init

#define RX_CAP 4096  /* host -> controller bytes not yet read */
#define TX_CAP 65536 /* controller -> host bytes not yet drained */

struct ring {
	uint8_t *buf;
	size_t cap, head, len; /* head: oldest byte */
};

static uint8_t rx_mem[RX_CAP], tx_mem[TX_CAP];
static struct ring rx = {rx_mem, RX_CAP, 0, 0};
static struct ring tx = {tx_mem, TX_CAP, 0, 0};

static uint64_t now;     /* rig time */
static uint64_t boot_at; /* rig time of the last reset */
static uint8_t pins[BOARD_PIN_COUNT];
static uint8_t armed;
static uint64_t timer_at;  /* rig time the timer is armed for */
static uint32_t late_next; /* delay for the next timer interrupt */
static uint8_t hung;
static uint64_t last_kick; /* rig time */
static uint8_t wd_reset;   /* the current boot followed a watchdog reset */
static int depth;          /* nesting of core calls */
static uint8_t poll_pending;
static sim_pin_hook_fn hook;
static void *hook_ctx;
static struct sim_edge edges[SIM_EDGE_LOG];
static size_t edge_head, edge_len;
static uint32_t edge_lost;
static uint32_t resets, wd_resets;
static uint64_t timer_irqs;

static size_t ring_put(struct ring *r, const uint8_t *p, size_t n)
{
	size_t k = 0;
	while (k < n && r->len < r->cap) {
		r->buf[(r->head + r->len) % r->cap] = p[k++];
		r->len++;
	}
	return k;
}

static size_t ring_get(struct ring *r, uint8_t *p, size_t cap)
{
	size_t k = 0;
	while (k < cap && r->len) {
		p[k++] = r->buf[r->head];
		r->head = (r->head + 1) % r->cap;
		r->len--;
	}
	return k;
}

/* --- board/ headers ---------------------------------------------------- */

uint64_t clock_now_us(void)
{
	return now - boot_at;
}

void timer_arm(uint64_t when_us)
{
	armed = 1;
	timer_at = boot_at + when_us;
}

void timer_disarm(void)
{
	armed = 0;
}

static void log_edge(enum board_pin pin, int level)
{
	if (edge_len == SIM_EDGE_LOG) {
		edge_head = (edge_head + 1) % SIM_EDGE_LOG;
		edge_len--;
		edge_lost++;
	}
	struct sim_edge *e = &edges[(edge_head + edge_len) % SIM_EDGE_LOG];
	e->t_us = now;
	e->pin = (uint8_t)pin;
	e->level = (uint8_t)level;
	edge_len++;
}

void gpio_write(enum board_pin pin, int val)
{
	if ((unsigned)pin >= BOARD_PIN_COUNT || !BOARD_PIN_IS_OUTPUT(pin))
		return;
	uint8_t v = val ? 1 : 0;
	if (pins[pin] == v)
		return;
	pins[pin] = v;
	log_edge(pin, v);
	if (hook)
		hook(hook_ctx, pin, v, now);
}

int gpio_read(enum board_pin pin)
{
	return (unsigned)pin < BOARD_PIN_COUNT ? pins[pin] : 0;
}

/* One thread, and interrupts run only between core calls: nothing to
 * mask. */
void irq_disable(void)
{
}

void irq_enable(void)
{
}

irqstatus_t irq_save(void)
{
	return 0;
}

void irq_restore(irqstatus_t flag)
{
	(void)flag;
}

void irq_wait(void)
{
}

void watchdog_kick(void)
{
	last_kick = now;
}

int watchdog_caused_reset(void)
{
	return wd_reset;
}

size_t transport_read(uint8_t *buf, size_t cap)
{
	return ring_get(&rx, buf, cap);
}

size_t transport_write_room(void)
{
	return tx.cap - tx.len;
}

size_t transport_write(const uint8_t *buf, size_t len)
{
	return ring_put(&tx, buf, len);
}

/* --- running the core --------------------------------------------- */

static void run_poll(void)
{
	do {
		poll_pending = 0;
		if (hung)
			return;
		depth++;
		fw_poll();
		depth--;
	} while (poll_pending);
}

static void power_up(int by_watchdog)
{
	/* outputs fall to their reset level with the supply */
	for (int p = 0; p < BOARD_PIN_COUNT; p++)
		if (BOARD_PIN_IS_OUTPUT(p))
			gpio_write((enum board_pin)p, 0);
	rx.head = rx.len = 0;
	tx.head = tx.len = 0;
	armed = 0;
	late_next = 0;
	hung = 0;
	boot_at = now;
	last_kick = now;
	wd_reset = (uint8_t)by_watchdog;
	depth++;
	fw_init();
	depth--;
	run_poll();
}

void sim_init(void)
{
	memset(pins, 0, sizeof(pins));
	now = 0;
	hook = 0;
	hook_ctx = 0;
	edge_head = edge_len = 0;
	edge_lost = 0;
	resets = wd_resets = 0;
	timer_irqs = 0;
	power_up(0);
}

void sim_reset(void)
{
	resets++;
	power_up(0);
}

uint64_t sim_now_us(void)
{
	return now;
}

uint64_t sim_ctrl_time_us(uint64_t t_us)
{
	return t_us - boot_at;
}

static uint64_t timer_event(void)
{
	if (!armed)
		return SIM_NO_EVENT;
	/* a timer armed in the past fires at once (as on the MCU) */
	uint64_t t = timer_at + late_next;
	return t < now ? now : t;
}

static uint64_t watchdog_event(void)
{
	return hung ? last_kick + (uint64_t)WATCHDOG_TIMEOUT_MS * 1000
	            : SIM_NO_EVENT;
}

uint64_t sim_next_event_us(void)
{
	uint64_t a = timer_event(), b = watchdog_event();
	return a < b ? a : b;
}

/* Run the event due at rig time t (t == sim_next_event_us()). */
static void run_event(uint64_t t)
{
	now = t;
	if (watchdog_event() <= t) {
		resets++;
		wd_resets++;
		power_up(1);
		return;
	}
	armed = 0;
	late_next = 0;
	timer_irqs++;
	depth++;
	fw_timer_isr();
	depth--;
	run_poll();
}

void sim_advance_to(uint64_t t_us)
{
	for (;;) {
		uint64_t e = sim_next_event_us();
		if (e == SIM_NO_EVENT || e > t_us)
			break;
		run_event(e);
	}
	if (t_us > now)
		now = t_us;
}

int sim_step(uint64_t limit_us)
{
	uint64_t e = sim_next_event_us();
	if (e == SIM_NO_EVENT || e > limit_us) {
		if (limit_us > now)
			now = limit_us;
		return 0;
	}
	run_event(e);
	return 1;
}

void sim_pin_set(enum board_pin pin, int level)
{
	if ((unsigned)pin >= BOARD_PIN_COUNT || BOARD_PIN_IS_OUTPUT(pin))
		return;
	uint8_t v = level ? 1 : 0;
	if (pins[pin] == v)
		return;
	pins[pin] = v;
	if (depth)
		poll_pending = 1; /* from the hook: poll after the core call */
	else
		run_poll();
}

int sim_pin_get(enum board_pin pin)
{
	return gpio_read(pin);
}

void sim_set_pin_hook(sim_pin_hook_fn fn, void *ctx)
{
	hook = fn;
	hook_ctx = ctx;
}

size_t sim_edges_read(struct sim_edge *out, size_t max)
{
	size_t k = 0;
	while (k < max && edge_len) {
		out[k++] = edges[edge_head];
		edge_head = (edge_head + 1) % SIM_EDGE_LOG;
		edge_len--;
	}
	return k;
}

uint32_t sim_edges_lost(void)
{
	return edge_lost;
}

void sim_link_rx(const uint8_t *buf, size_t n)
{
	while (n) {
		size_t k = ring_put(&rx, buf, n);
		buf += k;
		n -= k;
		if (depth)
			poll_pending = 1;
		else
			run_poll();
		if (hung && rx.len == rx.cap)
			return; /* nobody reads: the rest is lost */
	}
}

size_t sim_link_tx(uint8_t *buf, size_t cap)
{
	size_t k = ring_get(&tx, buf, cap);
	/* room appeared: queued events may go out now */
	if (k && !depth)
		run_poll();
	return k;
}

size_t sim_link_tx_pending(void)
{
	return tx.len;
}

void sim_hang(int h)
{
	if (h && !hung)
		last_kick = now; /* the loop ran until now */
	hung = h ? 1 : 0;
	if (!hung)
		run_poll();
}

void sim_delay_next_timer(uint32_t late_us)
{
	late_next = late_us;
}

uint32_t sim_resets(void)
{
	return resets;
}

uint32_t sim_watchdog_resets(void)
{
	return wd_resets;
}

uint64_t sim_timer_irqs(void)
{
	return timer_irqs;
}
