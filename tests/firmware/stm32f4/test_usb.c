/* test_usb.c - the STM32F4 OTG FS driver (usb.c) against a register model
 *
 * usb.c is compiled natively with STM32F4_MODEL: its registers are memory
 * (regmodel.c) and this test plays the OTG core. It drives enumeration
 * through the driver's own interrupt handler (bus reset, SETUP packets
 * through the RX FIFO, transfer-complete interrupts) and checks what the
 * driver programs: FIFO sizes, EP0 transfer sizes and data, the device
 * address, the bulk endpoint configuration, bulk IN packetisation with its
 * ZLP rule, bulk OUT flow control, halts and stalls. It shows the driver
 * does what RM0383's programming model says as read here; whether the
 * silicon agrees is for the first board (docs/stm32f4.md).
 */
#include <stdint.h>
#include <string.h>

#include "check.h"
#include "internal.h"
#include "ogm_usb.h"
#include "regmodel.h"
#include "stm32f4.h"
#include "usb_desc.h"

/* internal.h symbols usb.c calls that live in files not built here. */
void tim5_delay_us(uint32_t us)
{
	(void)us;
}

static unsigned nvic_enabled_irq, nvic_enabled_prio;
void nvic_enable(unsigned irq, uint8_t prio)
{
	nvic_enabled_irq = irq;
	nvic_enabled_prio = prio;
}

#define EPENA OTG_EPCTL_EPENA
#define IN0 OTG_IN_EP(0)
#define OUT0 OTG_OUT_EP(0)
#define IN1 OTG_IN_EP(1)
#define OUT1 OTG_OUT_EP(1)

static uint8_t txbuf[4096];

/* Raise core interrupts `gint` (plus RXFLVL if the RX FIFO has entries),
 * run the handler, then drop the bits as the write-1-to-clear would. */
static void isr(uint32_t gint, uint32_t daint)
{
	OTG->gintsts |= gint;
	OTG_DEV->daint = daint;
	usb_isr();
	OTG->gintsts = model_rx_pending() ? OTG_GINT_RXFLVL : 0;
	OTG_DEV->daint = 0;
}

/* The core finished the IN transfer on ep: EPENA drops, XFRC is set. */
static void in_complete(unsigned ep)
{
	OTG_IN_EP(ep)->ctl &= ~EPENA;
	OTG_IN_EP(ep)->intr = OTG_EPINT_XFRC;
	isr(OTG_GINT_IEPINT, 1u << ep);
	OTG_IN_EP(ep)->intr = 0;
}

/* One OUT packet arrives on ep and completes the armed transfer. */
static void out_packet(unsigned ep, const uint8_t *p, unsigned n)
{
	model_rx_out(ep, p, n);
	OTG_OUT_EP(ep)->ctl &= ~EPENA;
	OTG_OUT_EP(ep)->intr = OTG_EPINT_XFRC;
	isr(OTG_GINT_OEPINT, 1u << (16 + ep));
	OTG_OUT_EP(ep)->intr = 0;
}

/* A SETUP; returns the EP0 IN data the driver queued (bytes, word
 * padded) in txbuf. */
static size_t setup(uint8_t type, uint8_t req, uint16_t value, uint16_t index,
                    uint16_t length)
{
	uint8_t raw[8] = {type,
	                  req,
	                  (uint8_t)value,
	                  (uint8_t)(value >> 8),
	                  (uint8_t)index,
	                  (uint8_t)(index >> 8),
	                  (uint8_t)length,
	                  (uint8_t)(length >> 8)};
	IN0->ctl &= ~(EPENA | OTG_EPCTL_STALL);
	OUT0->ctl &= ~(EPENA | OTG_EPCTL_STALL);
	model_rx_setup(raw);
	OUT0->intr = OTG_DOEPINT_STUP;
	isr(OTG_GINT_OEPINT, 1u << 16);
	OUT0->intr = 0;
	CHECK_EQ(model_rx_pending(), 0);
	/* EP0 OUT is always re-armed for the status stage / next SETUP. */
	CHECK(OUT0->ctl & EPENA);
	CHECK_EQ(OUT0->tsiz, OTG_DOEPTSIZ0_STUPCNT(3) | OTG_TSIZ_PKTCNT(1) |
	                             OTG_TSIZ_XFRSIZ(64));
	return model_tx_take(0, txbuf, sizeof(txbuf));
}

