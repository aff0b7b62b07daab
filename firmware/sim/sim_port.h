/* sim_port.h - the simulator port: the firmware core on a PC, driven by a
 * harness (hil/ogm-sim, tests/firmware) in virtual time
 *
 * The sim port implements board/ headers: the clock is virtual and moves only
 * when the harness advances it, the timer is a stored compare value, pins
 * are a table with an edge log, the transport is two byte queues, and the
 * watchdog resets the core when the (simulated) main loop stops kicking it.
 *
 * Execution model: conceptually the core's main loop runs all the time.
 * The sim runs fw_poll() after everything that can change what it would
 * see: after each timer interrupt, after sim_pin_set(), after
 * sim_link_rx(), and after a reset. Between events nothing in the core
 * changes, so the harness may jump straight to sim_next_event_us(): hours
 * of rig time take as many host cycles as there are events.
 *
 * Time: sim_now_us() is the harness's (rig's) time and never goes back. The
 * controller's own clock (clock_now_us) restarts at 0 on every reset, as
 * on the MCU; sim_ctrl_time_us() converts. Edge timestamps are rig time.
 *
 * One simulated controller per process (the board HAL is global). Not
 * thread-safe: call from one thread.
 */
#ifndef SIM_PORT_H
#define SIM_PORT_H

#include <stddef.h>
#include <stdint.h>

#include "../board/pins.h" // enum board_pin (relative: the core dir stays private)

#define SIM_NO_EVENT UINT64_MAX

/* One change of an output pin. */
struct sim_edge {
	uint64_t t_us; /* rig time of the change */
	uint8_t pin;   /* enum board_pin */
	uint8_t level; /* new logical level */
};

/* Called synchronously for every output change, from inside the core
 * (timer interrupt or main loop). The hook may call sim_pin_set() (a plant
 * reflecting steps into switch states); the core sees the new input at
 * once and its main loop runs right after the current core call returns.
 * It must not call sim_advance_to, sim_link_rx or sim_reset. */
typedef void (*sim_pin_hook_fn)(void *ctx, enum board_pin pin, int level,
                                uint64_t t_us);

/* Power on at rig time 0: all inputs 0, empty queues, cleared edge log,
 * no hook, then fw_init(). Call once before anything else; calling it
 * again starts a fresh simulation. */
void sim_init(void);
/* Power loss and restore at the current rig time: outputs drop to 0
 * (logged as edges), the transport queues are emptied, the controller
 * clock restarts at 0, then fw_init(). Inputs keep their levels (they are
 * the plant's). The reset cause reported is "power on". */
void sim_reset(void);

/* Rig time now. */
uint64_t sim_now_us(void);
/* Controller clock (clock_now_us) at rig time t_us, for the current boot. */
uint64_t sim_ctrl_time_us(uint64_t t_us);
/* Rig time of the next thing that will happen inside the controller (its
 * armed timer, a watchdog expiry), or SIM_NO_EVENT. */
uint64_t sim_next_event_us(void);
/* Advance rig time to t_us (>= sim_now_us()), running every timer
 * interrupt (and the main loop after it) at its exact time on the way. */
void sim_advance_to(uint64_t t_us);
/* Advance to the next event if it is at or before limit_us, else to
 * limit_us. Returns 1 if an event ran, 0 if time just reached limit_us. */
int sim_step(uint64_t limit_us);

/* Set an input pin (switch, e-stop, shutter sense, strobe); output pins are
 * ignored. Runs the main loop if the level changed. */
void sim_pin_set(enum board_pin pin, int level);
/* Current logical level of any pin. */
int sim_pin_get(enum board_pin pin);
/* Install (or, with NULL, remove) the output hook. */
void sim_set_pin_hook(sim_pin_hook_fn fn, void *ctx);
/* Drain up to max logged output edges (oldest first); returns how many.
 * The log holds SIM_EDGE_LOG edges; older ones are dropped and counted
 * by sim_edges_lost(). Use the hook for unbounded streams of steps. */
#define SIM_EDGE_LOG 4096
size_t sim_edges_read(struct sim_edge *out, size_t max);
uint32_t sim_edges_lost(void);

/* Host -> controller bytes; the main loop runs and consumes them (it reads
 * in chunks, so any n is accepted). */
void sim_link_rx(const uint8_t *buf, size_t n);
/* Controller -> host bytes: copy out and remove up to cap bytes. */
size_t sim_link_tx(uint8_t *buf, size_t cap);
/* Controller -> host bytes waiting. */
size_t sim_link_tx_pending(void);

/* Fault injection. */
/* 1: the main loop hangs (fw_poll no longer runs, interrupts still do);
 * the watchdog then resets the controller WATCHDOG_TIMEOUT_MS after the
 * last kick, and the hang ends with the reset. 0: resume. */
void sim_hang(int hung);
/* Deliver the next timer interrupt late_us late (a blocked interrupt):
 * the core must detect the late timer and shut down. */
void sim_delay_next_timer(uint32_t late_us);

/* Counters since sim_init(). */
uint32_t sim_resets(void);          /* sim_reset() calls + watchdog resets */
uint32_t sim_watchdog_resets(void); /* resets caused by the watchdog */
uint64_t sim_timer_irqs(void);      /* timer interrupts run */

#endif /* SIM_PORT_H */
