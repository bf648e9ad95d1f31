/* scaledclose: a unit grid mesh scaled up by 10^4 to 10^6 and seen from 0.01 to 0.1
 * above it, so that POV-Ray's depth tolerances, applied in the mesh's own space, are
 * larger than the distances to the surface in the world; a small unscaled box stands on
 * it in view. */
#include "pov_gen_internal.h"

#include <math.h>
#include <stdio.h>

bo_status pov__gen_scaledclose(pov__gen_ctx *g, bo_error *err) {
    uint32_t n = g->size;
    static const double scales[3] = {1e4, 1e5, 1e6};
    double scale = scales[(uint32_t)(pov__rng_unit(&g->rng) * 3.0)];
    double height = pow(10.0, pov__rng_range(&g->rng, -2.0, -1.0));
    double heading = pov__rng_range(&g->rng, 0.0, 2.0 * POV_GEN_PI);
    double dx = sin(heading), dz = cos(heading);
    const double cam[3] = {0.3, height, -0.2};
    const double at[3] = {cam[0] + dx, 0.0, cam[2] + dz};
    pov__write_camera_look_at(g->f, cam, at, 70.0, 640, 480);
    const pov__light sun = {{3.0, 10.0, 2.0}, {1.0, 1.0, 1.0}, false, 0.0, 0.0};
    pov__write_light_source(g->f, &sun);
    const double sky[3] = {0.2, 0.2, 0.5};
    pov__write_background(g->f, sky);
    /* Flat to float precision but for the odd vertex raised by 1e-8 (object space). */
    for (uint32_t j = 0; j <= n; ++j) {
        for (uint32_t i = 0; i <= n; ++i) {
            double y = pov__rng_unit(&g->rng) < 0.1 ? 1e-8 : 0.0;
            (void)pov__gen_vertex(&g->m, -0.5 + (double)i / n, y, -0.5 + (double)j / n);
        }
    }
    for (uint32_t j = 0; j < n; ++j) {
        for (uint32_t i = 0; i < n; ++i) {
            uint32_t a = j * (n + 1) + i;
            pov__gen_quad(&g->m, a, a + n + 1, a + n + 2, a + 1);
        }
    }
    char modifiers[64];
    (void)snprintf(modifiers, sizeof modifiers, "scale %g", scale);
    pov__texture ground = {{0.8, 0.6, 0.3}, 0.1, 0.7, 0.0, 0.0, 0.0};
    bo_status st = pov__gen_flush(g, NULL, &ground, modifiers, err);
    if (st != BO_OK) {
        return st;
    }
    /* The box, 2-5 cm, 0.2-0.6 ahead of the camera, on the surface. */
    double s = pov__rng_range(&g->rng, 0.02, 0.05), ahead = pov__rng_range(&g->rng, 0.2, 0.6);
    double bx = cam[0] + ahead * dx, bz = cam[2] + ahead * dz;
    const double lo[3] = {bx - s, 0.0, bz - s}, hi[3] = {bx + s, s, bz + s};
    pov__gen_box(&g->m, lo, hi);
    pov__texture box_tex = {{0.2, 0.5, 0.9}, 0.1, 0.7, 0.3, 0.0, 0.0};
    return pov__gen_flush(g, NULL, &box_tex, NULL, err);
}
