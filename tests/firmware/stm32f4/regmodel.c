/* regmodel.c - register memory and OTG FIFO behaviour for the port tests */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "regmodel.h"
#include "stm32f4.h"

struct region {
	uintptr_t base;
	size_t size;
	uint8_t *mem;
};

static uint32_t otg_mem[0x1000 / 4], nvic_mem[0x400 / 4], rcc_mem[0x100 / 4],
        gpioa_mem[0x400 / 4], gpiob_mem[0x400 / 4], gpioc_mem[0x400 / 4],
        uid_mem[4], tim5_mem[0x400 / 4], iwdg_mem[0x10 / 4],
        dbgmcu_mem[0x10 / 4];

static const struct region regions[] = {
        {OTG_FS_BASE, sizeof(otg_mem), (uint8_t *)otg_mem},
        {0xe000e100u, sizeof(nvic_mem), (uint8_t *)nvic_mem},
        {0x40023800u, sizeof(rcc_mem), (uint8_t *)rcc_mem},
        {GPIO_BASE, sizeof(gpioa_mem), (uint8_t *)gpioa_mem},
        {GPIO_BASE + GPIO_STRIDE, sizeof(gpiob_mem), (uint8_t *)gpiob_mem},
        {GPIO_BASE + 2 * GPIO_STRIDE, sizeof(gpioc_mem), (uint8_t *)gpioc_mem},
        {UID_BASE, sizeof(uid_mem), (uint8_t *)uid_mem},
        {TIM5_BASE, sizeof(tim5_mem), (uint8_t *)tim5_mem},
        {0x40003000u, sizeof(iwdg_mem), (uint8_t *)iwdg_mem},
        {0xe0042000u, sizeof(dbgmcu_mem), (uint8_t *)dbgmcu_mem},
};

volatile void *model_reg(uintptr_t addr)
{
	for (size_t i = 0; i < sizeof(regions) / sizeof(regions[0]); i++)
		if (addr >= regions[i].base &&
		    addr < regions[i].base + regions[i].size)
			return regions[i].mem + (addr - regions[i].base);
	fprintf(stderr, "regmodel: access to unmodelled address %#lx\n",
	        (unsigned long)addr);
	abort();
}

#define RXQ 256
static uint32_t rx_sts[RXQ], rx_data[RXQ];
static unsigned sts_head, sts_tail, data_head, data_tail;

#define TXCAP 4096
static uint8_t tx[OTG_NUM_EPS][TXCAP];
static size_t tx_len[OTG_NUM_EPS];

static void update_rxflvl(void)
{
	if (sts_head != sts_tail)
		OTG->gintsts |= OTG_GINT_RXFLVL;
	else
		OTG->gintsts &= ~OTG_GINT_RXFLVL;
}

void model_reset(void)
{
	memset(otg_mem, 0, sizeof(otg_mem));
	memset(nvic_mem, 0, sizeof(nvic_mem));
	memset(rcc_mem, 0, sizeof(rcc_mem));
	memset(gpioa_mem, 0, sizeof(gpioa_mem));
	memset(gpiob_mem, 0, sizeof(gpiob_mem));
	memset(gpioc_mem, 0, sizeof(gpioc_mem));
	memset(tim5_mem, 0, sizeof(tim5_mem));
	memset(iwdg_mem, 0, sizeof(iwdg_mem));
	memset(dbgmcu_mem, 0, sizeof(dbgmcu_mem));
	sts_head = sts_tail = data_head = data_tail = 0;
	memset(tx_len, 0, sizeof(tx_len));
	OTG->grstctl = OTG_GRSTCTL_AHBIDL;
}

static void push_sts(unsigned ep, unsigned n, unsigned pktsts)
{
	rx_sts[sts_head++ % RXQ] = ep | (uint32_t)n << 4 | pktsts << 17;
	update_rxflvl();
}

static void push_data(const uint8_t *p, unsigned n)
{
	for (unsigned i = 0; i < n; i += 4) {
		uint32_t w = 0;
		for (unsigned b = 0; b < 4 && i + b < n; b++)
			w |= (uint32_t)p[i + b] << (8 * b);
		rx_data[data_head++ % RXQ] = w;
	}
}

void model_rx_setup(const uint8_t setup[8])
{
	push_sts(0, 8, OTG_PKTSTS_SETUP_DATA);
	push_data(setup, 8);
	push_sts(0, 0, OTG_PKTSTS_SETUP_DONE);
}

void model_rx_out(unsigned ep, const uint8_t *data, unsigned n)
{
	push_sts(ep, n, OTG_PKTSTS_OUT_DATA);
	push_data(data, n);
	push_sts(ep, 0, OTG_PKTSTS_OUT_DONE);
}

unsigned model_rx_pending(void)
{
	return sts_head - sts_tail;
}

uint32_t otg_rxsts_pop(void)
{
	if (sts_head == sts_tail) {
		fprintf(stderr, "regmodel: GRXSTSP read with RX FIFO empty\n");
		abort();
	}
	uint32_t v = rx_sts[sts_tail++ % RXQ];
	update_rxflvl();
	return v;
}

uint32_t otg_fifo_pop(void)
{
	if (data_head == data_tail) {
		fprintf(stderr, "regmodel: RX FIFO read past its data\n");
		abort();
	}
	return rx_data[data_tail++ % RXQ];
}

void otg_fifo_push(unsigned ep, uint32_t w)
{
	if (ep >= OTG_NUM_EPS || tx_len[ep] + 4 > TXCAP) {
		fprintf(stderr, "regmodel: TX FIFO %u push out of range\n", ep);
		abort();
	}
	for (int b = 0; b < 4; b++)
		tx[ep][tx_len[ep]++] = (uint8_t)(w >> (8 * b));
}

size_t model_tx_take(unsigned ep, uint8_t *buf, size_t cap)
{
	size_t n = tx_len[ep] < cap ? tx_len[ep] : cap;
	memcpy(buf, tx[ep], n);
	tx_len[ep] = 0;
	return n;
}
