/* Vertex welding by position (open-addressing hash) and area-weighted vertex normals. */
#include "mesh_weld.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define EMPTY UINT32_MAX

/* Bits of a coordinate with -0 taken as +0, so that equal values hash alike. */
static uint32_t key_bits(float v) {
    uint32_t u = 0;
    if (v != 0.0f) {
        memcpy(&u, &v, sizeof u);
    }
    return u;
}

static uint64_t hash_position(const float *p) {
    uint64_t h = 0x9E3779B97F4A7C15u;
    for (int k = 0; k < 3; ++k) {
        h ^= key_bits(p[k]);
        h *= 0xFF51AFD7ED558CCDu;
        h ^= h >> 32;
    }
    return h;
}

static int same_position(const float *a, const float *b) {
    return a[0] == b[0] && a[1] == b[1] && a[2] == b[2];
}

void job__welded_mesh_release(job__welded_mesh *w) {
    if (!w) {
        return;
    }
    free(w->positions);
    free(w->indices);
    free(w->normals);
    memset(w, 0, sizeof *w);
}

bo_status job__mesh_weld(const mesh *m, job__welded_mesh *out, bo_error *err) {
    memset(out, 0, sizeof *out);
    uint32_t nv = mesh_n_vertices(m), nt = mesh_n_triangles(m);
    const float *pos = mesh_positions(m);
    const uint32_t *idx = mesh_indices(m);
    size_t cap = 16;
    while (cap < 2 * (size_t)nv) {
        cap *= 2;
    }
    uint32_t *table = malloc(sizeof *table * cap);
    uint32_t *remap = malloc(sizeof *remap * ((size_t)nv + 1));
    out->positions = malloc(sizeof(float) * 3 * ((size_t)nv + 1));
    out->indices = malloc(sizeof(uint32_t) * 3 * ((size_t)nt + 1));
    if (!table || !remap || !out->positions || !out->indices) {
        free(table);
        free(remap);
        job__welded_mesh_release(out);
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the welding of %u vertices", nv);
    }
    memset(table, 0xFF, sizeof *table * cap);
    for (uint32_t v = 0; v < nv; ++v) {
        remap[v] = EMPTY; /* assigned on first use, so unused vertices are dropped */
    }
    for (size_t c = 0; c < 3 * (size_t)nt; ++c) {
        uint32_t v = idx[c];
        if (remap[v] == EMPTY) {
            const float *p = pos + 3 * (size_t)v;
            size_t slot = (size_t)hash_position(p) & (cap - 1);
            while (table[slot] != EMPTY &&
                   !same_position(out->positions + 3 * (size_t)table[slot], p)) {
                slot = (slot + 1) & (cap - 1);
            }
            if (table[slot] == EMPTY) {
                table[slot] = out->n_vertices;
                memcpy(out->positions + 3 * (size_t)out->n_vertices, p, sizeof(float) * 3);
                out->n_vertices += 1;
            }
            remap[v] = table[slot];
        }
        out->indices[c] = remap[v];
    }
    out->n_triangles = nt;
    free(table);
    free(remap);
    return BO_OK;
}

bo_status job__welded_mesh_normals(job__welded_mesh *w, bo_error *err) {
    free(w->normals);
    w->normals = malloc(sizeof(float) * 3 * ((size_t)w->n_vertices + 1));
    double *sum = calloc(3 * ((size_t)w->n_vertices + 1), sizeof(double));
    if (!w->normals || !sum) {
        free(sum);
        free(w->normals);
        w->normals = NULL;
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate %u vertex normals", w->n_vertices);
    }
    for (uint32_t t = 0; t < w->n_triangles; ++t) {
        const uint32_t *ix = w->indices + 3 * (size_t)t;
        double p[3][3];
        for (int c = 0; c < 3; ++c) {
            for (int k = 0; k < 3; ++k) {
                p[c][k] = (double)w->positions[3 * (size_t)ix[c] + (size_t)k];
            }
        }
        double e1[3] = {p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]};
        double e2[3] = {p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]};
        double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                       e1[0] * e2[1] - e1[1] * e2[0]};
        for (int c = 0; c < 3; ++c) {
            for (int k = 0; k < 3; ++k) {
                sum[3 * (size_t)ix[c] + (size_t)k] += n[k];
            }
        }
    }
    for (size_t v = 0; v < w->n_vertices; ++v) {
        const double *s = sum + 3 * v;
        double len = sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
        float *out = w->normals + 3 * v;
        if (len > 0.0 && isfinite(len)) {
            for (int k = 0; k < 3; ++k) {
                out[k] = (float)(s[k] / len);
            }
        } else {
            out[0] = 0.0f;
            out[1] = 1.0f;
            out[2] = 0.0f;
        }
    }
    free(sum);
    return BO_OK;
}
