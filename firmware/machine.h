/* machine.h - the controller state machine
 *
 *   boot -> homing required -> homing -> idle <-> moving
 *                  ^                        |
 *                  +---- clear_fault <-- fault / e-stop (latched; from any
 *                                        state, by shutdown_enter)
 *
 * boot lasts while fw_init() runs; after a watchdog reset it ends in fault.
 * homing required: some enabled axis is not homed (also after any change
 * of an axis's configuration). fault and e-stop latch: only clear_fault
 * (with the e-stop input released) leaves them, and it always leads to
 * homing required with every axis unhomed.
 */
#ifndef MACHINE_H
#define MACHINE_H

#include <stdint.h>

void machine_init(void);
uint8_t machine_state(void); /* enum ogm_state */
void machine_set_state(uint8_t state);
/* Bit per homed axis. */
uint8_t machine_homed(void);
void machine_set_homed(uint8_t mask);
/* Mask of enabled axes that are not homed. */
uint8_t machine_unhomed(void);
/* After homing or a configuration change: idle if every enabled axis is
 * homed (and at least one is enabled), else homing required. Only from
 * homing required, homing or idle. */
void machine_update_homed(void);
/* From shutdown_enter (any context): enter fault or e-stop. */
void machine_latch(uint8_t reason);
/* clear_fault: leave fault/e-stop for homing required. */
void machine_clear(void);
/* Why a move (or home/trigger...) is refused in the current state:
 * OGM_OK in idle; OGM_ERR_STATE (boot), OGM_ERR_NOT_HOMED, OGM_ERR_BUSY
 * (homing, moving), OGM_ERR_FAULT, OGM_ERR_ESTOP. */
int machine_move_allowed(void);

#endif /* MACHINE_H */
