/* usb.c - USB OTG FS device: enumeration and the two bulk endpoints
 *
 * Written from RM0383 chapter 22 (OTG_FS, "device programming model") and
 * USB 2.0 chapter 9. Slave mode (the FS core has no DMA): the interrupt
 * handler pops the shared RX FIFO and pushes the per-endpoint TX FIFOs.
 *
 *   EP0       control: the standard requests of chapter 9, decided by
 *             usb_std.c (hardware-free, tested natively); every
 *             class/vendor request and every unknown one stalls
 *   EP1 OUT   bulk, host -> controller: packets land in rx[]; the
 *             endpoint is armed for one packet only while rx[] has room
 *             for it, so a slow main loop NAKs the host instead of
 *             losing bytes
 *   EP1 IN    bulk, controller -> host: usb_write() queues into tx[],
 *             one 64-byte packet in flight; a full packet followed by
 *             an empty queue gets a zero-length packet (ogm_usb.h)
 *
 * The main loop (usb_read/usb_write) and the interrupt share rx[]/tx[]
 * as single-producer/single-consumer rings; whatever touches the
 * endpoint registers from the main loop masks the OTG interrupt (only
 * that one: the step timer is never delayed by USB).
 *
 * FIFO RAM (320 words): RX 128, EP0 TX 32, EP1 TX 64 words.
 *
 * tests/firmware/stm32f4/test_usb.c runs this file natively against a
 * register model (STM32F4_MODEL), which is why the FIFO windows are
 * reached through otg_fifo_push/pop and every wait is bounded.
 */
#include <stddef.h>
#include <stdint.h>

#include "internal.h" // usb_*, tim5_delay_us, nvic_enable
#include "ogm_usb.h"
#include "stm32f4.h"
#include "usb_desc.h" // usb_desc_set_serial
#include "usb_std.h"  // usb_std_request

#define RX_FIFO_WORDS 128
#define TX0_FIFO_WORDS 32
#define TX1_FIFO_WORDS 64
_Static_assert(RX_FIFO_WORDS + TX0_FIFO_WORDS + TX1_FIFO_WORDS <=
                       OTG_FIFO_WORDS,
               "OTG FIFO RAM");
_Static_assert(OGM_USB_PACKET / 4 <= TX1_FIFO_WORDS, "EP1 TX FIFO");

#define BULK_EP (OGM_USB_EP_OUT & 0x0f)
_Static_assert((OGM_USB_EP_IN & 0x0f) == BULK_EP && BULK_EP < OTG_NUM_EPS,
               "bulk endpoints share one number");

#define RX_SIZE 256u /* power of two, >= 2 packets */
#define TX_SIZE 512u
_Static_assert((RX_SIZE & (RX_SIZE - 1)) == 0 && RX_SIZE >= 2 * 64, "rx");
_Static_assert((TX_SIZE & (TX_SIZE - 1)) == 0, "tx size");

static struct {
	uint32_t setup_raw[2];        /* last SETUP packet as popped */
	uint8_t ep0_buf[USB_STD_BUF]; /* replies built on the fly */
	struct usb_std_state std;     /* configuration, endpoint halts */
	const uint8_t *ep0_data;      /* IN data stage still to send */
	uint16_t ep0_left;            /* bytes of it */
	uint8_t ep0_zlp;              /* end the IN data stage with a ZLP */
	uint8_t configured;           /* bulk endpoints enabled */
	uint8_t out_armed;            /* EP1 OUT enabled for one packet */
	uint8_t in_busy;              /* EP1 IN packet in flight */
	uint8_t in_zlp;               /* last EP1 IN packet was full size */
	uint8_t rx[RX_SIZE];
	uint8_t tx[TX_SIZE];
	volatile uint16_t rx_head, rx_tail; /* ISR writes head, main tail */
	volatile uint16_t tx_head, tx_tail; /* main writes head, ISR tail */
} usb;

