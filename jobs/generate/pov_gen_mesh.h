/* Building blocks of the scene generators (pov_generate.c): a growable float32 triangle
 * mesh with shapes (quads, boxes, bumpy spheres) and a seeded random number generator.
 * Private to the jobs module. */
#ifndef JOBS_POV_GEN_MESH_H
#define JOBS_POV_GEN_MESH_H

#include "pov_write.h"

#include <stdbool.h>
#include <stdint.h>

typedef struct pov__gen_mesh {
    float *positions; /* 3 * n_vertices */
    uint32_t n_vertices, cap_vertices;
    uint32_t *indices; /* 3 * n_triangles */
    uint32_t n_triangles, cap_triangles;
    bool failed; /* an allocation failed; everything added since was dropped */
} pov__gen_mesh;

/* splitmix64: the same seed gives the same sequence on every platform. */
typedef struct pov__rng {
    uint64_t state;
} pov__rng;

void pov__rng_seed(pov__rng *r, uint64_t seed);
/* Uniform in [0, 1), 53 random bits. */
double pov__rng_unit(pov__rng *r);
/* Uniform in [lo, hi). */
double pov__rng_range(pov__rng *r, double lo, double hi);
/* A random unit vector, uniform on the sphere (rejection sampling). */
void pov__rng_direction(pov__rng *r, double out[3]);

/* Zeroes m (an empty mesh). */
void pov__gen_mesh_init(pov__gen_mesh *m);
/* Frees and zeroes m. NULL-safe. */
void pov__gen_mesh_release(pov__gen_mesh *m);

/* Appends a vertex (rounded to float) and returns its index. */
uint32_t pov__gen_vertex(pov__gen_mesh *m, double x, double y, double z);
void pov__gen_triangle(pov__gen_mesh *m, uint32_t a, uint32_t b, uint32_t c);
/* Two triangles a b c, a c d. */
void pov__gen_quad(pov__gen_mesh *m, uint32_t a, uint32_t b, uint32_t c, uint32_t d);
/* An axis-aligned box: 8 vertices, 12 triangles. */
void pov__gen_box(pov__gen_mesh *m, const double lo[3], const double hi[3]);
/* A latitude-longitude sphere of `segments` (>= 3) columns and rows around `centre`,
 * its radius 1 + bump * sin(5 theta + phase) * sin(4 phi): 2 * segments * (segments - 1)
 * triangles. */
void pov__gen_sphere(pov__gen_mesh *m, const double centre[3], double radius, double bump,
                     double phase, uint32_t segments);

/* The mesh as writer input (borrowed from m). */
pov__mesh2 pov__gen_mesh2(const pov__gen_mesh *m);

#endif
