/* Welding a mesh's vertices and computing area-weighted vertex normals, for writing
 * scenes: the mesh importer makes one vertex per face corner, so a corner's neighbours
 * are only found by position. Private to the jobs module. */
#ifndef JOBS_MESH_WELD_H
#define JOBS_MESH_WELD_H

#include "core/mesh.h"
#include "core/status.h"

#include <stdint.h>

typedef struct job__welded_mesh {
    float *positions; /* 3 * n_vertices: each distinct position of the mesh once */
    uint32_t n_vertices;
    uint32_t *indices; /* 3 * n_triangles, into positions; triangles in the mesh's order */
    uint32_t n_triangles;
    float *normals; /* 3 * n_vertices after job__welded_mesh_normals, else NULL */
} job__welded_mesh;

/* Merges vertices whose positions compare equal (so -0 and +0 merge; the first
 * vertex's bits are kept), in order of first use. Every triangle keeps its corners'
 * values exactly and its place. On failure (BO_ERR_NOMEM) *out is zeroed. */
bo_status job__mesh_weld(const mesh *m, job__welded_mesh *out /* out */, bo_error *err);

/* Fills w->normals: at each vertex the sum of the (unnormalised, hence area-weighted)
 * cross products (p1 - p0) x (p2 - p0) of the triangles using it, in double, normalised
 * and rounded to float. A vertex whose sum vanishes (only degenerate triangles, or
 * opposite windings cancelling) gets <0, 1, 0>. BO_ERR_NOMEM. */
bo_status job__welded_mesh_normals(job__welded_mesh *w, bo_error *err);

/* Frees the arrays and zeroes w. NULL-safe. */
void job__welded_mesh_release(job__welded_mesh *w);

#endif
