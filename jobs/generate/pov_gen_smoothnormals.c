/* smoothnormals: smooth shading with bad vertex normals among the true ones: zero,
 * flipped, straddling the face's plane (tangent, tipped 0.2 below it) and random. A mesh
 * of smooth_triangles has its own choice per corner; a mesh2 with normal_vectors shares
 * one normal per vertex. POV-Ray's treatment of each (drop, flip, interpolate) must show
 * the same in both renders. */
#include "pov_gen_internal.h"

#include <math.h>
#include <stdlib.h>

/* The surface y = 0.3 sin(1.7 x + phase) cos(1.3 z) and its unit normal. */
static void surface(double x, double z, double phase, double p[3], double n[3]) {
    p[0] = x;
    p[1] = 0.3 * sin(1.7 * x + phase) * cos(1.3 * z);
    p[2] = z;
    double gx = 0.3 * 1.7 * cos(1.7 * x + phase) * cos(1.3 * z);
    double gz = -0.3 * 1.3 * sin(1.7 * x + phase) * sin(1.3 * z);
    double len = sqrt(gx * gx + 1.0 + gz * gz);
    n[0] = -gx / len;
    n[1] = 1.0 / len;
    n[2] = -gz / len;
}

/* Replaces n by a bad normal 40% of the time. */
static void spoil(pov__rng *rng, double n[3]) {
    double u = pov__rng_unit(rng);
    if (u < 0.6) {
        return;
    }
    if (u < 0.7) {
        n[0] = n[1] = n[2] = 0.0;
    } else if (u < 0.8) {
        for (int k = 0; k < 3; ++k) {
            n[k] = -n[k];
        }
    } else if (u < 0.9) {
        /* A tangent (n x y-ish, normalised) tipped 0.2 below the plane. */
        double t[3] = {n[2], 0.0, -n[0]};
        double len = sqrt(t[0] * t[0] + t[2] * t[2]);
        if (len < 1e-6) {
            t[0] = 1.0;
            len = 1.0;
        }
        for (int k = 0; k < 3; ++k) {
            n[k] = t[k] / len - 0.2 * n[k];
        }
    } else {
        pov__rng_direction(rng, n);
    }
}

static void write_float_vector(FILE *f, const double v[3]) {
    (void)fprintf(f, "<%.9g,%.9g,%.9g>", (double)(float)v[0], (double)(float)v[1],
                  (double)(float)v[2]);
}

static void smooth_triangle_mesh(pov__gen_ctx *g, double phase) {
    uint32_t n = g->size;
    double cell = 2.0 / n;
    (void)fputs("mesh {\n", g->f);
    for (uint32_t j = 0; j < n; ++j) {
        for (uint32_t i = 0; i < n; ++i) {
            static const int corner[2][3][2] = {{{0, 0}, {0, 1}, {1, 1}}, {{0, 0}, {1, 1}, {1, 0}}};
            for (int t = 0; t < 2; ++t) {
                (void)fputs("  smooth_triangle { ", g->f);
                for (int c = 0; c < 3; ++c) {
                    double p[3], nv[3];
                    surface(-2.2 + cell * (i + corner[t][c][0]), -1.0 + cell * (j + corner[t][c][1]),
                            phase, p, nv);
                    spoil(&g->rng, nv);
                    write_float_vector(g->f, p);
                    (void)fputs(", ", g->f);
                    write_float_vector(g->f, nv);
                    (void)fputs(c < 2 ? ", " : " }\n", g->f);
                }
            }
        }
    }
    pov__texture tex = {{0.9, 0.85, 0.7}, 0.1, 0.7, 0.6, 0.0, 0.0};
    pov__write_texture(g->f, &tex, 2);
    (void)fputs("}\n", g->f);
}

static bo_status normal_vector_mesh2(pov__gen_ctx *g, double phase, bo_error *err) {
    uint32_t n = g->size, nv = (n + 1) * (n + 1);
    float *normals = malloc(3 * sizeof(float) * nv);
    if (!normals) {
        return bo_error_set(err, BO_ERR_NOMEM, "generate: cannot allocate %u normals", nv);
    }
    double cell = 2.0 / n;
    for (uint32_t j = 0; j <= n; ++j) {
        for (uint32_t i = 0; i <= n; ++i) {
            double p[3], nrm[3];
            surface(0.2 + cell * i, -1.0 + cell * j, phase, p, nrm);
            spoil(&g->rng, nrm);
            uint32_t v = pov__gen_vertex(&g->m, p[0], p[1], p[2]);
            for (int k = 0; k < 3 && v < nv; ++k) {
                normals[3 * v + k] = (float)nrm[k];
            }
        }
    }
    for (uint32_t j = 0; j < n; ++j) {
        for (uint32_t i = 0; i < n; ++i) {
            uint32_t a = j * (n + 1) + i;
            pov__gen_quad(&g->m, a, a + n + 1, a + n + 2, a + 1);
        }
    }
    bo_status st = BO_OK;
    if (g->m.failed) {
        st = bo_error_set(err, BO_ERR_NOMEM, "generate: cannot allocate the mesh");
    } else {
        pov__mesh2 m2 = pov__gen_mesh2(&g->m);
        m2.normals = normals;
        pov__texture tex = {{0.5, 0.7, 0.9}, 0.1, 0.7, 0.6, 0.0, 0.0};
        pov__write_mesh2(g->f, &m2, &tex, NULL);
    }
    pov__gen_mesh_release(&g->m);
    free(normals);
    return st;
}

bo_status pov__gen_smoothnormals(pov__gen_ctx *g, bo_error *err) {
    const double cam[3] = {0.0, 2.2, -3.2}, at[3] = {0.0, 0.0, 0.0};
    pov__write_camera_look_at(g->f, cam, at, 50.0, 640, 480);
    const pov__light l = {{-2.0, 4.0, -3.0}, {1.0, 1.0, 1.0}, false, 0.0, 0.0};
    pov__write_light_source(g->f, &l);
    const double dark[3] = {0.05, 0.05, 0.08};
    pov__write_background(g->f, dark);
    double phase = pov__rng_range(&g->rng, 0.0, 2.0 * POV_GEN_PI);
    smooth_triangle_mesh(g, phase);
    return normal_vector_mesh2(g, phase, err);
}
