/* Triangle meshes: float32 positions and uint32 vertex indices.
 *
 * A mesh owns copies of its arrays. Degenerate (zero-area) triangles are legal: BVHs
 * over them must still work. Non-finite coordinates and out-of-range indices are not. */
#ifndef CORE_MESH_H
#define CORE_MESH_H

#include <stdint.h>

#include "core/aabb.h"
#include "core/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct mesh mesh;

/* Copies `positions` (3 floats per vertex) and `indices` (3 per triangle).
 * Fails with BO_ERR_INVALID_ARG naming the vertex for a NaN or infinite coordinate,
 * or naming the triangle for an index >= n_vertices. A mesh may have no triangles. */
bo_status mesh_create(const float *positions, uint32_t n_vertices, const uint32_t *indices,
                      uint32_t n_triangles, mesh **out, bo_error *err);
void mesh_destroy(mesh *m);

uint32_t mesh_n_vertices(const mesh *m);
uint32_t mesh_n_triangles(const mesh *m);
/* Borrowed; valid while m lives. */
const float *mesh_positions(const mesh *m);
const uint32_t *mesh_indices(const mesh *m);

/* The three corners of triangle `tri_idx`. */
void mesh_triangle(const mesh *m, uint32_t tri_idx, float v0[3], float v1[3], float v2[3]);
/* The box of one triangle. */
aabb mesh_triangle_bounds(const mesh *m, uint32_t tri_idx);
/* The box of all triangles (empty box when there are none). */
aabb mesh_bounds(const mesh *m);
/* Fills boxes[n_triangles] with each triangle's box. */
void mesh_triangle_boxes(const mesh *m, aabb *boxes);
/* Number of triangles whose cross product is exactly zero (computed in double). */
uint32_t mesh_count_degenerate(const mesh *m);

#ifdef __cplusplus
}
#endif

#endif
