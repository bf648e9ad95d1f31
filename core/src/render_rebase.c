/* Moving a scene far from the origin next to it, for the float rays of raycast.h.
 *
 * Rays are float. A hit point 80,000 units from the origin rounds to within 4e-3 of
 * itself, more than POV-Ray's 1e-3 shadow tolerance, so shadow rays would start under
 * the surface and shadow it (POV-Ray works in double). Translating mesh, tree and rays by
 * one base point, an integer near the median vertex, puts the hit points near the
 * origin, where float resolves them. Vertices near the centre move exactly (the
 * difference of two nearby floats is a float); every coordinate is rounded by the same
 * monotonic rule, so boxes still contain their triangles. */
#include "bvh_internal.h"
#include "core/render.h"
#include "render_internal.h"

#include <math.h>
#include <stdlib.h>

/* Scenes whose centre is farther than this from the origin (on some axis) are moved. */
#define REBASE_MIN 1024.0

static float shift(float v, double b) {
    return (float)((double)v - b);
}

static int cmp_float(const void *a, const void *b) {
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* The median vertex coordinate on each axis, not the centre of the bounds: a huge box
 * around a small scene near the origin (a room's walls) must not move it away. */
bool render__rebase_point(const mesh *world, double base[3]) {
    uint32_t nv = mesh_n_vertices(world);
    base[0] = base[1] = base[2] = 0.0;
    float *c = malloc((nv > 0 ? nv : 1) * sizeof *c);
    if (c == NULL || nv == 0) {
        free(c);
        return false; /* moving is an accuracy gain only: without memory, stay put */
    }
    const float *p = mesh_positions(world);
    bool any = false;
    for (int k = 0; k < 3; ++k) {
        for (uint32_t i = 0; i < nv; ++i) {
            c[i] = p[3 * (size_t)i + (size_t)k];
        }
        qsort(c, nv, sizeof *c, cmp_float);
        double m = (double)c[nv / 2];
        base[k] = isfinite(m) && fabs(m) > REBASE_MIN ? rint(m) : 0.0;
        any = any || base[k] != 0.0;
    }
    free(c);
    return any;
}

bo_status render__rebase(const bvh_tree *tree, const mesh *world, const double base[3],
                         bvh_tree **tree_out, mesh **mesh_out, bo_error *err) {
    *tree_out = NULL;
    *mesh_out = NULL;
    uint32_t nv = mesh_n_vertices(world);
    float *pos = malloc((nv > 0 ? nv : 1) * 3 * sizeof *pos);
    if (pos == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory moving %u vertices", nv);
    }
    const float *p = mesh_positions(world);
    for (size_t i = 0; i < (size_t)nv * 3; ++i) {
        pos[i] = shift(p[i], base[i % 3]);
    }
    bo_status st =
        mesh_create(pos, nv, mesh_indices(world), mesh_n_triangles(world), mesh_out, err);
    free(pos);
    if (st == BO_OK) {
        st = bvh_clone(tree, tree_out, err);
    }
    if (st != BO_OK) {
        mesh_destroy(*mesh_out);
        *mesh_out = NULL;
        return st;
    }
    bvh_tree *t = *tree_out;
    for (uint32_t n = 0; n < t->n_nodes; ++n) {
        for (int k = 0; k < 3; ++k) {
            t->nodes[n].box.min[k] = shift(t->nodes[n].box.min[k], base[k]);
            t->nodes[n].box.max[k] = shift(t->nodes[n].box.max[k], base[k]);
        }
    }
    for (uint32_t i = 0; i < t->n_prims; ++i) {
        for (int k = 0; k < 3; ++k) {
            t->prim_boxes[i].min[k] = shift(t->prim_boxes[i].min[k], base[k]);
            t->prim_boxes[i].max[k] = shift(t->prim_boxes[i].max[k], base[k]);
        }
    }
    return BO_OK;
}
