/* shutter.h - the light shutter: output, sensed state, timeout
 *
 * After each command the sense input must follow within
 * shutter_timeout_ms, else the machine shuts down (OGM_FAULT_SHUTTER).
 * Shutdown closes the shutter.
 */
#ifndef SHUTTER_H
#define SHUTTER_H

void shutter_init(void);
void shutter_set(int open);
int shutter_commanded_open(void);
/* Sense input: 1 = sensed open. */
int shutter_sensed_open(void);

#endif /* SHUTTER_H */
