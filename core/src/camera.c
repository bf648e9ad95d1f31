/* POV-Ray's perspective camera set-up (parse.cpp Parse_Camera, 3.5+ syntax), reproduced
 * step by step so that the resolved vectors match POV-Ray's to rounding. */
#include "core/camera.h"

#include <math.h>
#include <string.h>

#define CAM_EPS     1e-10
/* POV-Ray's M_PI_360: half-angle in radians = degrees * this. */
#define POV_PI_360 0.00872664625997164788

static double len3(const double v[3]) {
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

static void cross3(const double a[3], const double b[3], double out[3]) {
    double r[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                   a[0] * b[1] - a[1] * b[0]};
    memcpy(out, r, sizeof r);
}

static double dot3(const double a[3], const double b[3]) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* POV-Ray's VNormalizeEq multiplies by the reciprocal of the length. */
static void scale3(double v[3], double s) {
    for (int k = 0; k < 3; ++k) {
        v[k] *= s;
    }
}

void scene_camera_defaults(scene_camera *cam) {
    memset(cam, 0, sizeof *cam);
    cam->direction[2] = 1.0;
    cam->up[1] = 1.0;
    cam->right[0] = 1.33;
    cam->sky[1] = 1.0;
    cam->transform = mat4_identity();
}

static bo_status fail(scene_camera_view *out, bo_error *err, const char *what) {
    memset(out, 0, sizeof *out);
    return bo_error_set(err, BO_ERR_INVALID_ARG, "camera: %s", what);
}

bo_status scene_camera_resolve(const scene_camera *cam, scene_camera_view *out,
                               bo_error *err) {
    memset(out, 0, sizeof *out);
    memcpy(out->location, cam->location, sizeof out->location);
    memcpy(out->direction, cam->direction, sizeof out->direction);
    memcpy(out->up, cam->up, sizeof out->up);
    memcpy(out->right, cam->right, sizeof out->right);

    if (cam->has_angle) {
        if (!(cam->angle > 0.0 && cam->angle < 180.0)) {
            return fail(out, err, "angle must be greater than 0 and less than 180 degrees");
        }
        double dl = len3(out->direction);
        if (dl == 0.0) {
            return fail(out, err, "angle needs a non-zero direction vector");
        }
        scale3(out->direction, 1.0 / dl);
        scale3(out->direction, 0.5 * len3(out->right) / tan(cam->angle * POV_PI_360));
    }

    if (cam->has_look_at) {
        double dl = len3(out->direction), ul = len3(out->up), rl = len3(out->right);
        double upxdir[3];
        cross3(out->up, out->direction, upxdir);
        double hand = dot3(upxdir, out->right);
        double d[3] = {cam->look_at[0] - out->location[0], cam->look_at[1] - out->location[1],
                       cam->look_at[2] - out->location[2]};
        double dlen = len3(d);
        if (dlen == 0.0) {
            return fail(out, err, "look_at point equals the location");
        }
        scale3(d, 1.0 / dlen);
        double r[3];
        cross3(cam->sky, d, r);
        if (fabs(r[0]) < CAM_EPS && fabs(r[1]) < CAM_EPS && fabs(r[2]) < CAM_EPS) {
            memcpy(r, out->right, sizeof r);
            out->sky_parallel = true;
        }
        double rlen = len3(r);
        if (rlen == 0.0) {
            return fail(out, err, "look_at needs a non-zero right vector");
        }
        scale3(r, 1.0 / rlen);
        double u[3];
        cross3(d, r, u);
        for (int k = 0; k < 3; ++k) {
            out->direction[k] = d[k] * dl;
            out->right[k] = r[k] * (hand > 0.0 ? rl : -rl);
            out->up[k] = u[k] * ul;
        }
    }

    if (!mat4_is_identity(&cam->transform)) {
        mat4_apply_point(&cam->transform, out->location, out->location);
        mat4_apply_dir(&cam->transform, out->direction, out->direction);
        mat4_apply_dir(&cam->transform, out->up, out->up);
        mat4_apply_dir(&cam->transform, out->right, out->right);
    }
    return BO_OK;
}