static int stalled(void)
{
	return (IN0->ctl & OTG_EPCTL_STALL) && (OUT0->ctl & OTG_EPCTL_STALL);
}

static void bring_up(void)
{
	model_reset();
	static const uint8_t uid[12] = {0xde, 0xad, 0xbe, 0xef, 1, 2,
	                                3,    4,    5,    6,    7, 8};
	memcpy((void *)REG_WORD(UID_BASE), uid, sizeof(uid));
	usb_init();
	isr(OTG_GINT_USBRST, 0);
	isr(OTG_GINT_ENUMDNE, 0);
}

static void test_init(void)
{
	bring_up();
	CHECK(RCC->ahb2enr & RCC_AHB2ENR_OTGFSEN);
	/* PA11/PA12 in alternate function 10. */
	CHECK_EQ((GPIO_PORT(0)->moder >> 22) & 0xf, 0xa);
	CHECK_EQ((GPIO_PORT(0)->afr[1] >> 12) & 0xff, 0xaa);
	CHECK(OTG->gusbcfg & OTG_GUSBCFG_FDMOD);
	CHECK_EQ(OTG->gusbcfg & OTG_GUSBCFG_TRDT_MASK, OTG_GUSBCFG_TRDT(6));
	CHECK_EQ(OTG->gccfg, OTG_GCCFG_PWRDWN | OTG_GCCFG_NOVBUSSENS);
	CHECK_EQ(OTG_DEV->dctl & OTG_DCTL_SDIS, 0); /* connected */
	CHECK_EQ(OTG_DEV->dcfg & 3u, 3u);           /* full speed */
	CHECK(OTG->gahbcfg & OTG_GAHBCFG_GINTMSK);
	CHECK_EQ(nvic_enabled_irq, IRQ_OTG_FS);
	/* After the bus reset: FIFO layout and EP0 ready for SETUP. */
	CHECK_EQ(OTG->grxfsiz, 128);
	CHECK_EQ(OTG->dieptxf0, 32u << 16 | 128);
	CHECK_EQ(OTG->dieptxf[0], 64u << 16 | 160);
	CHECK_EQ(OTG_DEV->daintmsk, 1u | 1u << 16);
	CHECK(OUT0->ctl & EPENA);
	CHECK_EQ(IN0->ctl & 3u, 0); /* EP0 max packet 64 */
	CHECK_EQ(usb_write_room(), 0);
}

