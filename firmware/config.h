/* config.h - the host-set configuration: axes and safety limits
 *
 * Kept in RAM only: after any reset the host must configure again (the
 * controller comes back unconfigured and unhomed, never guessing).
 */
#ifndef CONFIG_H
#define CONFIG_H

#include <stdint.h>

#include "ogm_msg.h" // struct ogm_msg_config_axis

void config_init(void);
/* Never NULL for axis < OGM_NAXES (an unconfigured axis has flags 0). */
const struct ogm_msg_config_axis *config_axis(uint8_t axis);
/* Validate and store. Returns OGM_OK, or OGM_ERR_AXIS / OGM_ERR_RANGE /
 * OGM_ERR_INVAL with *detail the offending value. *changed is 1 if the
 * stored configuration differs from before (the axis must be rehomed). */
int config_set_axis(const struct ogm_msg_config_axis *c, int32_t *detail,
                    int *changed);
const struct ogm_msg_config_safety *config_safety(void);
/* Validate and store; OGM_OK or OGM_ERR_RANGE with *detail. */
int config_set_safety(const struct ogm_msg_config_safety *s, int32_t *detail);
/* Axis position (steps) to angle (mdeg) and back, by steps_per_rev. */
float config_steps_to_deg(uint8_t axis, int32_t pos);
int32_t config_mdeg_to_steps(uint8_t axis, int32_t mdeg);

#endif /* CONFIG_H */