#define barrier() __asm volatile("" ::: "memory")

/* Bounded register waits: resets, flushes and endpoint disables finish
 * within microseconds; 10000 polls (about 1 ms) only guard against a core
 * that never answers (a bus reset mid-sequence), so no wait can hang the
 * interrupt handler. Returns 0 when (*reg & mask) == want. */
#define WAIT_POLLS 10000u

static int wait_reg(volatile uint32_t *reg, uint32_t mask, uint32_t want)
{
	for (unsigned i = 0; i < WAIT_POLLS; i++)
		if ((*reg & mask) == want)
			return 0;
	return -1;
}

static uint16_t rx_used(void)
{
	return (uint16_t)(usb.rx_head - usb.rx_tail);
}

static uint16_t tx_used(void)
{
	return (uint16_t)(usb.tx_head - usb.tx_tail);
}

static void otg_irq_mask(void)
{
	NVIC->icer[IRQ_OTG_FS >> 5] = 1u << (IRQ_OTG_FS & 31);
	ARM_DSB_ISB();
}

static void otg_irq_unmask(void)
{
	NVIC->iser[IRQ_OTG_FS >> 5] = 1u << (IRQ_OTG_FS & 31);
}

/* ---- FIFO access ------------------------------------------------------ */

static void fifo_write(unsigned ep, const uint8_t *p, unsigned n)
{
	for (unsigned i = 0; i < n; i += 4) {
		uint32_t w = 0;
		for (unsigned b = 0; b < 4 && i + b < n; b++)
			w |= (uint32_t)p[i + b] << (8 * b);
		otg_fifo_push(ep, w);
	}
}

/* Pushes n bytes of tx[] from tx_tail on, across the ring's end. */
static void fifo_write_tx(unsigned n)
{
	uint16_t t = usb.tx_tail;
	for (unsigned i = 0; i < n; i += 4) {
		uint32_t w = 0;
		for (unsigned b = 0; b < 4 && i + b < n; b++)
			w |= (uint32_t)usb.tx[(t + i + b) & (TX_SIZE - 1)]
			     << (8 * b);
		otg_fifo_push(BULK_EP, w);
	}
	barrier();
	usb.tx_tail = (uint16_t)(t + n);
}

/* Pops n bytes; keeps them in rx[] when to_rx, else drops them. */
static void fifo_read(unsigned n, int to_rx)
{
	uint16_t h = usb.rx_head;
	for (unsigned i = 0; i < n; i += 4) {
		uint32_t w = otg_fifo_pop();
		for (unsigned b = 0; b < 4 && i + b < n; b++)
			if (to_rx)
				usb.rx[(h + i + b) & (RX_SIZE - 1)] =
				        (uint8_t)(w >> (8 * b));
	}
	if (to_rx) {
		barrier();
		usb.rx_head = (uint16_t)(h + n);
	}
}

/* ---- bulk endpoints ----------------------------------------------------- */

/* Enables EP1 OUT for one packet if rx[] can take a whole one. ISR or
 * OTG interrupt masked. */
static void out_arm(void)
{
	if (!usb.configured || usb.out_armed ||
	    RX_SIZE - rx_used() < OGM_USB_PACKET)
		return;
	OTG_OUT_EP(BULK_EP)->tsiz =
	        OTG_TSIZ_PKTCNT(1) | OTG_TSIZ_XFRSIZ(OGM_USB_PACKET);
	OTG_OUT_EP(BULK_EP)->ctl |= OTG_EPCTL_EPENA | OTG_EPCTL_CNAK;
	usb.out_armed = 1;
}

/* Starts the next EP1 IN packet if none is in flight. ISR or OTG
 * interrupt masked. */