static void test_enumeration(void)
{
	bring_up();
	/* Linux's first request: 64 bytes of the device descriptor. */
	size_t n = setup(0x80, 6, 0x0100, 0, 64);
	CHECK_EQ(IN0->tsiz, OTG_TSIZ_PKTCNT(1) | OTG_TSIZ_XFRSIZ(18));
	CHECK(IN0->ctl & EPENA);
	CHECK_EQ(n, 20); /* 18 bytes in 5 words */
	CHECK_EQ(txbuf[0], 18);
	CHECK_EQ(txbuf[1], 1);
	CHECK_EQ(txbuf[8] | txbuf[9] << 8, OGM_USB_VID);
	CHECK_EQ(txbuf[10] | txbuf[11] << 8, OGM_USB_PID);
	in_complete(0); /* short packet: nothing more to send */
	CHECK_EQ(model_tx_take(0, txbuf, sizeof(txbuf)), 0);
	CHECK_EQ(IN0->ctl & EPENA, 0);

	setup(0x00, 5, 9, 0, 0); /* SET_ADDRESS 9: DAD at once, ZLP status */
	CHECK_EQ((OTG_DEV->dcfg >> 4) & 0x7f, 9);
	CHECK_EQ(IN0->tsiz, OTG_TSIZ_PKTCNT(1) | OTG_TSIZ_XFRSIZ(0));
	CHECK(IN0->ctl & EPENA);
	in_complete(0);

	n = setup(0x80, 6, 0x0200, 0, 255); /* whole configuration */
	CHECK_EQ(IN0->tsiz, OTG_TSIZ_PKTCNT(1) | OTG_TSIZ_XFRSIZ(32));
	CHECK_EQ(n, 32);
	CHECK_EQ(txbuf[2], 32);
	CHECK_EQ(txbuf[9 + 5], 0xff); /* interface class */
	in_complete(0);

	n = setup(0x80, 6, 0x0303, 0x0409, 255); /* serial from the UID */
	CHECK_EQ(IN0->tsiz, OTG_TSIZ_PKTCNT(1) | OTG_TSIZ_XFRSIZ(50));
	CHECK_EQ(txbuf[0], 50);
	CHECK(memcmp(txbuf + 2, "D\0E\0A\0D\0B\0E\0E\0F\0000\0001\0", 20) == 0);
	in_complete(0);

	CHECK_EQ(usb_write_room(), 0); /* not configured yet */
	setup(0x00, 9, 1, 0, 0);       /* SET_CONFIGURATION 1 */
	CHECK_EQ(IN0->tsiz, OTG_TSIZ_PKTCNT(1) | OTG_TSIZ_XFRSIZ(0));
	uint32_t bulk =
	        OTG_EPCTL_USBAEP | OTG_EPCTL_EPTYP_BULK | OTG_EPCTL_MPSIZ(64);
	CHECK_EQ(IN1->ctl & (bulk | OTG_EPCTL_TXFNUM(0xf)),
	         bulk | OTG_EPCTL_TXFNUM(1));
	CHECK_EQ(OUT1->ctl & bulk, bulk);
	CHECK(OUT1->ctl & EPENA); /* armed: rx ring is empty */
	CHECK_EQ(OUT1->tsiz, OTG_TSIZ_PKTCNT(1) | OTG_TSIZ_XFRSIZ(64));
	CHECK_EQ(OTG_DEV->daintmsk, 3u | 3u << 16);
	CHECK_EQ(usb_write_room(), 512);
	in_complete(0);

	/* A vendor request stalls both EP0 directions. */
	setup(0xc0, 1, 0, 0, 8);
	CHECK(stalled());
	CHECK_EQ(model_tx_take(0, txbuf, sizeof(txbuf)), 0);
}

static void configure(void)
{
	bring_up();
	setup(0x00, 5, 1, 0, 0);
	in_complete(0);
	setup(0x00, 9, 1, 0, 0);
	in_complete(0);
}

static void test_bulk_in(void)
{
	uint8_t msg[200];
	for (size_t i = 0; i < sizeof(msg); i++)
		msg[i] = (uint8_t)(i * 7 + 1);
	configure();

	/* 130 bytes: 64 + 64 + 2, no ZLP after the short packet. */
	CHECK_EQ(usb_write(msg, 130), 130);
	size_t got = 0;
	unsigned packets = 0;
	uint8_t out[512];
	for (int guard = 0; guard < 10 && (IN1->ctl & EPENA); guard++) {
		unsigned len = IN1->tsiz & 0x7ffff;
		CHECK_EQ(IN1->tsiz >> 19 & 0x3ff, 1);
		size_t n = model_tx_take(1, txbuf, sizeof(txbuf));
		CHECK_EQ(n, (len + 3) / 4 * 4);
		memcpy(out + got, txbuf, len);
		got += len;
		packets++;
		in_complete(1);
	}
	CHECK_EQ(packets, 3);
	CHECK_EQ(got, 130);
	CHECK(memcmp(out, msg, 130) == 0);

	/* Exactly 128: two full packets, then a zero-length one. */
	CHECK_EQ(usb_write(msg, 128), 128);
	unsigned lens[4] = {99, 99, 99, 99};
	packets = 0;
	for (int guard = 0; guard < 10 && (IN1->ctl & EPENA); guard++) {
		if (packets < 4)
			lens[packets] = IN1->tsiz & 0x7ffff;
		packets++;
		model_tx_take(1, txbuf, sizeof(txbuf));
		in_complete(1);
	}
	CHECK_EQ(packets, 3);
	CHECK_EQ(lens[0], 64);
	CHECK_EQ(lens[1], 64);
	CHECK_EQ(lens[2], 0);

	/* The ring takes at most 512 bytes while the host is not reading. */
	uint8_t big[600] = {0};
	CHECK_EQ(usb_write(big, sizeof(big)), 512);
	/* ...of which the first packet went on to the TX FIFO at once. */
	CHECK_EQ(usb_write_room(), 64);
	CHECK_EQ(IN1->tsiz & 0x7ffff, 64);
	/* A bus reset drops the queued stream and unconfigures. */
	isr(OTG_GINT_USBRST, 0);
	CHECK_EQ(usb_write_room(), 0);
	CHECK_EQ(usb_write(msg, 10), 0);
	setup(0x00, 9, 1, 0, 0);
	CHECK_EQ(usb_write_room(), 512);
}

