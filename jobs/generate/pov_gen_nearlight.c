/* nearlight: lights lying on a face or 1e-4 to 1e-2 off it (a ground grid and a box),
 * plus one ordinary light. Shadow rays then start or end within POV-Ray's tolerances
 * of the surfaces they leave or graze. */
#include "pov_gen_internal.h"

#include <math.h>

/* 10^u for u uniform in [-4, -2]: the gap between a light and its face. */
static double gap(pov__rng *rng) {
    return pow(10.0, pov__rng_range(rng, -4.0, -2.0));
}

bo_status pov__gen_nearlight(pov__gen_ctx *g, bo_error *err) {
    uint32_t n = g->size;
    const double cam[3] = {1.2, 2.2, -4.0}, at[3] = {0.0, 0.3, 0.0};
    const double dark[3] = {0.05, 0.05, 0.08};
    pov__write_camera_look_at(g->f, cam, at, 50.0, 640, 480);
    const pov__light sun = {{-3.0, 5.0, -4.0}, {0.6, 0.6, 0.6}, false, 0.0, 0.0};
    pov__write_light_source(g->f, &sun);
    /* The box spans [bx - 0.5, bx + 0.5] x [0, 1] x [bz - 0.5, bz + 0.5]. */
    double bx = pov__rng_range(&g->rng, -0.5, 0.5), bz = pov__rng_range(&g->rng, -0.5, 0.5);
    /* On the ground (y = 0 exactly), just above it, just off the box's -x side, just above
     * its top. Each draw is its own statement: argument order is unspecified in C. */
    double p[4][3];
    p[0][0] = pov__rng_range(&g->rng, -1.8, 1.8);
    p[0][1] = 0.0;
    p[0][2] = pov__rng_range(&g->rng, -1.8, -0.8);
    p[1][0] = pov__rng_range(&g->rng, -1.8, 1.8);
    p[1][1] = gap(&g->rng);
    p[1][2] = pov__rng_range(&g->rng, 0.8, 1.8);
    p[2][0] = bx - 0.5 - gap(&g->rng);
    p[2][1] = pov__rng_range(&g->rng, 0.1, 0.9);
    p[2][2] = bz + pov__rng_range(&g->rng, -0.4, 0.4);
    p[3][0] = bx + pov__rng_range(&g->rng, -0.4, 0.4);
    p[3][1] = 1.0 + gap(&g->rng);
    p[3][2] = bz + pov__rng_range(&g->rng, -0.4, 0.4);
    static const double level[4] = {0.5, 0.5, 0.4, 0.3};
    for (int k = 0; k < 4; ++k) {
        pov__light l = {{p[k][0], p[k][1], p[k][2]}, {level[k], level[k], 0.9 * level[k]},
                        false, 0.0, 0.0};
        pov__write_light_source(g->f, &l);
    }
    pov__write_background(g->f, dark);
    double cell = 4.0 / n;
    for (uint32_t j = 0; j <= n; ++j) {
        for (uint32_t i = 0; i <= n; ++i) {
            (void)pov__gen_vertex(&g->m, -2.0 + cell * i, 0.0, -2.0 + cell * j);
        }
    }
    for (uint32_t j = 0; j < n; ++j) {
        for (uint32_t i = 0; i < n; ++i) {
            uint32_t a = j * (n + 1) + i;
            pov__gen_quad(&g->m, a, a + n + 1, a + n + 2, a + 1);
        }
    }
    pov__texture floor_tex = {{0.7, 0.7, 0.65}, 0.05, 0.8, 0.0, 0.0, 0.0};
    bo_status st = pov__gen_flush(g, NULL, &floor_tex, NULL, err);
    if (st != BO_OK) {
        return st;
    }
    const double lo[3] = {bx - 0.5, 0.0, bz - 0.5}, hi[3] = {bx + 0.5, 1.0, bz + 0.5};
    pov__gen_box(&g->m, lo, hi);
    pov__texture box_tex = {{0.8, 0.3, 0.2}, 0.05, 0.7, 0.4, 0.0, 0.0};
    return pov__gen_flush(g, NULL, &box_tex, NULL, err);
}
