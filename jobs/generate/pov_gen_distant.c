/* distant: geometry around POV-Ray's MAX_DISTANCE (1e7) from the camera: a wall just
 * inside it, one just beyond, one slanting across it, and two scaled meshes: one whose
 * object-space depth is beyond 1e7 while its world depth (4e6) is not, one the reverse
 * (object 4e6, world 1.2e7). Off-axis pixels see the inside wall beyond 1e7 too. A
 * small octahedron near the camera lies in the light's path to nothing. */
#include "pov_gen_internal.h"

#include <stdio.h>

/* A quad c0 c1 c2 c3 as a grid of size x size cells (bilinear). */
static void grid_quad(pov__gen_ctx *g, const double c[4][3]) {
    uint32_t n = g->size;
    for (uint32_t j = 0; j <= n; ++j) {
        for (uint32_t i = 0; i <= n; ++i) {
            double u = (double)i / n, v = (double)j / n, p[3];
            for (int k = 0; k < 3; ++k) {
                double bottom = c[0][k] + u * (c[1][k] - c[0][k]);
                double top = c[3][k] + u * (c[2][k] - c[3][k]);
                p[k] = bottom + v * (top - bottom);
            }
            (void)pov__gen_vertex(&g->m, p[0], p[1], p[2]);
        }
    }
    for (uint32_t j = 0; j < n; ++j) {
        for (uint32_t i = 0; i < n; ++i) {
            uint32_t a = j * (n + 1) + i;
            pov__gen_quad(&g->m, a, a + n + 1, a + n + 2, a + 1);
        }
    }
}

static bo_status wall(pov__gen_ctx *g, const double c[4][3], double r, double gr, double b,
                      const char *modifiers, bo_error *err) {
    grid_quad(g, c);
    pov__texture tex = {{r, gr, b}, 0.2, 0.7, 0.0, 0.0, 0.0};
    return pov__gen_flush(g, NULL, &tex, modifiers, err);
}

bo_status pov__gen_distant(pov__gen_ctx *g, bo_error *err) {
    double yaw = pov__rng_range(&g->rng, -3.0, 3.0) * POV_GEN_PI / 180.0;
    const double cam[3] = {0.0, 0.0, 0.0}, at[3] = {yaw, 0.0, 1.0};
    pov__write_camera_look_at(g->f, cam, at, 60.0, 640, 480);
    const pov__light l = {{2e6, 5e6, -1e6}, {1.0, 1.0, 1.0}, false, 0.0, 0.0};
    pov__write_light_source(g->f, &l);
    const double sky[3] = {0.1, 0.1, 0.3};
    pov__write_background(g->f, sky);
    double za = pov__rng_range(&g->rng, 0.95e7, 0.995e7), zb = pov__rng_range(&g->rng, 1.005e7, 1.05e7);
    const double inside[4][3] = {{-3e6, -4e6, za}, {0, -4e6, za}, {0, 4e6, za}, {-3e6, 4e6, za}};
    const double beyond[4][3] = {{0, -4.5e6, zb}, {6e6, -4.5e6, zb}, {6e6, 0, zb}, {0, 0, zb}};
    const double slant[4][3] = {{0, 0, 5e6}, {6e6, 0, 5e6}, {6e6, 4.5e6, 2e7}, {0, 4.5e6, 2e7}};
    /* Object space: z = 2e8 scaled to 4e6; z = 4e6 scaled to 1.2e7. */
    const double deep[4][3] = {{-1.5e8, -1e8, 2e8}, {-0.5e8, -1e8, 2e8}, {-0.5e8, 1e8, 2e8},
                               {-1.5e8, 1e8, 2e8}};
    const double shallow[4][3] = {{-1.9e6, -2.2e6, 4e6}, {-0.1e6, -2.2e6, 4e6},
                                  {-0.1e6, -0.5e6, 4e6}, {-1.9e6, -0.5e6, 4e6}};
    bo_status st = wall(g, inside, 0.9, 0.9, 0.2, NULL, err);
    if (st == BO_OK) {
        st = wall(g, beyond, 0.9, 0.1, 0.1, NULL, err);
    }
    if (st == BO_OK) {
        st = wall(g, slant, 0.2, 0.8, 0.3, NULL, err);
    }
    if (st == BO_OK) {
        st = wall(g, deep, 0.2, 0.4, 0.9, "scale 0.02", err);
    }
    if (st == BO_OK) {
        st = wall(g, shallow, 0.9, 0.5, 0.9, "scale 3", err);
    }
    if (st == BO_OK) {
        const double near[3] = {0.3, -0.2, 3.0};
        pov__gen_octahedron(&g->m, near, 0.3);
        pov__texture tex = {{1.0, 1.0, 1.0}, 0.1, 0.7, 0.0, 0.0, 0.0};
        st = pov__gen_flush(g, NULL, &tex, NULL, err);
    }
    return st;
}