static void in_kick(void)
{
	if (!usb.configured || usb.in_busy)
		return;
	unsigned n = tx_used();
	if (n == 0 && !usb.in_zlp)
		return;
	if (n > OGM_USB_PACKET)
		n = OGM_USB_PACKET;
	OTG_IN_EP(BULK_EP)->tsiz = OTG_TSIZ_PKTCNT(1) | OTG_TSIZ_XFRSIZ(n);
	OTG_IN_EP(BULK_EP)->ctl |= OTG_EPCTL_EPENA | OTG_EPCTL_CNAK;
	fifo_write_tx(n);
	usb.in_busy = 1;
	usb.in_zlp = n == OGM_USB_PACKET;
}

size_t usb_read(uint8_t *buf, size_t cap)
{
	uint16_t t = usb.rx_tail;
	size_t n = (uint16_t)(usb.rx_head - t);
	if (n > cap)
		n = cap;
	barrier();
	for (size_t i = 0; i < n; i++)
		buf[i] = usb.rx[(t + i) & (RX_SIZE - 1)];
	barrier();
	usb.rx_tail = (uint16_t)(t + n);
	if (n) {
		otg_irq_mask();
		out_arm(); /* room again: stop NAKing the host */
		otg_irq_unmask();
	}
	return n;
}

/* Nothing is taken before the host has configured the device: the core
 * then keeps its events queued (a boot-time fault event included) and
 * sends them once somebody listens, instead of into a ring that
 * SET_CONFIGURATION would flush. */
size_t usb_write_room(void)
{
	if (!usb.configured)
		return 0;
	return TX_SIZE - (uint16_t)(usb.tx_head - usb.tx_tail);
}

size_t usb_write(const uint8_t *buf, size_t len)
{
	uint16_t h = usb.tx_head;
	size_t room = usb_write_room();
	size_t n = len < room ? len : room;
	for (size_t i = 0; i < n; i++)
		usb.tx[(h + i) & (TX_SIZE - 1)] = buf[i];
	barrier();
	usb.tx_head = (uint16_t)(h + n);
	otg_irq_mask();
	in_kick();
	otg_irq_unmask();
	return n;
}

static void bulk_configure(void)
{
	OTG_IN_EP(BULK_EP)->ctl = OTG_EPCTL_USBAEP | OTG_EPCTL_EPTYP_BULK |
	                          OTG_EPCTL_TXFNUM(BULK_EP) |
	                          OTG_EPCTL_MPSIZ(OGM_USB_PACKET) |
	                          OTG_EPCTL_SD0PID | OTG_EPCTL_SNAK;
	OTG_OUT_EP(BULK_EP)->ctl = OTG_EPCTL_USBAEP | OTG_EPCTL_EPTYP_BULK |
	                           OTG_EPCTL_MPSIZ(OGM_USB_PACKET) |
	                           OTG_EPCTL_SD0PID | OTG_EPCTL_SNAK;
	OTG_DEV->daintmsk |= (1u << BULK_EP) | (1u << (16 + BULK_EP));
	usb.configured = 1;
	out_arm();
	in_kick();
}

static void rx_fifo_level(void);

/* RM0383 22.17.6 "Disabling an IN endpoint": NAK it, disable it, flush
 * its TX FIFO. */
static void in_ep_disable(unsigned ep)
{
	volatile struct otg_in_ep_regs *e = OTG_IN_EP(ep);
	if (e->ctl & OTG_EPCTL_EPENA) {
		e->ctl |= OTG_EPCTL_SNAK;
		wait_reg(&e->intr, OTG_DIEPINT_INEPNE, OTG_DIEPINT_INEPNE);
		e->ctl |= OTG_EPCTL_EPDIS | OTG_EPCTL_SNAK;
		wait_reg(&e->intr, OTG_EPINT_EPDISD, OTG_EPINT_EPDISD);
		e->intr = OTG_DIEPINT_INEPNE | OTG_EPINT_EPDISD;
	}
	e->ctl &= ~OTG_EPCTL_USBAEP;
	OTG->grstctl = OTG_GRSTCTL_TXFFLSH | OTG_GRSTCTL_TXFNUM(ep);
	wait_reg(&OTG->grstctl, OTG_GRSTCTL_TXFFLSH, 0);
}