static void test_bulk_out(void)
{
	uint8_t pkt[64], in[1024];
	size_t sent = 0;
	configure();

	/* 3 x 64 + 5 bytes leave 59 free in the 256-byte ring: less than a
	 * packet, so the endpoint is not armed again and the core NAKs the
	 * host until the main loop reads. */
	for (int p = 0; p < 4; p++) {
		unsigned n = p == 3 ? 5 : 64;
		CHECK(OUT1->ctl & EPENA);
		for (unsigned i = 0; i < n; i++)
			pkt[i] = (uint8_t)(sent + i);
		out_packet(1, pkt, n);
		sent += n;
	}
	CHECK_EQ(OUT1->ctl & EPENA, 0);

	uint8_t buf[300];
	CHECK_EQ(usb_read(buf, 4), 4); /* 63 free: still not armed */
	CHECK_EQ(OUT1->ctl & EPENA, 0);
	CHECK_EQ(usb_read(buf + 4, 96), 96); /* 159 free: armed */
	CHECK(OUT1->ctl & EPENA);
	size_t got = 100;
	memcpy(in, buf, 100);

	/* Short packets and the ring's wrap keep the byte order. */
	for (int p = 0; p < 3; p++) {
		unsigned n = p == 1 ? 5 : 64;
		for (unsigned i = 0; i < n; i++)
			pkt[i] = (uint8_t)(sent + i);
		out_packet(1, pkt, n);
		sent += n;
		size_t r = usb_read(buf, sizeof(buf));
		memcpy(in + got, buf, r);
		got += r;
	}
	size_t r = usb_read(buf, sizeof(buf));
	memcpy(in + got, buf, r);
	got += r;
	CHECK_EQ(got, sent);
	int order_ok = 1;
	for (size_t i = 0; i < got; i++)
		order_ok &= in[i] == (uint8_t)i;
	CHECK(order_ok);
	CHECK_EQ(usb_read(buf, sizeof(buf)), 0);
	CHECK(OUT1->ctl & EPENA);
}

static void test_halt(void)
{
	configure();
	setup(0x02, 3, 0, 0x81, 0); /* SET_FEATURE(ENDPOINT_HALT) IN */
	CHECK(IN1->ctl & OTG_EPCTL_STALL);
	CHECK_EQ(OUT1->ctl & OTG_EPCTL_STALL, 0);
	size_t n = setup(0x82, 0, 0, 0x81, 2); /* GET_STATUS: halted */
	CHECK_EQ(n, 4);
	CHECK_EQ(txbuf[0], 1);
	in_complete(0);
	IN1->ctl &= ~OTG_EPCTL_SD0PID;
	setup(0x02, 1, 0, 0x81, 0); /* CLEAR_FEATURE: toggle to DATA0 */
	CHECK_EQ(IN1->ctl & OTG_EPCTL_STALL, 0);
	CHECK(IN1->ctl & OTG_EPCTL_SD0PID);
	setup(0x02, 3, 0, 0x02, 0); /* no endpoint 2 */
	CHECK(stalled());
}

int main(void)
{
	test_init();
	test_enumeration();
	test_bulk_in();
	test_bulk_out();
	test_halt();
	return check_report();
}
