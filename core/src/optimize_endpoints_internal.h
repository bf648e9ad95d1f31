/* The end-point measure of the SAH-EP objective (optimize.h, bvh_objective): the
 * summed weight of ray end points inside a box, in O(1) from a summed-volume table over
 * a grid on the points' bounding box, and the blended measure m built on it.
 *
 * Counting contract: a box counts every point of every cell it touches (its bounds are
 * rounded outwards to whole cells), so the count is never below the true one, equals
 * it for boxes made of whole cells, and never shrinks when the box grows
 * (A inside B => count(A) <= count(B)). The weights are summed as integers (quanta) so
 * that the table's inclusion-exclusion is exact and that monotonicity holds bit for
 * bit, which the optimizer's branch-and-bound bounds rely on. */
#ifndef CORE_OPTIMIZE_ENDPOINTS_INTERNAL_H
#define CORE_OPTIMIZE_ENDPOINTS_INTERNAL_H

#include "optimize_internal.h"

#include <stdint.h>

/* At most this many cells, and this many per axis: the table (8 bytes a cell) then
 * stays near 2 MB, within the L2/L3 reach of the search's lookups. */
#define BVH__EP_MAX_RES   64u
#define BVH__EP_MAX_CELLS (BVH__EP_MAX_RES * BVH__EP_MAX_RES * BVH__EP_MAX_RES)
/* Quanta of the largest weight when weights are given (20 bits: 2^32 points of it
 * still sum exactly in an int64 and in a double). */
#define BVH__EP_QUANTA 1048576.0

struct bvh__ep_grid {
    int64_t *sat; /* (res+1) per axis; sat[x][y][z] = quanta in cells < x, < y, < z */
    uint32_t res[3];
    uint32_t stride_x, stride_y; /* of sat; z is contiguous */
    double lo[3], hi[3];         /* the kept points' bounding box */
    double inv[3];               /* cells per unit; 0 on a flat axis (one cell) */
    int64_t total;               /* quanta of all kept points */
    double unit;                 /* weight of one quantum */
    /* The measure in area units: m'(B) = sa_scale * SA(B) + ep_full * quanta(B), i.e.
     * SA(root) * m(B); ep_half = ep_full / 2 for the search's half areas. With w = 0,
     * sa_scale = 1 and ep_full = 0, so m' is the area bit for bit. */
    double sa_scale, ep_full, ep_half;
};

/* Builds g from the points inside clip (NULL: all), on at most max_cells cells (at
 * most BVH__EP_MAX_RES per axis; about two points a cell, fewer for few points). The
 * measure is set to the area (w = 0) until bvh__ep_grid_set_share. BO_ERR_INVALID_ARG
 * for no points, a non-finite coordinate or a negative or non-finite weight (which
 * names the point); BO_ERR_NOMEM. On failure g holds nothing (free is still safe). */
bo_status bvh__ep_grid_build(bvh__ep_grid *g, const bvh_end_points *pts, const aabb *clip,
                             uint32_t max_cells, bo_error *err);
void bvh__ep_grid_free(bvh__ep_grid *g);
/* Sets m(B) = (1 - share) * SA(B) / SA(root) + share * E(B) / E_total, held in area
 * units (times root_area). With no kept points, E contributes nothing. */
void bvh__ep_grid_set_share(bvh__ep_grid *g, double share, double root_area);

/* The cell of coordinate v on axis a, clamped to the grid (NaN: 0). Non-decreasing in
 * v, which makes the rounded-out counts monotone. */
static inline uint32_t bvh__ep_cell(const bvh__ep_grid *g, int a, double v) {
    double t = (v - g->lo[a]) * g->inv[a];
    double last = (double)(g->res[a] - 1);
    if (!(t > 0.0)) {
        return 0;
    }
    return t < last ? (uint32_t)t : g->res[a] - 1;
}

/* Quanta of the points in the cells box b touches (0 for an empty box or one outside
 * the grid). */
static inline int64_t bvh__ep_quanta(const bvh__ep_grid *g, const aabb *b) {
    uint32_t c0[3], c1[3];
    for (int a = 0; a < 3; ++a) {
        double mn = (double)b->min[a], mx = (double)b->max[a];
        if (mn > mx || mx < g->lo[a] || mn > g->hi[a]) {
            return 0;
        }
        c0[a] = bvh__ep_cell(g, a, mn);
        /* A NaN max counts to the last cell: never below the true count. */
        c1[a] = (mx == mx ? bvh__ep_cell(g, a, mx) : g->res[a] - 1) + 1;
    }
    const int64_t *s = g->sat;
    const size_t sx = g->stride_x, sy = g->stride_y;
    const size_t x0 = c0[0] * sx, x1 = c1[0] * sx, y0 = c0[1] * sy, y1 = c1[1] * sy;
    const size_t z0 = c0[2], z1 = c1[2];
    return s[x1 + y1 + z1] - s[x0 + y1 + z1] - s[x1 + y0 + z1] - s[x1 + y1 + z0] + s[x0 + y0 + z1] +
           s[x0 + y1 + z0] + s[x1 + y0 + z0] - s[x0 + y0 + z0];
}

/* E(B) in the caller's weight units. */
static inline double bvh__ep_weight(const bvh__ep_grid *g, const aabb *b) {
    return (double)bvh__ep_quanta(g, b) * g->unit;
}

/* m'(B) = SA(root) * m(B), in area units. */
static inline double bvh__ep_measure(const bvh__ep_grid *g, const aabb *b) {
    return g->sa_scale * bvh__box_area(b) + g->ep_full * (double)bvh__ep_quanta(g, b);
}

/* m'(B) / 2 from B's half area (the search's unit). */
static inline double bvh__ep_half_measure(const bvh__ep_grid *g, const aabb *b, double half_area) {
    return g->sa_scale * half_area + g->ep_half * (double)bvh__ep_quanta(g, b);
}

/* The measure the objective ranks boxes by: m' with a grid, the area without (one
 * branch, taken the same way all run long). */
static inline double bvh__objective_measure(const bvh__ep_grid *ep, const aabb *b) {
    return ep ? bvh__ep_measure(ep, b) : bvh__box_area(b);
}

#endif
