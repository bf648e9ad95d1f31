/* The end-point grid of the SAH-EP objective: building the summed-volume table of the
 * ray end points, and the measure's scales (the O(1) queries are inline in the
 * header). */
#include "optimize_endpoints_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static bool point_kept(const float *p, const aabb *clip) {
    if (!clip) {
        return true;
    }
    for (int a = 0; a < 3; ++a) {
        if (!(p[a] >= clip->min[a] && p[a] <= clip->max[a])) {
            return false;
        }
    }
    return true;
}

/* Checks every point and weight; returns the kept points' bounds, count and largest
 * weight. */
static bo_status scan_points(const bvh_end_points *pts, const aabb *clip, double lo[3],
                             double hi[3], uint32_t *n_kept, double *w_max, bo_error *err) {
    *n_kept = 0;
    *w_max = 0.0;
    for (int a = 0; a < 3; ++a) {
        lo[a] = (double)INFINITY;
        hi[a] = -(double)INFINITY;
    }
    for (uint32_t i = 0; i < pts->n; ++i) {
        const float *p = pts->xyz + 3 * (size_t)i;
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2])) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "end point %u is not finite (%g %g %g)", i,
                                (double)p[0], (double)p[1], (double)p[2]);
        }
        double w = pts->weight ? (double)pts->weight[i] : 1.0;
        if (!(w >= 0.0) || !isfinite(w)) {
            return bo_error_set(err, BO_ERR_INVALID_ARG,
                                "end point %u has weight %g (needs finite and >= 0)", i, w);
        }
        if (!point_kept(p, clip)) {
            continue;
        }
        ++*n_kept;
        *w_max = w > *w_max ? w : *w_max;
        for (int a = 0; a < 3; ++a) {
            lo[a] = (double)p[a] < lo[a] ? (double)p[a] : lo[a];
            hi[a] = (double)p[a] > hi[a] ? (double)p[a] : hi[a];
        }
    }
    return BO_OK;
}

/* Cells per axis: cubes of equal volume over the non-flat axes, about target of them
 * (in logarithms, so that extents of 1e-30 or 1e30 neither under- nor overflow). */
static void choose_resolution(const double ext[3], double target, uint32_t res[3]) {
    double log_volume = 0.0;
    int n_axes = 0;
    for (int a = 0; a < 3; ++a) {
        if (ext[a] > 0.0) {
            log_volume += log(ext[a]);
            ++n_axes;
        }
    }
    double log_edge = n_axes ? (log_volume - log(target)) / (double)n_axes : 0.0;
    for (int a = 0; a < 3; ++a) {
        res[a] = 1;
        if (ext[a] > 0.0) {
            /* Rounded, not ceiled: a cube of side 32 in 512 cells is 8 per axis even
             * when the logarithms land a hair off. */
            double r = floor(exp(log(ext[a]) - log_edge) + 0.5);
            res[a] = r >= (double)BVH__EP_MAX_RES ? BVH__EP_MAX_RES : r < 1.0 ? 1u : (uint32_t)r;
        }
    }
}

/* The table's prefix sums along each axis in turn. */
static void prefix_sums(bvh__ep_grid *g) {
    const size_t nx = g->res[0] + 1, ny = g->res[1] + 1, nz = g->res[2] + 1;
    int64_t *s = g->sat;
    for (size_t x = 0; x < nx; ++x) {
        for (size_t y = 0; y < ny; ++y) {
            for (size_t z = 1; z < nz; ++z) {
                s[x * g->stride_x + y * g->stride_y + z] +=
                    s[x * g->stride_x + y * g->stride_y + z - 1];
            }
        }
    }
    for (size_t x = 0; x < nx; ++x) {
        for (size_t y = 1; y < ny; ++y) {
            for (size_t z = 0; z < nz; ++z) {
                s[x * g->stride_x + y * g->stride_y + z] +=
                    s[x * g->stride_x + (y - 1) * g->stride_y + z];
            }
        }
    }
    for (size_t x = 1; x < nx; ++x) {
        for (size_t y = 0; y < ny; ++y) {
            for (size_t z = 0; z < nz; ++z) {
                s[x * g->stride_x + y * g->stride_y + z] +=
                    s[(x - 1) * g->stride_x + y * g->stride_y + z];
            }
        }
    }
}

