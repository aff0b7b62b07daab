/* stm32f4.h - the STM32F401/F411 registers this port uses
 *
 * Written from RM0383 (STM32F411xC/E reference manual; the F401 of RM0368
 * has the same blocks at the same addresses) and the Cortex-M4 generic user
 * guide. Only what the port touches is named; each block is a struct
 * overlay whose layout is checked against the manual's offsets at compile
 * time, so a missing reserved word cannot shift a register silently.
 */
#ifndef STM32F4_H
#define STM32F4_H

#include <stddef.h>
#include <stdint.h>

/* Clear flags of an rc_w0 status register (TIMx_SR): writing 0 clears a
 * bit, writing 1 leaves it, so one store clears exactly `bits` without a
 * read-modify-write race against the hardware setting others. The model
 * (plain memory) gets the equivalent RMW. */
#ifdef STM32F4_MODEL
#define RC_W0_CLEAR(reg, bits) ((reg) &= ~(uint32_t)(bits))
#else
#define RC_W0_CLEAR(reg, bits) ((reg) = ~(uint32_t)(bits))
#endif

#ifdef STM32F4_MODEL
/* Native test build (tests/firmware/stm32f4/otg_model.c): every register
 * block lives in the model's memory, and the FIFO windows, whose reads and
 * writes have side effects, are functions. */