/* RM0383 22.17.6 "Disabling an OUT endpoint": an OUT endpoint can only be
 * disabled under the global OUT NAK, whose "effective" status arrives
 * through the RX FIFO, so the FIFO is drained while waiting. */
static void out_ep_disable(unsigned ep)
{
	volatile struct otg_out_ep_regs *e = OTG_OUT_EP(ep);
	if (e->ctl & OTG_EPCTL_EPENA) {
		OTG_DEV->dctl |= OTG_DCTL_SGONAK;
		for (unsigned i = 0;
		     i < WAIT_POLLS && !(OTG->gintsts & OTG_GINT_GONAKEFF); i++)
			rx_fifo_level();
		e->ctl |= OTG_EPCTL_EPDIS | OTG_EPCTL_SNAK;
		wait_reg(&e->intr, OTG_EPINT_EPDISD, OTG_EPINT_EPDISD);
		e->intr = OTG_EPINT_EPDISD;
		OTG_DEV->dctl |= OTG_DCTL_CGONAK;
	}
	e->ctl &= ~OTG_EPCTL_USBAEP;
}

static void bulk_deconfigure(void)
{
	usb.configured = 0;
	usb.out_armed = 0;
	usb.in_busy = 0;
	usb.in_zlp = 0;
	OTG_DEV->daintmsk &= ~((1u << BULK_EP) | (1u << (16 + BULK_EP)));
	in_ep_disable(BULK_EP);
	out_ep_disable(BULK_EP);
	/* A half-sent stream is worthless to a new host session. */
	usb.tx_tail = usb.tx_head;
}

/* ---- EP0 control transfers --------------------------------------------- */

static void ep0_out_arm(void)
{
	OTG_OUT_EP(0)->tsiz = OTG_DOEPTSIZ0_STUPCNT(3) | OTG_TSIZ_PKTCNT(1) |
	                      OTG_TSIZ_XFRSIZ(OGM_USB_EP0_SIZE);
	OTG_OUT_EP(0)->ctl |= OTG_EPCTL_EPENA | OTG_EPCTL_CNAK;
}

static void ep0_stall(void)
{
	OTG_IN_EP(0)->ctl |= OTG_EPCTL_STALL;
	OTG_OUT_EP(0)->ctl |= OTG_EPCTL_STALL;
	usb.ep0_left = 0;
	usb.ep0_zlp = 0;
}

/* Sends the next packet of the IN data stage (or its final ZLP). */
static void ep0_in_next(void)
{
	unsigned n = usb.ep0_left;
	if (n > OGM_USB_EP0_SIZE)
		n = OGM_USB_EP0_SIZE;
	OTG_IN_EP(0)->tsiz = OTG_TSIZ_PKTCNT(1) | OTG_TSIZ_XFRSIZ(n);
	OTG_IN_EP(0)->ctl |= OTG_EPCTL_EPENA | OTG_EPCTL_CNAK;
	fifo_write(0, usb.ep0_data, n);
	usb.ep0_data += n;
	usb.ep0_left = (uint16_t)(usb.ep0_left - n);
	if (n < OGM_USB_EP0_SIZE)
		usb.ep0_zlp = 0; /* a short packet ends the stage */
}

/* Halting sets STALL; clearing a halt also resets the data toggle to
 * DATA0 (USB 2.0 9.4.5). */
static void set_halt(volatile uint32_t *ctl, uint8_t halt)
{
	if (halt)
		*ctl |= OTG_EPCTL_STALL;
	else
		*ctl = (*ctl & ~OTG_EPCTL_STALL) | OTG_EPCTL_SD0PID;
}

