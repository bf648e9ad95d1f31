/* The POV-Ray 3.7 perspective camera: what a scene says, and the view it resolves to.
 *
 * A scene_camera holds the camera statement as written (or POV-Ray's starting values
 * for anything left out); scene_camera_resolve applies POV-Ray's fixed order of
 * modifiers, whatever order they were written in (povray-reference.md section 3):
 *   1. right, direction, up, sky, location as given;
 *   2. angle A:   direction = normalize(direction) * |right| / (2 tan(A/2));
 *   3. look_at P: direction, right and up are turned to look at P with `sky` as the up
 *                 hint, keeping their lengths and the handedness of (up, direction, right);
 *   4. the camera's translate/rotate/scale/matrix, in the order written.
 * Primary ray for pixel (i, j) of W x H: D = normalize(direction + x0*right + y0*up) with
 * x0 = (i + 0.5)/W - 0.5 and y0 = 0.5 - (j + 0.5)/H, from `location`. */
#ifndef CORE_CAMERA_H
#define CORE_CAMERA_H

#include <stdbool.h>

#include "core/mat4.h"
#include "core/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct scene_camera {
    double location[3];  /* default <0,0,0> */
    double direction[3]; /* default <0,0,1> */
    double up[3];        /* default <0,1,0> */
    double right[3];     /* default <1.33,0,0>: 1.33, not 4/3, as in POV-Ray */
    double sky[3];       /* default <0,1,0>; only used with look_at */
    double look_at[3];   /* used when has_look_at */
    double angle;        /* horizontal field of view in degrees, used when has_angle */
    bool has_angle;
    bool has_look_at;
    mat4 transform; /* the camera's transforms composed in written order; identity if none */
} scene_camera;

/* The resolved view: the four vectors a ray generator needs. */
typedef struct scene_camera_view {
    double location[3];
    double direction[3];
    double up[3];
    double right[3];
    /* look_at was given but sky x direction vanished (every component < 1e-10), so the
     * given right was kept as the right axis; POV-Ray warns about this. */
    bool sky_parallel;
} scene_camera_view;

/* POV-Ray's starting values (above); no angle, no look_at, identity transform. */
void scene_camera_defaults(scene_camera *cam);

/* Applies steps 1-4 above. Fails with BO_ERR_INVALID_ARG (the view is then zeroed) when
 * the angle is not in (0, 180), when angle or look_at meet a zero-length direction, when
 * look_at equals the location, or when the right vector is zero with look_at. */
bo_status scene_camera_resolve(const scene_camera *cam, scene_camera_view *out /* out */,
                               bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
