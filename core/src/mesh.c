/* Triangle mesh storage and per-triangle geometry queries. */
#include "core/mesh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct mesh {
    float *positions;
    uint32_t *indices;
    uint32_t n_vertices;
    uint32_t n_triangles;
};

bo_status mesh_create(const float *positions, uint32_t n_vertices, const uint32_t *indices,
                      uint32_t n_triangles, mesh **out, bo_error *err) {
    *out = NULL;
    if ((n_vertices && !positions) || (n_triangles && !indices)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "mesh_create: NULL array with a count");
    }
    for (uint32_t v = 0; v < n_vertices; ++v) {
        for (int k = 0; k < 3; ++k) {
            float c = positions[3 * (size_t)v + (size_t)k];
            if (!isfinite(c)) {
                return bo_error_set(err, BO_ERR_INVALID_ARG,
                                    "vertex %u has a non-finite coordinate (%c = %g)", v,
                                    "xyz"[k], (double)c);
            }
        }
    }
    for (uint32_t t = 0; t < n_triangles; ++t) {
        for (int k = 0; k < 3; ++k) {
            uint32_t i = indices[3 * (size_t)t + (size_t)k];
            if (i >= n_vertices) {
                return bo_error_set(err, BO_ERR_INVALID_ARG,
                                    "triangle %u uses vertex %u but the mesh has %u vertices", t,
                                    i, n_vertices);
            }
        }
    }
    mesh *m = calloc(1, sizeof *m);
    if (!m) {
        goto nomem;
    }
    m->n_vertices = n_vertices;
    m->n_triangles = n_triangles;
    m->positions = malloc(sizeof(float) * 3 * ((size_t)n_vertices + 1));
    m->indices = malloc(sizeof(uint32_t) * 3 * ((size_t)n_triangles + 1));
    if (!m->positions || !m->indices) {
        goto nomem;
    }
    if (n_vertices) {
        memcpy(m->positions, positions, sizeof(float) * 3 * (size_t)n_vertices);
    }
    if (n_triangles) {
        memcpy(m->indices, indices, sizeof(uint32_t) * 3 * (size_t)n_triangles);
    }
    *out = m;
    return BO_OK;
nomem:
    mesh_destroy(m);
    return bo_error_set(err, BO_ERR_NOMEM, "mesh_create: cannot allocate %u vertices, %u triangles",
                        n_vertices, n_triangles);
}

void mesh_destroy(mesh *m) {
    if (m) {
        free(m->positions);
        free(m->indices);
        free(m);
    }
}

uint32_t mesh_n_vertices(const mesh *m) {
    return m->n_vertices;
}

uint32_t mesh_n_triangles(const mesh *m) {
    return m->n_triangles;
}

const float *mesh_positions(const mesh *m) {
    return m->positions;
}

const uint32_t *mesh_indices(const mesh *m) {
    return m->indices;
}

void mesh_triangle(const mesh *m, uint32_t tri_idx, float v0[3], float v1[3], float v2[3]) {
    const uint32_t *ix = m->indices + 3 * (size_t)tri_idx;
    memcpy(v0, m->positions + 3 * (size_t)ix[0], sizeof(float) * 3);
    memcpy(v1, m->positions + 3 * (size_t)ix[1], sizeof(float) * 3);
    memcpy(v2, m->positions + 3 * (size_t)ix[2], sizeof(float) * 3);
}

aabb mesh_triangle_bounds(const mesh *m, uint32_t tri_idx) {
    const uint32_t *ix = m->indices + 3 * (size_t)tri_idx;
    aabb b = aabb_empty();
    for (int k = 0; k < 3; ++k) {
        aabb_grow_point(&b, m->positions + 3 * (size_t)ix[k]);
    }
    return b;
}

aabb mesh_bounds(const mesh *m) {
    aabb b = aabb_empty();
    for (uint32_t t = 0; t < m->n_triangles; ++t) {
        aabb tb = mesh_triangle_bounds(m, t);
        b = aabb_union(b, tb);
    }
    return b;
}

void mesh_triangle_boxes(const mesh *m, aabb *boxes) {
    for (uint32_t t = 0; t < m->n_triangles; ++t) {
        boxes[t] = mesh_triangle_bounds(m, t);
    }
}

uint32_t mesh_count_degenerate(const mesh *m) {
    uint32_t n = 0;
    for (uint32_t t = 0; t < m->n_triangles; ++t) {
        float a[3], b[3], c[3];
        mesh_triangle(m, t, a, b, c);
        double e1[3], e2[3];
        for (int k = 0; k < 3; ++k) {
            e1[k] = (double)b[k] - (double)a[k];
            e2[k] = (double)c[k] - (double)a[k];
        }
        double cx = e1[1] * e2[2] - e1[2] * e2[1];
        double cy = e1[2] * e2[0] - e1[0] * e2[2];
        double cz = e1[0] * e2[1] - e1[1] * e2[0];
        if (cx == 0.0 && cy == 0.0 && cz == 0.0) {
            ++n;
        }
    }
    return n;
}
