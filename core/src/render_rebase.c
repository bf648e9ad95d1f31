/* Moving a scene far from the origin next to it, for the float rays of raycast.h.
 *
 * Rays are float. A hit point 80,000 units from the origin rounds to within 4e-3 of
 * itself, more than POV-Ray's 1e-3 shadow tolerance, so shadow rays would start under
 * the surface and shadow it (POV-Ray works in double). Translating mesh, tree and rays by
 * one base point, an integer near the median vertex, puts the hit points near the
 * origin, where float resolves them. Vertices near the centre move exactly (the
 * difference of two nearby floats is a float); every coordinate is rounded by the same
 * monotonic rule, so boxes still contain their triangles. The move is applied while
 * copying into the render's own arrays (render__rebase_corners here, and
 * ray__bvh_create_moved for the flattened tree), never to copies of the mesh and tree. */
#include "core/render.h"
#include "render_internal.h"

#include <math.h>
#include <stdlib.h>

/* Scenes whose centre is farther than this from the origin (on some axis) are moved. */
#define REBASE_MIN 1024.0

static float shift(float v, double b) {
    return (float)((double)v - b);
}

static void swap_float(float *a, float *b) {
    float t = *a;
    *a = *b;
    *b = t;
}

/* The k-th smallest of c[0, n) (k < n; finite values), by quickselect with a
 * median-of-three pivot and a three-way partition (runs of equal values end it): the
 * value a full sort would put at c[k], in O(n) expected time instead of O(n log n).
 * Reorders c. */
static float select_kth(float *c, uint32_t n, uint32_t k) {
    uint32_t lo = 0, hi = n; /* the answer lies in c[lo, hi) */
    while (hi - lo > 1) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (c[mid] < c[lo]) {
            swap_float(&c[mid], &c[lo]);
        }
        if (c[hi - 1] < c[lo]) {
            swap_float(&c[hi - 1], &c[lo]);
        }
        if (c[hi - 1] < c[mid]) {
            swap_float(&c[hi - 1], &c[mid]);
        }
        float pivot = c[mid];
        /* c[lo, lt) < pivot, c[lt, i) == pivot, c[gt, hi) > pivot. */
        uint32_t lt = lo, i = lo, gt = hi;
        while (i < gt) {
            if (c[i] < pivot) {
                swap_float(&c[lt++], &c[i++]);
            } else if (c[i] > pivot) {
                swap_float(&c[i], &c[--gt]);
            } else {
                ++i;
            }
        }
        if (k < lt) {
            hi = lt;
        } else if (k >= gt) {
            lo = gt;
        } else {
            return pivot;
        }
    }
    return c[lo];
}

/* The median vertex coordinate on each axis, not the centre of the bounds: a huge box
 * around a small scene near the origin (a room's walls) must not move it away. */
bool render__rebase_point(const mesh *world, double base[3]) {
    uint32_t nv = mesh_n_vertices(world);
    base[0] = base[1] = base[2] = 0.0;
    const float *p = mesh_positions(world);
    /* Most scenes lie within REBASE_MIN of the origin on every axis, and then so does
     * every median: one pass over the coordinates answers without the copy and the
     * selections. */
    bool near = true;
    for (size_t i = 0; i < 3 * (size_t)nv; ++i) {
        near &= fabsf(p[i]) <= (float)REBASE_MIN;
    }
    if (near) {
        return false;
    }
    float *c = malloc((nv > 0 ? nv : 1) * sizeof *c);
    if (c == NULL || nv == 0) {
        free(c);
        return false; /* moving is an accuracy gain only: without memory, stay put */
    }
    bool any = false;
    for (int k = 0; k < 3; ++k) {
        for (uint32_t i = 0; i < nv; ++i) {
            c[i] = p[3 * (size_t)i + (size_t)k];
        }
        double m = (double)select_kth(c, nv, nv / 2);
        base[k] = isfinite(m) && fabs(m) > REBASE_MIN ? rint(m) : 0.0;
        any = any || base[k] != 0.0;
    }
    free(c);
    return any;
}

void render__rebase_corners(float v[9], const double base[3]) {
    for (size_t c = 0; c < 9; ++c) {
        v[c] = shift(v[c], base[c % 3]);
    }
}
