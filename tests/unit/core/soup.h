/* Test meshes: random triangle soups, grids, and the degenerate shapes every builder
 * and the optimizer must survive. */
#ifndef BO_TEST_SOUP_H
#define BO_TEST_SOUP_H

#include "check.h"
#include "core/mesh.h"

/* n random triangles with corners in [0, extent)^3, each triangle of size ~tri_size. */
static inline mesh *soup_random(uint32_t n, uint64_t seed, double extent, double tri_size) {
    float *pos = malloc(sizeof(float) * 9 * n);
    uint32_t *idx = malloc(sizeof(uint32_t) * 3 * n);
    uint64_t s = seed;
    for (uint32_t t = 0; t < n; ++t) {
        double c[3];
        for (int k = 0; k < 3; ++k) {
            c[k] = bo_test_rand01(&s) * extent;
        }
        for (int v = 0; v < 3; ++v) {
            for (int k = 0; k < 3; ++k) {
                pos[9 * t + 3 * (uint32_t)v + (uint32_t)k] =
                    (float)(c[k] + (bo_test_rand01(&s) - 0.5) * tri_size);
            }
            idx[3 * t + (uint32_t)v] = 3 * t + (uint32_t)v;
        }
    }
    mesh *m = NULL;
    bo_error err;
    bo_error_clear(&err);
    if (mesh_create(pos, 3 * n, idx, n, &m, &err) != BO_OK) {
        fprintf(stderr, "soup_random: %s\n", err.message);
    }
    free(pos);
    free(idx);
    return m;
}

/* A grid of g x g quads (2 triangles each) in the plane z = 0, scaled by `scale` and
 * shifted by `offset`. */
static inline mesh *soup_grid(uint32_t g, double scale, double offset) {
    uint32_t nv = (g + 1) * (g + 1), nt = 2 * g * g;
    float *pos = malloc(sizeof(float) * 3 * nv);
    uint32_t *idx = malloc(sizeof(uint32_t) * 3 * nt);
    for (uint32_t y = 0; y <= g; ++y) {
        for (uint32_t x = 0; x <= g; ++x) {
            float *p = pos + 3 * (y * (g + 1) + x);
            p[0] = (float)(offset + scale * x);
            p[1] = (float)(offset + scale * y);
            p[2] = (float)offset;
        }
    }
    uint32_t t = 0;
    for (uint32_t y = 0; y < g; ++y) {
        for (uint32_t x = 0; x < g; ++x) {
            uint32_t a = y * (g + 1) + x, b = a + 1, c = a + g + 1, d = c + 1;
            uint32_t *q = idx + 6 * t++;
            q[0] = a, q[1] = b, q[2] = d, q[3] = a, q[4] = d, q[5] = c;
        }
    }
    mesh *m = NULL;
    if (mesh_create(pos, nv, idx, nt, &m, NULL) != BO_OK) {
        fprintf(stderr, "soup_grid failed\n");
    }
    free(pos);
    free(idx);
    return m;
}

/* n copies of the same triangle. */
static inline mesh *soup_identical(uint32_t n) {
    float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    uint32_t *idx = malloc(sizeof(uint32_t) * 3 * n);
    for (uint32_t t = 0; t < n; ++t) {
        idx[3 * t] = 0, idx[3 * t + 1] = 1, idx[3 * t + 2] = 2;
    }
    mesh *m = NULL;
    mesh_create(pos, 3, idx, n, &m, NULL);
    free(idx);
    return m;
}

/* n triangles of different sizes, all with the centroid of their box at the origin. */
static inline mesh *soup_one_centroid(uint32_t n, uint64_t seed) {
    float *pos = malloc(sizeof(float) * 9 * n);
    uint32_t *idx = malloc(sizeof(uint32_t) * 3 * n);
    uint64_t s = seed;
    for (uint32_t t = 0; t < n; ++t) {
        float r = (float)(0.001 + bo_test_rand01(&s));
        /* Corners (-r,-r,0), (r,-r,0), (0,r,0): box [-r,r]x[-r,r]x[0,0], centroid 0. */
        float *p = pos + 9 * t;
        p[0] = -r, p[1] = -r, p[2] = 0;
        p[3] = r, p[4] = -r, p[5] = 0;
        p[6] = 0, p[7] = r, p[8] = 0;
        idx[3 * t] = 3 * t, idx[3 * t + 1] = 3 * t + 1, idx[3 * t + 2] = 3 * t + 2;
    }
    mesh *m = NULL;
    mesh_create(pos, 3 * n, idx, n, &m, NULL);
    free(pos);
    free(idx);
    return m;
}

/* Random soup mapped into a tiny or huge coordinate range: corners scaled by `scale`. */
static inline mesh *soup_scaled(uint32_t n, uint64_t seed, double scale) {
    mesh *base = soup_random(n, seed, 1.0, 0.05);
    const float *bp = mesh_positions(base);
    uint32_t nv = mesh_n_vertices(base);
    float *pos = malloc(sizeof(float) * 3 * nv);
    for (uint32_t i = 0; i < 3 * nv; ++i) {
        pos[i] = (float)((double)bp[i] * scale);
    }
    mesh *m = NULL;
    mesh_create(pos, nv, mesh_indices(base), mesh_n_triangles(base), &m, NULL);
    free(pos);
    mesh_destroy(base);
    return m;
}

/* "Teapot in a stadium": two huge ground triangles and a dense small object. */
static inline mesh *soup_stadium(uint32_t n_small, uint64_t seed) {
    mesh *small = soup_random(n_small, seed, 1.0, 0.02);
    uint32_t nv = mesh_n_vertices(small) + 4, nt = mesh_n_triangles(small) + 2;
    float *pos = malloc(sizeof(float) * 3 * nv);
    uint32_t *idx = malloc(sizeof(uint32_t) * 3 * nt);
    memcpy(pos, mesh_positions(small), sizeof(float) * 3 * mesh_n_vertices(small));
    memcpy(idx, mesh_indices(small), sizeof(uint32_t) * 3 * mesh_n_triangles(small));
    float ground[12] = {-1000, -1, -1000, 1000, -1, -1000, 1000, -1, 1000, -1000, -1, 1000};
    uint32_t v0 = mesh_n_vertices(small);
    memcpy(pos + 3 * v0, ground, sizeof ground);
    uint32_t *q = idx + 3 * mesh_n_triangles(small);
    q[0] = v0, q[1] = v0 + 1, q[2] = v0 + 2, q[3] = v0, q[4] = v0 + 2, q[5] = v0 + 3;
    mesh *m = NULL;
    mesh_create(pos, nv, idx, nt, &m, NULL);
    free(pos);
    free(idx);
    mesh_destroy(small);
    return m;
}

#endif