/* Carries out what usb_std_request() decided. */
static void handle_setup(void)
{
	struct usb_setup s;
	struct usb_std_result r;
	usb_std_parse(&s, (const uint8_t *)usb.setup_raw);
	usb_std_request(&usb.std, &s, usb.ep0_buf, &r);

	usb.ep0_left = 0;
	usb.ep0_zlp = 0;
	if (r.set_address) /* the OTG core still answers the status stage at
	                      address 0 (RM0383 22.17.6: set DAD at once) */
		OTG_DEV->dcfg = (OTG_DEV->dcfg & ~OTG_DCFG_DAD_MASK) |
		                OTG_DCFG_DAD(r.address);
	if (r.reconfigure) {
		bulk_deconfigure();
		if (usb.std.configured)
			bulk_configure();
	}
	if (r.halt_changed & USB_STD_HALT_OUT)
		set_halt(&OTG_OUT_EP(BULK_EP)->ctl, usb.std.halt_out);
	if (r.halt_changed & USB_STD_HALT_IN)
		set_halt(&OTG_IN_EP(BULK_EP)->ctl, usb.std.halt_in);

	switch (r.action) {
	case USB_STD_REPLY:
		usb.ep0_data = r.data;
		usb.ep0_left = r.len;
		usb.ep0_zlp = r.zlp;
		ep0_in_next();
		break;
	case USB_STD_ACK: /* status stage: a ZLP IN */
		OTG_IN_EP(0)->tsiz = OTG_TSIZ_PKTCNT(1) | OTG_TSIZ_XFRSIZ(0);
		OTG_IN_EP(0)->ctl |= OTG_EPCTL_EPENA | OTG_EPCTL_CNAK;
		break;
	default:
		ep0_stall();
		break;
	}
	ep0_out_arm(); /* for the status OUT stage and the next SETUP */
}

/* ---- interrupt handling ------------------------------------------------- */

static void fifo_flush_all(void)
{
	OTG->grstctl = OTG_GRSTCTL_TXFFLSH | OTG_GRSTCTL_TXFNUM(0x10);
	wait_reg(&OTG->grstctl, OTG_GRSTCTL_TXFFLSH, 0);
	OTG->grstctl = OTG_GRSTCTL_RXFFLSH;
	wait_reg(&OTG->grstctl, OTG_GRSTCTL_RXFFLSH, 0);
}

/* Bus reset: back to the default state at address 0 (RM0383 22.17.5,
 * "endpoint initialization on USB reset"). */
static void bus_reset(void)
{
	bulk_deconfigure();
	for (unsigned i = 0; i < OTG_NUM_EPS; i++) {
		OTG_OUT_EP(i)->ctl |= OTG_EPCTL_SNAK;
		OTG_IN_EP(i)->intr = 0xffu;
		OTG_OUT_EP(i)->intr = 0xffu;
	}
	OTG_DEV->dcfg &= ~OTG_DCFG_DAD_MASK;
	OTG_DEV->daintmsk = (1u << 0) | (1u << 16);
	OTG_DEV->doepmsk = OTG_EPINT_XFRC | OTG_DOEPINT_STUP;
	OTG_DEV->diepmsk = OTG_EPINT_XFRC;
	OTG->grxfsiz = RX_FIFO_WORDS;
	OTG->dieptxf0 = (uint32_t)TX0_FIFO_WORDS << 16 | RX_FIFO_WORDS;
	OTG->dieptxf[BULK_EP - 1] = (uint32_t)TX1_FIFO_WORDS << 16 |
	                            (RX_FIFO_WORDS + TX0_FIFO_WORDS);
	fifo_flush_all();
	usb_std_reset(&usb.std);
	usb.ep0_left = 0;
	usb.ep0_zlp = 0;
	ep0_out_arm();
}

