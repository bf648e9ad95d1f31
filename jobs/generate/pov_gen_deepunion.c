/* deepunion: unions nested size deep (POV-Ray allows at most 200 open braces), each with
 * an octahedron of its own texture and a rotate, translate and non-uniform scale that
 * every level inside it inherits, so that the composed transform of the innermost is a
 * product of size matrices. The innermost holds a second, untextured octahedron. */
#include "pov_gen_internal.h"

#include <stdio.h>

bo_status pov__gen_deepunion(pov__gen_ctx *g, bo_error *err) {
    const double cam[3] = {0.0, 3.0, -7.0}, at[3] = {0.0, 0.5, 0.0};
    pov__write_camera_look_at(g->f, cam, at, 55.0, 640, 480);
    const pov__light l = {{3.0, 8.0, -5.0}, {1.0, 1.0, 1.0}, false, 0.0, 0.0};
    pov__write_light_source(g->f, &l);
    const double dark[3] = {0.05, 0.05, 0.08};
    pov__write_background(g->f, dark);
    const double zero[3] = {0.0, 0.0, 0.0};
    pov__gen_octahedron(&g->m, zero, 1.0);
    bo_status st = pov__gen_flush(g, "DeepOcta", NULL, NULL, err);
    if (st != BO_OK) {
        return st;
    }
    double turn = pov__rng_range(&g->rng, 8.0, 25.0);
    for (uint32_t k = 0; k < g->size; ++k) {
        pov__texture tex = pov__gen_random_texture(&g->rng);
        (void)fputs("union {\n  object { DeepOcta scale 0.25 translate <2.2, 0, 0>\n", g->f);
        pov__write_texture(g->f, &tex, 4);
        (void)fputs("  }\n", g->f);
    }
    /* A union needs two objects (else POV-Ray warns): the innermost gets a second. */
    (void)fputs("  object { DeepOcta scale 0.25 translate <-2.2, 0, 0> }\n", g->f);
    /* Closed innermost first, so every level's transform applies to all levels inside. */
    for (uint32_t k = 0; k < g->size; ++k) {
        /* One draw per statement: the order inside an initializer is unspecified. */
        double stretch[3];
        stretch[0] = pov__rng_range(&g->rng, 0.97, 1.0);
        stretch[1] = pov__rng_range(&g->rng, 0.97, 1.03);
        stretch[2] = pov__rng_range(&g->rng, 0.97, 1.0);
        (void)fputs("  rotate <", g->f);
        pov__write_number(g->f, pov__rng_range(&g->rng, -2.0, 2.0));
        (void)fputs(", ", g->f);
        pov__write_number(g->f, turn);
        (void)fputs(", 0> translate <0, 0.02, 0> scale ", g->f);
        pov__write_vector(g->f, stretch);
        (void)fputs("\n}\n", g->f);
    }
    return st;
}
