/* Generator meshes: growable arrays, shapes, splitmix64. */
#include "pov_gen_mesh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

void pov__rng_seed(pov__rng *r, uint64_t seed) {
    r->state = seed;
}

static uint64_t rng_next(pov__rng *r) {
    uint64_t z = (r->state += 0x9E3779B97F4A7C15u);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    return z ^ (z >> 31);
}

double pov__rng_unit(pov__rng *r) {
    return (double)(rng_next(r) >> 11) * 0x1.0p-53;
}

double pov__rng_range(pov__rng *r, double lo, double hi) {
    return lo + (hi - lo) * pov__rng_unit(r);
}

void pov__rng_direction(pov__rng *r, double out[3]) {
    double len2 = 0.0;
    do {
        for (int k = 0; k < 3; ++k) {
            out[k] = pov__rng_range(r, -1.0, 1.0);
        }
        len2 = out[0] * out[0] + out[1] * out[1] + out[2] * out[2];
    } while (len2 > 1.0 || len2 < 1e-6);
    double len = sqrt(len2);
    for (int k = 0; k < 3; ++k) {
        out[k] /= len;
    }
}

void pov__gen_mesh_init(pov__gen_mesh *m) {
    memset(m, 0, sizeof *m);
}

void pov__gen_mesh_release(pov__gen_mesh *m) {
    if (!m) {
        return;
    }
    free(m->positions);
    free(m->indices);
    pov__gen_mesh_init(m);
}

/* arr grown to hold item n (capacity *cap, in items of per_item bytes), or NULL when
 * that fails (arr is then unchanged and still the caller's). */
static void *grow(void *arr, uint32_t *cap, uint32_t n, size_t per_item) {
    if (n < *cap) {
        return arr;
    }
    if (*cap >= UINT32_MAX / 2) {
        return NULL;
    }
    uint32_t new_cap = *cap ? *cap * 2 : 1024;
    void *p = realloc(arr, per_item * new_cap);
    if (p) {
        *cap = new_cap;
    }
    return p;
}

uint32_t pov__gen_vertex(pov__gen_mesh *m, double x, double y, double z) {
    float *pos =
        m->failed ? NULL : grow(m->positions, &m->cap_vertices, m->n_vertices, 3 * sizeof(float));
    if (!pos) {
        m->failed = true;
        return 0;
    }
    m->positions = pos;
    float *p = pos + 3 * (size_t)m->n_vertices;
    p[0] = (float)x;
    p[1] = (float)y;
    p[2] = (float)z;
    return m->n_vertices++;
}

void pov__gen_triangle(pov__gen_mesh *m, uint32_t a, uint32_t b, uint32_t c) {
    uint32_t *idx = m->failed
                        ? NULL
                        : grow(m->indices, &m->cap_triangles, m->n_triangles, 3 * sizeof(uint32_t));
    if (!idx) {
        m->failed = true;
        return;
    }
    m->indices = idx;
    uint32_t *t = idx + 3 * (size_t)m->n_triangles++;
    t[0] = a;
    t[1] = b;
    t[2] = c;
}

void pov__gen_quad(pov__gen_mesh *m, uint32_t a, uint32_t b, uint32_t c, uint32_t d) {
    pov__gen_triangle(m, a, b, c);
    pov__gen_triangle(m, a, c, d);
}

void pov__gen_box(pov__gen_mesh *m, const double lo[3], const double hi[3]) {
    uint32_t v[8];
    for (int i = 0; i < 8; ++i) {
        v[i] = pov__gen_vertex(m, (i & 1) ? hi[0] : lo[0], (i & 2) ? hi[1] : lo[1],
                               (i & 4) ? hi[2] : lo[2]);
    }
    /* Corner i has bit 0 = x, bit 1 = y, bit 2 = z. */
    pov__gen_quad(m, v[0], v[1], v[3], v[2]); /* z = lo */
    pov__gen_quad(m, v[4], v[6], v[7], v[5]); /* z = hi */
    pov__gen_quad(m, v[0], v[2], v[6], v[4]); /* x = lo */
    pov__gen_quad(m, v[1], v[5], v[7], v[3]); /* x = hi */
    pov__gen_quad(m, v[0], v[4], v[5], v[1]); /* y = lo */
    pov__gen_quad(m, v[2], v[3], v[7], v[6]); /* y = hi */
}

void pov__gen_sphere(pov__gen_mesh *m, const double centre[3], double radius, double bump,
                     double phase, uint32_t segments) {
    uint32_t s = segments;
    uint32_t top = pov__gen_vertex(m, centre[0], centre[1] + radius, centre[2]);
    uint32_t first = m->n_vertices; /* rows 1 .. s-1, s vertices each */
    for (uint32_t row = 1; row < s; ++row) {
        double theta = PI * row / s;
        for (uint32_t col = 0; col < s; ++col) {
            double phi = 2.0 * PI * col / s;
            double r = radius * (1.0 + bump * sin(5.0 * theta + phase) * sin(4.0 * phi));
            (void)pov__gen_vertex(m, centre[0] + r * sin(theta) * cos(phi),
                                  centre[1] + r * cos(theta),
                                  centre[2] + r * sin(theta) * sin(phi));
        }
    }
    uint32_t bottom = pov__gen_vertex(m, centre[0], centre[1] - radius, centre[2]);
    for (uint32_t col = 0; col < s; ++col) {
        uint32_t next = (col + 1) % s;
        pov__gen_triangle(m, top, first + next, first + col);
        uint32_t last = first + (s - 2) * s;
        pov__gen_triangle(m, bottom, last + col, last + next);
        for (uint32_t row = 0; row + 2 < s; ++row) {
            uint32_t a = first + row * s;
            uint32_t b = a + s;
            pov__gen_quad(m, a + col, a + next, b + next, b + col);
        }
    }
}

pov__mesh2 pov__gen_mesh2(const pov__gen_mesh *m) {
    pov__mesh2 out = {m->positions, m->n_vertices, m->indices, m->n_triangles, NULL};
    return out;
}
