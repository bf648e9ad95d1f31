/* contact: millimetre objects resting on or hovering just above a ground mesh, lit at a
 * grazing angle, so that every contact shadow depends on POV-Ray's shadow-ray rules
 * (its 1e-3 window and the nearest hit per mesh) at a scale where they matter. */
#include "pov_gen_internal.h"

#include <math.h>
#include <stdio.h>

#define GROUND_HALF 0.03 /* the ground is 6 cm across */

static bo_status ground(pov__gen_ctx *g, bo_error *err) {
    for (int j = 0; j <= 4; ++j) {
        for (int i = 0; i <= 4; ++i) {
            (void)pov__gen_vertex(&g->m, -GROUND_HALF + 0.015 * i, 0.0, -GROUND_HALF + 0.015 * j);
        }
    }
    for (uint32_t j = 0; j < 4; ++j) {
        for (uint32_t i = 0; i < 4; ++i) {
            uint32_t a = j * 5 + i;
            pov__gen_quad(&g->m, a, a + 5, a + 6, a + 1);
        }
    }
    pov__texture tex = {{0.7, 0.7, 0.7}, 0.1, 0.8, 0.0, 0.0, 0.0};
    return pov__gen_flush(g, NULL, &tex, NULL, err);
}

/* The unit shapes the instances use: a box on y = 0 and an octahedron on its tip. */
static bo_status declare_shapes(pov__gen_ctx *g, bo_error *err) {
    const double lo[3] = {-0.5, 0.0, -0.5}, hi[3] = {0.5, 1.0, 0.5}, tip[3] = {0.0, 0.5, 0.0};
    pov__gen_box(&g->m, lo, hi);
    bo_status st = pov__gen_flush(g, "ContactBox", NULL, NULL, err);
    if (st == BO_OK) {
        pov__gen_octahedron(&g->m, tip, 0.5);
        st = pov__gen_flush(g, "ContactOcta", NULL, NULL, err);
    }
    return st;
}

bo_status pov__gen_contact(pov__gen_ctx *g, bo_error *err) {
    double azimuth = pov__rng_range(&g->rng, 0.0, 2.0 * POV_GEN_PI);
    double elevation = pov__rng_range(&g->rng, 3.0, 15.0) * POV_GEN_PI / 180.0;
    pov__light sun = {{cos(elevation) * cos(azimuth), sin(elevation),
                       cos(elevation) * sin(azimuth)},
                      {1.0, 1.0, 1.0},
                      false,
                      0.0,
                      0.0};
    const double cam[3] = {0.01, 0.035, -0.07}, at[3] = {0.0, 0.0, 0.0};
    const double dark[3] = {0.1, 0.1, 0.12};
    pov__write_camera_look_at(g->f, cam, at, 45.0, 640, 480);
    pov__write_light_source(g->f, &sun);
    pov__write_background(g->f, dark);
    bo_status st = ground(g, err);
    if (st == BO_OK) {
        st = declare_shapes(g, err);
    }
    for (uint32_t k = 0; st == BO_OK && k < g->size; ++k) {
        bool box = k % 2 == 0, instanced = (k / 2) % 2 == 1;
        double x = pov__rng_range(&g->rng, -0.025, 0.025);
        double z = pov__rng_range(&g->rng, -0.025, 0.025);
        double s = pov__rng_range(&g->rng, 0.002, 0.008);
        /* 40% rest on the ground, the rest hover 0.1 to 1 mm above it. */
        double hover = pov__rng_unit(&g->rng) < 0.4 ? 0.0 : pow(10.0, pov__rng_range(&g->rng, -4.0, -3.0));
        double turn = pov__rng_range(&g->rng, 0.0, 90.0);
        pov__texture tex = pov__gen_random_texture(&g->rng);
        if (instanced) {
            const double at_p[3] = {x, hover, z};
            (void)fprintf(g->f, "object { %s scale ", box ? "ContactBox" : "ContactOcta");
            pov__write_number(g->f, s);
            (void)fputs(" rotate y*", g->f);
            pov__write_number(g->f, turn);
            (void)fputs(" translate ", g->f);
            pov__write_vector(g->f, at_p);
            (void)fputc('\n', g->f);
            pov__write_texture(g->f, &tex, 2);
            (void)fputs("}\n", g->f);
            continue;
        }
        if (box) {
            const double lo[3] = {x - 0.5 * s, hover, z - 0.5 * s};
            const double hi[3] = {x + 0.5 * s, hover + s, z + 0.5 * s};
            pov__gen_box(&g->m, lo, hi);
        } else {
            const double c[3] = {x, hover + 0.5 * s, z};
            pov__gen_octahedron(&g->m, c, 0.5 * s);
        }
        st = pov__gen_flush(g, NULL, &tex, NULL, err);
    }
    return st;
}