bo_status bvh__ep_grid_build(bvh__ep_grid *g, const bvh_end_points *pts, const aabb *clip,
                             uint32_t max_cells, bo_error *err) {
    memset(g, 0, sizeof *g);
    if (!pts || pts->n == 0 || !pts->xyz) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "the sah-ep objective needs at least one ray end point");
    }
    uint32_t n_kept;
    double w_max, lo[3], hi[3];
    bo_status st = scan_points(pts, clip, lo, hi, &n_kept, &w_max, err);
    if (st != BO_OK) {
        return st;
    }
    double ext[3] = {0.0, 0.0, 0.0};
    for (int a = 0; a < 3; ++a) {
        g->lo[a] = n_kept ? lo[a] : 0.0;
        g->hi[a] = n_kept ? hi[a] : 0.0;
        ext[a] = g->hi[a] - g->lo[a];
    }
    double target = 2.0 * (double)n_kept;
    max_cells = max_cells < 1 ? 1 : max_cells;
    target = target < 1.0 ? 1.0 : target > (double)max_cells ? (double)max_cells : target;
    choose_resolution(ext, target, g->res);
    /* Rounding may overshoot the cap: take cells off the finest axis until it holds. */
    while ((uint64_t)g->res[0] * g->res[1] * g->res[2] > max_cells) {
        int a = g->res[0] >= g->res[1] && g->res[0] >= g->res[2] ? 0
                : g->res[1] >= g->res[2]                         ? 1
                                                                 : 2;
        --g->res[a];
    }
    for (int a = 0; a < 3; ++a) {
        g->inv[a] = ext[a] > 0.0 ? (double)g->res[a] / ext[a] : 0.0;
    }
    g->stride_y = g->res[2] + 1;
    g->stride_x = (g->res[1] + 1) * g->stride_y;
    g->sat = calloc((size_t)(g->res[0] + 1) * g->stride_x, sizeof(int64_t));
    if (!g->sat) {
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the end-point grid (%ux%ux%u)",
                            g->res[0], g->res[1], g->res[2]);
    }
    /* Without weights every point is one quantum, so counts are exact integers. */
    const double quanta_per_weight = pts->weight && w_max > 0.0 ? BVH__EP_QUANTA / w_max : 1.0;
    g->unit = pts->weight ? (w_max > 0.0 ? w_max / BVH__EP_QUANTA : 0.0) : 1.0;
    for (uint32_t i = 0; n_kept && i < pts->n; ++i) {
        const float *p = pts->xyz + 3 * (size_t)i;
        if (!point_kept(p, clip)) {
            continue;
        }
        int64_t q =
            pts->weight ? (int64_t)floor((double)pts->weight[i] * quanta_per_weight + 0.5) : 1;
        /* Cell c's quanta go to table entry c + 1: the prefix sums then give sat[x] =
         * quanta in cells < x. */
        size_t at = (size_t)(bvh__ep_cell(g, 0, (double)p[0]) + 1) * g->stride_x +
                    (size_t)(bvh__ep_cell(g, 1, (double)p[1]) + 1) * g->stride_y +
                    (size_t)(bvh__ep_cell(g, 2, (double)p[2]) + 1);
        g->sat[at] += q;
        g->total += q;
    }
    prefix_sums(g);
    bvh__ep_grid_set_share(g, 0.0, 1.0);
    return BO_OK;
}

void bvh__ep_grid_free(bvh__ep_grid *g) {
    free(g->sat);
    memset(g, 0, sizeof *g);
}

void bvh__ep_grid_set_share(bvh__ep_grid *g, double share, double root_area) {
    g->sa_scale = 1.0 - share;
    g->ep_full = g->total > 0 ? share * root_area / (double)g->total : 0.0;
    g->ep_half = 0.5 * g->ep_full;
}
