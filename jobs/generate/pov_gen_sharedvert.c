/* sharedvert: meshes whose shared vertices and edges lie exactly on pixel-centre camera
 * rays at 320 x 240. The camera (at the origin, direction 240 z, right 320 x, up 240 y)
 * sends pixel (i, j)'s centre ray through <i + 0.5 - 160, 119.5 - j, 240>: it meets the
 * plane z = 240 at half-integers and z = 480 at odd integers. So a grid at z = 480 with
 * odd-integer corners and diagonals, a fan there with odd-integer corners, and a cone
 * from the camera axis to a ring of half-integer corners at z = 240 have every corner,
 * and the grid every edge, on such rays: a ray that slips between two faces sharing an
 * edge shows the back wall. */
#include "pov_gen_internal.h"

#include <math.h>

static uint32_t ring_vertex(pov__gen_ctx *g, double cx, double cy, double z, double r,
                            double step, uint32_t k, double frac) {
    double a = 2.0 * POV_GEN_PI * (k + frac) / g->size / 2.0;
    double dx = step * round(r * cos(a) / step), dy = step * round(r * sin(a) / step);
    return pov__gen_vertex(&g->m, cx + dx, cy + dy, z);
}

/* A fan of 2 size triangles around `centre` (z from it), corners rounded to multiples of
 * `step` from it. */
static void fan(pov__gen_ctx *g, const double centre[3], double ring_z, double r, double step) {
    uint32_t c = pov__gen_vertex(&g->m, centre[0], centre[1], centre[2]);
    double frac = pov__rng_unit(&g->rng);
    uint32_t first = ring_vertex(g, centre[0], centre[1], ring_z, r, step, 0, frac), prev = first;
    for (uint32_t k = 1; k <= 2 * g->size; ++k) {
        uint32_t v = k == 2 * g->size ? first : ring_vertex(g, centre[0], centre[1], ring_z, r, step, k, frac);
        pov__gen_triangle(&g->m, c, prev, v);
        prev = v;
    }
}

bo_status pov__gen_sharedvert(pov__gen_ctx *g, bo_error *err) {
    uint32_t n = g->size;
    (void)fputs("camera {\n  perspective\n  location <0, 0, 0>\n  direction <0, 0, 240>\n"
                "  up <0, 240, 0>\n  right <320, 0, 0>\n}\n",
                g->f);
    const pov__light l = {{40.0, 150.0, -50.0}, {1.0, 1.0, 1.0}, false, 0.0, 0.0};
    pov__write_light_source(g->f, &l);
    const double dark[3] = {0.02, 0.02, 0.02};
    pov__write_background(g->f, dark);
    for (uint32_t j = 0; j <= n; ++j) {
        for (uint32_t i = 0; i <= n; ++i) {
            (void)pov__gen_vertex(&g->m, -301.0 + 8.0 * i, -201.0 + 8.0 * j, 480.0);
        }
    }
    for (uint32_t j = 0; j < n; ++j) {
        for (uint32_t i = 0; i < n; ++i) {
            uint32_t a = j * (n + 1) + i, b = a + 1, c = a + n + 2, d = a + n + 1;
            if (pov__rng_unit(&g->rng) < 0.5) { /* which diagonal splits the cell */
                pov__gen_quad(&g->m, a, d, c, b);
            } else {
                pov__gen_quad(&g->m, b, a, d, c);
            }
        }
    }
    pov__texture grid_tex = {{0.8, 0.8, 0.8}, 0.1, 0.7, 0.0, 0.0, 0.0};
    bo_status st = pov__gen_flush(g, NULL, &grid_tex, NULL, err);
    if (st != BO_OK) {
        return st;
    }
    const double fan_centre[3] = {201.0, 101.0, 480.0};
    fan(g, fan_centre, 480.0, 80.0, 2.0);
    pov__texture fan_tex = {{0.3, 0.8, 0.3}, 0.1, 0.7, 0.0, 0.0, 0.0};
    st = pov__gen_flush(g, NULL, &fan_tex, NULL, err);
    if (st != BO_OK) {
        return st;
    }
    /* The cone's apex is on the camera axis; its ring is centred on a pixel-centre ray. */
    const double apex[3] = {0.0, 0.0, 120.0};
    fan(g, apex, 240.0, 60.0, 1.0);
    for (uint32_t v = 1; !g->m.failed && v < g->m.n_vertices; ++v) {
        g->m.positions[3 * v] += 0.5f;
        g->m.positions[3 * v + 1] += 0.5f;
    }
    pov__texture cone_tex = {{0.9, 0.5, 0.2}, 0.1, 0.7, 0.3, 0.0, 0.0};
    st = pov__gen_flush(g, NULL, &cone_tex, NULL, err);
    if (st != BO_OK) {
        return st;
    }
    const double lo_wall[4][2] = {{-700, -500}, {700, -500}, {700, 500}, {-700, 500}};
    for (int k = 0; k < 4; ++k) {
        (void)pov__gen_vertex(&g->m, lo_wall[k][0], lo_wall[k][1], 960.0);
    }
    pov__gen_quad(&g->m, 0, 3, 2, 1);
    pov__texture wall_tex = {{0.9, 0.1, 0.6}, 0.3, 0.6, 0.0, 0.0, 0.0};
    return pov__gen_flush(g, NULL, &wall_tex, NULL, err);
}