volatile void *model_reg(uintptr_t addr);
#define REG_AT(type, addr) ((volatile struct type *)model_reg(addr))
#define REG_WORD(addr) ((volatile uint32_t *)model_reg(addr))
#else
#define REG_AT(type, addr) ((volatile struct type *)(uintptr_t)(addr))
#define REG_WORD(addr) ((volatile uint32_t *)(uintptr_t)(addr))
#endif
#define CHECK_OFFSET(type, field, off)                                         \
	_Static_assert(offsetof(struct type, field) == (off),                  \
	               #type "." #field " offset")

/* ---- Cortex-M4 core peripherals ------------------------------------- */

struct scb_regs {
	uint32_t cpuid; /* 0x00 */
	uint32_t icsr;  /* 0x04 */
	uint32_t vtor;  /* 0x08 vector table offset */
	uint32_t aircr; /* 0x0c reset control, priority grouping */
	uint32_t scr;   /* 0x10 */
	uint32_t ccr;   /* 0x14 configuration and control */
	uint8_t shpr[12];
	uint32_t shcsr; /* 0x24 system handler control and state */
	uint32_t cfsr;  /* 0x28 configurable fault status */
	uint32_t hfsr;  /* 0x2c hard fault status */
	uint32_t dfsr;
	uint32_t mmfar; /* 0x34 */
	uint32_t bfar;  /* 0x38 */
	uint32_t afsr;
	uint32_t reserved0[18];
	uint32_t cpacr; /* 0x88 coprocessor access (FPU) */
};
CHECK_OFFSET(scb_regs, vtor, 0x08);
CHECK_OFFSET(scb_regs, shcsr, 0x24);
CHECK_OFFSET(scb_regs, cpacr, 0x88);
#define SCB REG_AT(scb_regs, 0xe000ed00)
#define SCB_AIRCR_VECTKEY (0x05fau << 16)
#define SCB_AIRCR_SYSRESETREQ (1u << 2)
#define SCB_CCR_DIV_0_TRP (1u << 4)
#define SCB_SHCSR_MEMFAULTENA (1u << 16)
#define SCB_SHCSR_BUSFAULTENA (1u << 17)
#define SCB_SHCSR_USGFAULTENA (1u << 18)
#define SCB_CPACR_CP10_CP11_FULL (0xfu << 20)

struct nvic_regs {
	uint32_t iser[8]; /* 0x000 set enable */
	uint32_t reserved0[24];
	uint32_t icer[8]; /* 0x080 clear enable */
	uint32_t reserved1[24];
	uint32_t ispr[8]; /* 0x100 set pending */
	uint32_t reserved2[24];
	uint32_t icpr[8]; /* 0x180 clear pending */
	uint32_t reserved3[24];
	uint32_t iabr[8];
	uint32_t reserved4[56];
	uint8_t ipr[240]; /* 0x300 priority, one byte per irq */
};
CHECK_OFFSET(nvic_regs, icer, 0x080);
CHECK_OFFSET(nvic_regs, icpr, 0x180);
CHECK_OFFSET(nvic_regs, ipr, 0x300);
#define NVIC REG_AT(nvic_regs, 0xe000e100)
#define NVIC_PRIO_BITS 4 /* STM32F4 implements the top 4 priority bits */

/* DBGMCU: device id and "freeze while the core is halted" for debugging. */
struct dbgmcu_regs {
	uint32_t idcode;  /* 0x00 DEV_ID in bits 11:0 */
	uint32_t cr;      /* 0x04 */
	uint32_t apb1_fz; /* 0x08 */
	uint32_t apb2_fz; /* 0x0c */
};
#define DBGMCU REG_AT(dbgmcu_regs, 0xe0042000)
#define DBGMCU_DEV_ID_F401BC 0x423u
#define DBGMCU_DEV_ID_F401DE 0x433u
#define DBGMCU_DEV_ID_F411 0x431u
#define DBGMCU_APB1_FZ_TIM5 (1u << 3)
#define DBGMCU_APB1_FZ_IWDG (1u << 12)

/* Factory-programmed 96-bit unique device id (RM0383 24.1). */
#define UID_BASE 0x1fff7a10u

/* ---- RCC: reset and clock control (RM0383 6.3) ---------------------- */

struct rcc_regs {
	uint32_t cr;      /* 0x00 clock control */
	uint32_t pllcfgr; /* 0x04 PLL configuration */
	uint32_t cfgr;    /* 0x08 clock configuration */
	uint32_t cir;     /* 0x0c clock interrupt */
	uint32_t ahb1rstr, ahb2rstr, reserved0[2];
	uint32_t apb1rstr, apb2rstr, reserved1[2];
	uint32_t ahb1enr; /* 0x30 */
	uint32_t ahb2enr; /* 0x34 */
	uint32_t reserved2[2];
	uint32_t apb1enr; /* 0x40 */
	uint32_t apb2enr; /* 0x44 */
	uint32_t reserved3[2];
	uint32_t ahb1lpenr, ahb2lpenr, reserved4[2];
	uint32_t apb1lpenr, apb2lpenr, reserved5[2];
	uint32_t bdcr; /* 0x70 */
	uint32_t csr;  /* 0x74 control/status: LSI, reset flags */
	uint32_t reserved6[2];
	uint32_t sscgr, plli2scfgr, reserved7;
	uint32_t dckcfgr; /* 0x8c */
};
CHECK_OFFSET(rcc_regs, ahb1enr, 0x30);
CHECK_OFFSET(rcc_regs, apb1enr, 0x40);
CHECK_OFFSET(rcc_regs, csr, 0x74);
CHECK_OFFSET(rcc_regs, dckcfgr, 0x8c);
#define RCC REG_AT(rcc_regs, 0x40023800)

#define RCC_CR_HSION (1u << 0)
#define RCC_CR_HSIRDY (1u << 1)
#define RCC_CR_HSEON (1u << 16)
#define RCC_CR_HSERDY (1u << 17)
#define RCC_CR_HSEBYP (1u << 18)
#define RCC_CR_CSSON (1u << 19)
#define RCC_CR_PLLON (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)

#define RCC_PLLCFGR_M(m) ((uint32_t)(m) << 0)            /* 2..63 */
#define RCC_PLLCFGR_N(n) ((uint32_t)(n) << 6)            /* 50..432 */
#define RCC_PLLCFGR_P(p) ((uint32_t)((p) / 2 - 1) << 16) /* 2,4,6,8 */
#define RCC_PLLCFGR_SRC_HSE (1u << 22)
#define RCC_PLLCFGR_Q(q) ((uint32_t)(q) << 24) /* 2..15 */
#define RCC_PLLCFGR_FIELDS 0x0f437fffu         /* M, N, P, SRC, Q */

#define RCC_CFGR_SW_MASK (3u << 0)
#define RCC_CFGR_SW_PLL (2u << 0)
#define RCC_CFGR_SWS_MASK (3u << 2)
#define RCC_CFGR_SWS_PLL (2u << 2)
#define RCC_CFGR_HPRE_DIV1 (0u << 4)
#define RCC_CFGR_PPRE1_DIV2 (4u << 10)
#define RCC_CFGR_PPRE2_DIV1 (0u << 13)

#define RCC_AHB1ENR_GPIOAEN (1u << 0)
#define RCC_AHB1ENR_GPIOBEN (1u << 1)
#define RCC_AHB1ENR_GPIOCEN (1u << 2)
#define RCC_AHB2ENR_OTGFSEN (1u << 7)
#define RCC_AHB2RSTR_OTGFSRST (1u << 7)
#define RCC_APB1ENR_TIM5EN (1u << 3)
#define RCC_APB1ENR_PWREN (1u << 28)
#define RCC_APB1RSTR_TIM5RST (1u << 3)

#define RCC_CSR_LSION (1u << 0)
#define RCC_CSR_LSIRDY (1u << 1)
#define RCC_CSR_RMVF (1u << 24) /* write 1: clear the reset flags below */
#define RCC_CSR_BORRSTF (1u << 25)
#define RCC_CSR_PINRSTF (1u << 26)
#define RCC_CSR_PORRSTF (1u << 27)
#define RCC_CSR_SFTRSTF (1u << 28)
#define RCC_CSR_IWDGRSTF (1u << 29)
#define RCC_CSR_WWDGRSTF (1u << 30)
#define RCC_CSR_LPWRRSTF (1u << 31)

/* ---- FLASH interface and PWR ---------------------------------------- */

struct flash_regs {
	uint32_t acr; /* 0x00 access control: wait states, caches */
	uint32_t keyr, optkeyr, sr, cr, optcr;
};
#define FLASH REG_AT(flash_regs, 0x40023c00)
#define FLASH_ACR_LATENCY(ws) ((uint32_t)(ws) << 0)
#define FLASH_ACR_LATENCY_MASK (0xfu << 0)
#define FLASH_ACR_PRFTEN (1u << 8)
#define FLASH_ACR_ICEN (1u << 9)
#define FLASH_ACR_DCEN (1u << 10)

struct pwr_regs {
	uint32_t cr;  /* 0x00 VOS: regulator voltage scaling */
	uint32_t csr; /* 0x04 VOSRDY */
};
#define PWR REG_AT(pwr_regs, 0x40007000)
#define PWR_CR_VOS_MASK (3u << 14)
#define PWR_CR_VOS_SCALE1 (3u << 14) /* F411: needed above 84 MHz */
#define PWR_CSR_VOSRDY (1u << 14)

/* ---- GPIO (RM0383 8.4) ---------------------------------------------- */

struct gpio_regs {
	uint32_t moder;   /* 0x00 2 bits/pin: 0 in, 1 out, 2 AF, 3 analog */
	uint32_t otyper;  /* 0x04 1 bit/pin: 0 push-pull, 1 open drain */
	uint32_t ospeedr; /* 0x08 2 bits/pin */
	uint32_t pupdr;   /* 0x0c 2 bits/pin: 0 none, 1 pull-up, 2 down */
	uint32_t idr;     /* 0x10 input data */
	uint32_t odr;     /* 0x14 output data */
	uint32_t bsrr;    /* 0x18 bit set (15:0) / reset (31:16), atomic */
	uint32_t lckr;    /* 0x1c */
	uint32_t afr[2];  /* 0x20 4 bits/pin alternate function */
};
CHECK_OFFSET(gpio_regs, bsrr, 0x18);
CHECK_OFFSET(gpio_regs, afr, 0x20);
#define GPIO_BASE 0x40020000u
#define GPIO_STRIDE 0x400u /* A, B, C, D, E at this stride; H at 7 */
#define GPIO_PORT(n) REG_AT(gpio_regs, GPIO_BASE + (n)*GPIO_STRIDE)
#define GPIO_MODE_IN 0u
#define GPIO_MODE_OUT 1u
#define GPIO_MODE_AF 2u
#define GPIO_SPEED_LOW 0u
#define GPIO_SPEED_HIGH 2u
#define GPIO_SPEED_VERY_HIGH 3u
#define GPIO_PULL_NONE 0u
#define GPIO_PULL_UP 1u
#define GPIO_PULL_DOWN 2u
#define GPIO_AF_OTG_FS 10u

/* ---- TIM2..TIM5 general purpose timers (RM0383 13.4) ---------------- */

struct tim_regs {
	uint32_t cr1;   /* 0x00 CEN, URS */
	uint32_t cr2;   /* 0x04 */
	uint32_t smcr;  /* 0x08 */
	uint32_t dier;  /* 0x0c interrupt enables */
	uint32_t sr;    /* 0x10 status, rc_w0 */
	uint32_t egr;   /* 0x14 event generation */
	uint32_t ccmr1; /* 0x18 */
	uint32_t ccmr2; /* 0x1c */
	uint32_t ccer;  /* 0x20 */
	uint32_t cnt;   /* 0x24 counter (32 bits on TIM2/TIM5) */
	uint32_t psc;   /* 0x28 prescaler */
	uint32_t arr;   /* 0x2c auto-reload */
	uint32_t reserved0;
	uint32_t ccr[4]; /* 0x34 capture/compare 1..4 */
	uint32_t reserved1;
	uint32_t dcr, dmar, or_;
};
CHECK_OFFSET(tim_regs, cnt, 0x24);
CHECK_OFFSET(tim_regs, ccr, 0x34);
CHECK_OFFSET(tim_regs, or_, 0x50);
#define TIM5_BASE 0x40000c00u
#define TIM5 REG_AT(tim_regs, TIM5_BASE)
#define TIM_CR1_CEN (1u << 0)
#define TIM_CR1_URS (1u << 2) /* only overflow sets UIF, not EGR.UG */
#define TIM_DIER_UIE (1u << 0)
#define TIM_DIER_CC1IE (1u << 1)
#define TIM_DIER_CC2IE (1u << 2)
#define TIM_SR_UIF (1u << 0)
#define TIM_SR_CC1IF (1u << 1)
#define TIM_SR_CC2IF (1u << 2)
#define TIM_EGR_UG (1u << 0)
#define TIM_EGR_CC1G (1u << 1) /* software compare 1 event: sets CC1IF */

/* ---- IWDG independent watchdog (RM0383 17.4) ------------------------- */

struct iwdg_regs {
	uint32_t kr;  /* 0x00 key */
	uint32_t pr;  /* 0x04 prescaler: 4 << pr */
	uint32_t rlr; /* 0x08 reload, 12 bits */
	uint32_t sr;  /* 0x0c PVU, RVU: update in progress */
};
#define IWDG REG_AT(iwdg_regs, 0x40003000)
#define IWDG_KEY_RELOAD 0xaaaau
#define IWDG_KEY_UNLOCK 0x5555u
#define IWDG_KEY_START 0xccccu
#define IWDG_SR_PVU (1u << 0)
#define IWDG_SR_RVU (1u << 1)

/* ---- USB OTG_FS (RM0383 22.16) -------------------------------------- */

struct otg_global_regs {
	uint32_t gotgctl;  /* 0x000 */
	uint32_t gotgint;  /* 0x004 */
	uint32_t gahbcfg;  /* 0x008 AHB config: global interrupt mask */
	uint32_t gusbcfg;  /* 0x00c USB config: force device, turnaround */
	uint32_t grstctl;  /* 0x010 resets, FIFO flushes */
	uint32_t gintsts;  /* 0x014 core interrupts */
	uint32_t gintmsk;  /* 0x018 */
	uint32_t grxstsr;  /* 0x01c receive status read */
	uint32_t grxstsp;  /* 0x020 receive status read and pop */
	uint32_t grxfsiz;  /* 0x024 RX FIFO depth (words) */
	uint32_t dieptxf0; /* 0x028 EP0 TX FIFO: depth << 16 | start */
	uint32_t reserved0[3];
	uint32_t gccfg; /* 0x038 PHY power, VBUS sensing */
	uint32_t cid;   /* 0x03c */
	uint32_t reserved1[48];
	uint32_t hptxfsiz;   /* 0x100 host mode only */
	uint32_t dieptxf[3]; /* 0x104 EP1..3 TX FIFOs */
};
CHECK_OFFSET(otg_global_regs, grstctl, 0x010);
CHECK_OFFSET(otg_global_regs, dieptxf0, 0x028);
CHECK_OFFSET(otg_global_regs, gccfg, 0x038);
CHECK_OFFSET(otg_global_regs, dieptxf, 0x104);

struct otg_device_regs {
	uint32_t dcfg; /* 0x800 speed, address */
	uint32_t dctl; /* 0x804 soft disconnect, global NAKs */
	uint32_t dsts; /* 0x808 */
	uint32_t reserved0;
	uint32_t diepmsk;  /* 0x810 */
	uint32_t doepmsk;  /* 0x814 */
	uint32_t daint;    /* 0x818 per-endpoint interrupt summary */
	uint32_t daintmsk; /* 0x81c */
	uint32_t reserved1[2];
	uint32_t dvbusdis, dvbuspulse, reserved2;
	uint32_t diepempmsk; /* 0x834 */
};
CHECK_OFFSET(otg_device_regs, daintmsk, 0x01c);
CHECK_OFFSET(otg_device_regs, diepempmsk, 0x034);

struct otg_in_ep_regs { /* 0x900 + 0x20 * n */
	uint32_t ctl;   /* DIEPCTLn */
	uint32_t reserved0;
	uint32_t intr; /* DIEPINTn, rc_w1 */
	uint32_t reserved1;
	uint32_t tsiz; /* DIEPTSIZn */
	uint32_t reserved2;
	uint32_t txfsts; /* DTXFSTSn: free words in the TX FIFO */
	uint32_t reserved3;
};
_Static_assert(sizeof(struct otg_in_ep_regs) == 0x20, "in ep stride");

struct otg_out_ep_regs { /* 0xb00 + 0x20 * n */
	uint32_t ctl;    /* DOEPCTLn */
	uint32_t reserved0;
	uint32_t intr; /* DOEPINTn, rc_w1 */
	uint32_t reserved1;
	uint32_t tsiz; /* DOEPTSIZn */
	uint32_t reserved2[3];
};
_Static_assert(sizeof(struct otg_out_ep_regs) == 0x20, "out ep stride");

#define OTG_FS_BASE 0x50000000u
#define OTG REG_AT(otg_global_regs, OTG_FS_BASE)
#define OTG_DEV REG_AT(otg_device_regs, OTG_FS_BASE + 0x800)
#define OTG_IN_EP(n) REG_AT(otg_in_ep_regs, OTG_FS_BASE + 0x900 + 0x20 * (n))
#define OTG_OUT_EP(n) REG_AT(otg_out_ep_regs, OTG_FS_BASE + 0xb00 + 0x20 * (n))
#define OTG_PCGCCTL (*REG_WORD(OTG_FS_BASE + 0xe00))
/* The FIFO windows: a word write to endpoint n's window pushes onto its
 * TX FIFO; a word read from any window pops the shared RX FIFO; reading
 * GRXSTSP pops the RX status queue. Word access only. */
#ifdef STM32F4_MODEL
#define ARM_DSB_ISB() __asm volatile("" ::: "memory")
void otg_fifo_push(unsigned ep, uint32_t w);
uint32_t otg_fifo_pop(void);
uint32_t otg_rxsts_pop(void);
#else
/* Complete memory accesses and refetch: after an NVIC mask change. */
#define ARM_DSB_ISB() __asm volatile("dsb\n\tisb" ::: "memory")
static inline void otg_fifo_push(unsigned ep, uint32_t w)
{
	*REG_WORD(OTG_FS_BASE + 0x1000 * (ep + 1)) = w;
}

static inline uint32_t otg_fifo_pop(void)
{
	return *REG_WORD(OTG_FS_BASE + 0x1000);
}

static inline uint32_t otg_rxsts_pop(void)
{
	return REG_AT(otg_global_regs, OTG_FS_BASE)->grxstsp;
}
#endif
#define OTG_FIFO_WORDS 320 /* 1.25 KiB shared FIFO RAM on F401/F411 */
#define OTG_NUM_EPS 4      /* EP0..EP3 in each direction */

#define OTG_GAHBCFG_GINTMSK (1u << 0)
#define OTG_GUSBCFG_PHYSEL (1u << 6)
#define OTG_GUSBCFG_TRDT(n) ((uint32_t)(n) << 10)
#define OTG_GUSBCFG_TRDT_MASK (0xfu << 10)
#define OTG_GUSBCFG_FDMOD (1u << 30)
#define OTG_GRSTCTL_CSRST (1u << 0)
#define OTG_GRSTCTL_RXFFLSH (1u << 4)
#define OTG_GRSTCTL_TXFFLSH (1u << 5)
#define OTG_GRSTCTL_TXFNUM(n) ((uint32_t)(n) << 6) /* 0x10: all FIFOs */
#define OTG_GRSTCTL_AHBIDL (1u << 31)
#define OTG_GCCFG_PWRDWN (1u << 16) /* 1: transceiver powered */
#define OTG_GCCFG_VBUSASEN (1u << 18)
#define OTG_GCCFG_VBUSBSEN (1u << 19)
#define OTG_GCCFG_NOVBUSSENS (1u << 21)

/* GINTSTS / GINTMSK */
#define OTG_GINT_MMIS (1u << 1)
#define OTG_GINT_OTGINT (1u << 2)
#define OTG_GINT_SOF (1u << 3)
#define OTG_GINT_RXFLVL (1u << 4)
#define OTG_GINT_GONAKEFF (1u << 7)
#define OTG_GINT_USBSUSP (1u << 11)
#define OTG_GINT_USBRST (1u << 12)
#define OTG_GINT_ENUMDNE (1u << 13)
#define OTG_GINT_IEPINT (1u << 18)
#define OTG_GINT_OEPINT (1u << 19)
#define OTG_GINT_SRQINT (1u << 30)
#define OTG_GINT_WKUPINT (1u << 31)

/* GRXSTSP fields */
#define OTG_GRXSTS_EPNUM(v) ((v)&0xfu)
#define OTG_GRXSTS_BCNT(v) (((v) >> 4) & 0x7ffu)
#define OTG_GRXSTS_PKTSTS(v) (((v) >> 17) & 0xfu)
#define OTG_PKTSTS_OUT_NAK 1u
#define OTG_PKTSTS_OUT_DATA 2u
#define OTG_PKTSTS_OUT_DONE 3u
#define OTG_PKTSTS_SETUP_DONE 4u
#define OTG_PKTSTS_SETUP_DATA 6u

#define OTG_DCFG_DSPD_FS (3u << 0) /* full speed, internal PHY */
#define OTG_DCFG_DAD(a) ((uint32_t)(a) << 4)
#define OTG_DCFG_DAD_MASK (0x7fu << 4)
#define OTG_DCTL_SDIS (1u << 1) /* soft disconnect: D+ pull-up off */
#define OTG_DCTL_CGINAK (1u << 8)
#define OTG_DCTL_SGONAK (1u << 9)
#define OTG_DCTL_CGONAK (1u << 10)

/* DIEPCTLn / DOEPCTLn */
#define OTG_EPCTL_MPSIZ(n) ((uint32_t)(n) << 0) /* EP0: 0 means 64 bytes */
#define OTG_EPCTL_USBAEP (1u << 15)
#define OTG_EPCTL_NAKSTS (1u << 17)
#define OTG_EPCTL_EPTYP_BULK (2u << 18)
#define OTG_EPCTL_STALL (1u << 21)
#define OTG_EPCTL_TXFNUM(n) ((uint32_t)(n) << 22)
#define OTG_EPCTL_CNAK (1u << 26)
#define OTG_EPCTL_SNAK (1u << 27)
#define OTG_EPCTL_SD0PID (1u << 28)
#define OTG_EPCTL_EPDIS (1u << 30)
#define OTG_EPCTL_EPENA (1u << 31)

/* DIEPINTn / DOEPINTn and the DIEPMSK / DOEPMSK masks */
#define OTG_EPINT_XFRC (1u << 0)
#define OTG_EPINT_EPDISD (1u << 1)
#define OTG_DIEPINT_TOC (1u << 3)
#define OTG_DIEPINT_INEPNE (1u << 6) /* IN endpoint NAK effective */
#define OTG_DOEPINT_STUP (1u << 3)
#define OTG_DOEPINT_OTEPDIS (1u << 4)
#define OTG_DOEPINT_B2BSTUP (1u << 6)

/* DIEPTSIZn / DOEPTSIZn */
#define OTG_TSIZ_XFRSIZ(n) ((uint32_t)(n) << 0)
#define OTG_TSIZ_PKTCNT(n) ((uint32_t)(n) << 19)
#define OTG_DOEPTSIZ0_STUPCNT(n) ((uint32_t)(n) << 29)

/* ---- Interrupt numbers (RM0383 table 37) ---------------------------- */

#define IRQ_TIM5 50
#define IRQ_OTG_FS 67
#define IRQ_COUNT 86 /* F411: last is SPI5 = 85; F401 ends at 84 */

#endif /* STM32F4_H */
