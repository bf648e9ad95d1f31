/* coplanarcolor: quads in one plane, each its own object with its own colour, so that
 * which of two coplanar faces wins is visible. Every third repeats the one before
 * exactly, and every fifth is a unit quad put in place by scale, rotate y and translate
 * (the plane stays exact, the corners are rounded differently). A seed may tilt the
 * whole union, which takes the plane off the axes. */
#include "pov_gen_internal.h"

#include <stdio.h>

bo_status pov__gen_coplanarcolor(pov__gen_ctx *g, bo_error *err) {
    const double cam[3] = {0.3, 3.0, -4.0}, at[3] = {0.0, 0.0, 0.0};
    pov__write_camera_look_at(g->f, cam, at, 55.0, 640, 480);
    const pov__light l = {{1.0, 6.0, -2.0}, {1.0, 1.0, 1.0}, false, 0.0, 0.0};
    pov__write_light_source(g->f, &l);
    const double dark[3] = {0.05, 0.05, 0.08};
    pov__write_background(g->f, dark);
    double tilt = pov__rng_unit(&g->rng) < 0.5 ? 0.0 : pov__rng_range(&g->rng, 10.0, 40.0);
    (void)fputs("union {\n", g->f);
    double lo[2] = {0.0, 0.0}, hi[2] = {0.0, 0.0};
    bo_status st = BO_OK;
    for (uint32_t k = 0; st == BO_OK && k < g->size; ++k) {
        if (k % 3 != 2) { /* every third repeats the one before */
            for (int a = 0; a < 2; ++a) {
                double c = pov__rng_range(&g->rng, -2.0, 2.0), h = pov__rng_range(&g->rng, 0.2, 1.0);
                lo[a] = c - h;
                hi[a] = c + h;
            }
        }
        pov__texture tex = pov__gen_random_texture(&g->rng);
        char modifiers[200];
        const char *mod = NULL;
        if (k % 5 == 4) {
            (void)pov__gen_vertex(&g->m, 0.0, 0.0, 0.0);
            (void)pov__gen_vertex(&g->m, 1.0, 0.0, 0.0);
            (void)pov__gen_vertex(&g->m, 1.0, 0.0, 1.0);
            (void)pov__gen_vertex(&g->m, 0.0, 0.0, 1.0);
            double turn = pov__rng_range(&g->rng, -30.0, 30.0);
            (void)snprintf(modifiers, sizeof modifiers,
                           "scale <%.17g, 1, %.17g> rotate y*%.17g translate <%.17g, 0, %.17g>",
                           hi[0] - lo[0], hi[1] - lo[1], turn, lo[0], lo[1]);
            mod = modifiers;
        } else {
            (void)pov__gen_vertex(&g->m, lo[0], 0.0, lo[1]);
            (void)pov__gen_vertex(&g->m, hi[0], 0.0, lo[1]);
            (void)pov__gen_vertex(&g->m, hi[0], 0.0, hi[1]);
            (void)pov__gen_vertex(&g->m, lo[0], 0.0, hi[1]);
        }
        pov__gen_quad(&g->m, 0, 3, 2, 1);
        st = pov__gen_flush(g, NULL, &tex, mod, err);
    }
    (void)fputs("  rotate x*", g->f);
    pov__write_number(g->f, tilt);
    (void)fputs("\n}\n", g->f);
    return st;
}