static void rx_fifo_level(void)
{
	while (OTG->gintsts & OTG_GINT_RXFLVL) {
		uint32_t st = otg_rxsts_pop();
		unsigned ep = OTG_GRXSTS_EPNUM(st);
		unsigned n = OTG_GRXSTS_BCNT(st);
		switch (OTG_GRXSTS_PKTSTS(st)) {
		case OTG_PKTSTS_SETUP_DATA:
			if (n == 8) {
				usb.setup_raw[0] = otg_fifo_pop();
				usb.setup_raw[1] = otg_fifo_pop();
			} else {
				fifo_read(n, 0);
			}
			break;
		case OTG_PKTSTS_OUT_DATA:
			/* out_arm() guaranteed rx[] room for a full packet;
			 * EP0 OUT data (status ZLPs) carries nothing we keep. */
			fifo_read(n, ep == BULK_EP && n <= OGM_USB_PACKET);
			break;
		default: /* SETUP done, OUT done, global OUT NAK: no data */
			break;
		}
	}
}

static void out_ep_irq(uint32_t daint)
{
	if (daint & (1u << 16)) {
		uint32_t i = OTG_OUT_EP(0)->intr;
		OTG_OUT_EP(0)->intr = i;
		if (i & OTG_EPINT_XFRC)
			ep0_out_arm();
		if (i & OTG_DOEPINT_STUP)
			handle_setup();
	}
	if (daint & (1u << (16 + BULK_EP))) {
		uint32_t i = OTG_OUT_EP(BULK_EP)->intr;
		OTG_OUT_EP(BULK_EP)->intr = i;
		if (i & OTG_EPINT_XFRC) {
			usb.out_armed = 0;
			out_arm();
		}
	}
}

static void in_ep_irq(uint32_t daint)
{
	if (daint & (1u << 0)) {
		uint32_t i = OTG_IN_EP(0)->intr;
		OTG_IN_EP(0)->intr = i;
		if ((i & OTG_EPINT_XFRC) && (usb.ep0_left || usb.ep0_zlp))
			ep0_in_next();
	}
	if (daint & (1u << BULK_EP)) {
		uint32_t i = OTG_IN_EP(BULK_EP)->intr;
		OTG_IN_EP(BULK_EP)->intr = i;
		if (i & OTG_EPINT_XFRC) {
			usb.in_busy = 0;
			in_kick();
		}
	}
}

void usb_isr(void)
{
	uint32_t sts = OTG->gintsts & OTG->gintmsk;

	if (sts & OTG_GINT_USBRST) {
		OTG->gintsts = OTG_GINT_USBRST;
		bus_reset();
	}
	if (sts & OTG_GINT_ENUMDNE) {
		OTG->gintsts = OTG_GINT_ENUMDNE;
		/* Full speed is the only speed of this PHY; EP0 is 64 bytes
		 * (MPSIZ 0). */
		OTG_IN_EP(0)->ctl &= ~3u;
		OTG_DEV->dctl |= OTG_DCTL_CGINAK;
	}
	/* RX before the endpoint interrupts: a SETUP's STUP interrupt comes
	 * after its data has been popped. */
	if (sts & OTG_GINT_RXFLVL)
		rx_fifo_level();
	uint32_t daint = OTG_DEV->daint & OTG_DEV->daintmsk;
	if (sts & OTG_GINT_OEPINT)
		out_ep_irq(daint);
	if (sts & OTG_GINT_IEPINT)
		in_ep_irq(daint);
	if (sts & OTG_GINT_OTGINT)
		OTG->gotgint = OTG->gotgint; /* rc_w1: clear what is set */
	/* Suspend/resume need no action: the logic stays powered by the
	 * board, and the rig must not stop because a laptop sleeps. */
	OTG->gintsts = sts & (OTG_GINT_USBSUSP | OTG_GINT_WKUPINT |
	                      OTG_GINT_SRQINT | OTG_GINT_MMIS);
}

/* ---- initialisation ------------------------------------------------------ */

