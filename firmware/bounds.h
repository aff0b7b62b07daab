/* bounds.h - checks a move must pass before its first step
 *
 * Soft limits: each moving, non-continuous axis's target must lie in
 * [min_pos, max_pos]; the path is a straight line in joint space
 * (motion.h), so the end points decide.
 *
 * Collision rule: the angle between the light direction (theta_i, phi_i)
 * and the camera direction (theta_c, 0) must stay >= collision_mdeg at
 * every point of the path, not only at its ends: a move from one legal
 * pose to another can sweep the light arm through the camera. The check
 * marches along the path; at each point the angle can fall at most by
 * L * ds over the next ds (L = |d theta_c| + |d theta_i| +
 * |d phi_i| * min(1, |sin theta_i(0)| + |d theta_i|) of the whole move, in
 * degrees), so a step of (angle - limit) / L cannot skip over a
 * violation. Angles are float (the Cortex-M4F FPU), computed as
 * atan2(|c x l|, c . l), accurate near 0 deg (acos is not).
 * A move that starts inside the zone (right after homing, or after the
 * limit was raised) is allowed if it never comes closer than its start
 * less 1 mdeg: the only way out must not be refused.
 */
#ifndef BOUNDS_H
#define BOUNDS_H

#include <stdint.h>

#include "ogm_msg.h" // OGM_NAXES

/* Check a move of the axes in mask from the current positions to target.
 * Returns OGM_OK, or OGM_ERR_SOFT_LIMIT (*axis the axis, *detail the
 * limit it would break, min_pos or max_pos), or OGM_ERR_COLLISION (*axis
 * the light or camera axis that moves most, *detail the angle where
 * the path first breaks the rule, mdeg: just under the limit), or OGM_ERR_AXIS (*axis not enabled). */
int bounds_check_move(uint8_t mask, const int32_t target[OGM_NAXES],
                      uint8_t *axis, int32_t *detail);
/* Angle between the light and camera directions at these axis positions
 * (degrees). */
float bounds_light_camera_deg(int32_t cam, int32_t light_el, int32_t light_az);

#endif /* BOUNDS_H */