void usb_init(void)
{
	usb_desc_set_serial((const uint8_t *)REG_WORD(UID_BASE), 12);

	/* PA11 = DM, PA12 = DP: alternate function 10, very high speed. */
	RCC->ahb1enr |= RCC_AHB1ENR_GPIOAEN;
	(void)RCC->ahb1enr;
	volatile struct gpio_regs *ga = GPIO_PORT(0);
	for (unsigned pin = 11; pin <= 12; pin++) {
		unsigned sh = 2u * pin, ash = 4u * (pin - 8);
		ga->afr[1] = (ga->afr[1] & ~(0xfu << ash)) | GPIO_AF_OTG_FS
		                                                     << ash;
		ga->ospeedr |= GPIO_SPEED_VERY_HIGH << sh;
		ga->pupdr &= ~(3u << sh);
		ga->moder = (ga->moder & ~(3u << sh)) | GPIO_MODE_AF << sh;
	}

	RCC->ahb2enr |= RCC_AHB2ENR_OTGFSEN;
	(void)RCC->ahb2enr;
	RCC->ahb2rstr |= RCC_AHB2RSTR_OTGFSRST;
	RCC->ahb2rstr &= ~RCC_AHB2RSTR_OTGFSRST;

	/* Core soft reset once the AHB master is idle (RM0383 22.16.4). */
	wait_reg(&OTG->grstctl, OTG_GRSTCTL_AHBIDL, OTG_GRSTCTL_AHBIDL);
	OTG->grstctl |= OTG_GRSTCTL_CSRST;
	wait_reg(&OTG->grstctl, OTG_GRSTCTL_CSRST, 0);
	tim5_delay_us(3);

	/* Device only, full-speed PHY; turnaround 6 for AHB >= 32 MHz
	 * (RM0383 table 133). Forcing the mode takes 25 ms to settle. */
	OTG->gusbcfg =
	        OTG_GUSBCFG_FDMOD | OTG_GUSBCFG_PHYSEL | OTG_GUSBCFG_TRDT(6);
	tim5_delay_us(25000);

	OTG_DEV->dctl |= OTG_DCTL_SDIS; /* stay off the bus until ready */
	OTG_DEV->dcfg = OTG_DCFG_DSPD_FS;
	OTG_PCGCCTL = 0;
	/* The Black Pill does not wire VBUS to PA9: no sensing, the
	 * device is "connected" whenever it runs. */
	OTG->gccfg = OTG_GCCFG_PWRDWN | OTG_GCCFG_NOVBUSSENS;

	fifo_flush_all();
	OTG_DEV->diepmsk = 0;
	OTG_DEV->doepmsk = 0;
	OTG_DEV->daintmsk = 0;
	for (unsigned i = 0; i < OTG_NUM_EPS; i++) {
		OTG_IN_EP(i)->ctl = (i == 0) ? 0 : OTG_EPCTL_SNAK;
		OTG_IN_EP(i)->tsiz = 0;
		OTG_IN_EP(i)->intr = 0xffu;
		OTG_OUT_EP(i)->ctl = (i == 0) ? 0 : OTG_EPCTL_SNAK;
		OTG_OUT_EP(i)->tsiz = 0;
		OTG_OUT_EP(i)->intr = 0xffu;
	}

	OTG->gintsts = 0xffffffffu;
	OTG->gintmsk = OTG_GINT_USBRST | OTG_GINT_ENUMDNE | OTG_GINT_RXFLVL |
	               OTG_GINT_IEPINT | OTG_GINT_OEPINT | OTG_GINT_USBSUSP |
	               OTG_GINT_WKUPINT | OTG_GINT_OTGINT | OTG_GINT_SRQINT |
	               OTG_GINT_MMIS;
	OTG->gahbcfg = OTG_GAHBCFG_GINTMSK;
	nvic_enable(IRQ_OTG_FS, IRQ_PRIO_OTG_FS);

	OTG_DEV->dctl &= ~OTG_DCTL_SDIS; /* D+ pull-up on: the host sees us */
}
