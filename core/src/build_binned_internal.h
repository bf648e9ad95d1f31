/* The binned SAH builder's state and vector helpers, shared by its one-thread split
 * (build_binned.c) and its team split (build_binned_team.c). Private to core. */
#ifndef CORE_BUILD_BINNED_INTERNAL_H
#define CORE_BUILD_BINNED_INTERNAL_H

#include "build_internal.h"
#include "simd_internal.h"

#include <stdbool.h>

#define BVH__BINNED_MAX_BINS 256

typedef struct bvh__bin {
    bo_v4 lo, hi;
} bvh__bin;

/* One thread's scratch; its last fields are its part of a team split, read by the
 * other threads after a barrier. */
typedef struct bvh__binned_worker {
    bvh__bin bins[2][3][BVH__BINNED_MAX_BINS];
    uint32_t counts[2][3][BVH__BINNED_MAX_BINS];
    double right_area[BVH__BINNED_MAX_BINS];
    uint32_t right_count[BVH__BINNED_MAX_BINS];
    float *centroids; /* object-median scratch, allocated on first use */
    uint32_t *slot_idx;
    uint32_t n_left; /* team partition: left records in this thread's slice */
    bo_v4 lmin, lmax, rmin, rmax;
} bvh__binned_worker;

typedef struct bvh__binned_ctx {
    bvh_tree *tree; /* the nodes: a node's box holds its centroid bounds until refit */
    aabb *boxes;    /* by slot while building: tree->prim_boxes */
    uint32_t *ids;  /* by slot: tree->prim_idx */
    uint32_t n_refs;
    uint32_t n_bins;
    bvh__binned_worker *workers; /* one per thread */
    /* Team partition scratch (NULL on one thread): */
    uint8_t *left;     /* by slot: the record goes left */
    aabb *moved_boxes; /* the right part's records, by slot - mid */
    uint32_t *moved_ids;
    uint32_t *front_right; /* the right records left of mid, by rank */
    uint32_t *back_left;   /* the left records right of mid, by rank from the end */
    uint32_t team_mid;     /* a split thread 0 computed alone */
} bvh__binned_ctx;

/* The best boundary found by the sweep over the bins. */
typedef struct bvh__binned_best {
    double cost;
    int axis; /* -1: none found */
    uint32_t bin, balance;
} bvh__binned_best;

/* How a node is binned: computed from its centroid bounds alone. */
typedef struct bvh__binned_plan {
    uint32_t nb;
    int use_float;
    float cmin[3];
    float scale_f[3];
    double scale[3];
} bvh__binned_plan;

/* ---- Four-lane helpers beyond simd_internal.h. ---- */

#if defined(__SSE2__)
/* Lanes 0-2: the box's min and max (lane 3 holds a neighbouring bound, never read). */
static inline void bvh__box_load(const aabb *b, bo_v4 *lo, bo_v4 *hi) {
    const float *f = (const float *)(const void *)b;
    *lo = _mm_loadu_ps(f);                               /* min0 min1 min2 max0 */
    __m128 t = _mm_loadu_ps(f + 2);                      /* min2 max0 max1 max2 */
    *hi = _mm_shuffle_ps(t, t, _MM_SHUFFLE(0, 3, 2, 1)); /* max0 max1 max2 min2 */
}

/* 0.5 lo + 0.5 hi per lane: bvh__ref_centroid's arithmetic. */
static inline bo_v4 bvh__v4_centroid(bo_v4 lo, bo_v4 hi) {
    __m128 half = _mm_set1_ps(0.5f);
    return _mm_add_ps(_mm_mul_ps(lo, half), _mm_mul_ps(hi, half));
}

/* Whether (c - cmin) * scale < split on `axis`, in float. */
static inline int bvh__v4_below(bo_v4 c, bo_v4 cmin, bo_v4 scale, bo_v4 split, int axis) {
    __m128 k = _mm_mul_ps(_mm_sub_ps(c, cmin), scale);
    return (_mm_movemask_ps(_mm_cmplt_ps(k, split)) >> axis) & 1;
}

/* half_area() of lanes 0-2, the same double arithmetic in the same order. */
static inline double bvh__v4_half_area(bo_v4 lo, bo_v4 hi) {
    __m128d d01 = _mm_sub_pd(_mm_cvtps_pd(hi), _mm_cvtps_pd(lo)); /* dx dy */
    __m128d d2 = _mm_sub_pd(_mm_cvtps_pd(_mm_movehl_ps(hi, hi)),
                            _mm_cvtps_pd(_mm_movehl_ps(lo, lo))); /* dz */
    __m128d p = _mm_mul_pd(d01, _mm_shuffle_pd(d01, d2, 1));      /* dx*dy dy*dz */
    double s = _mm_cvtsd_f64(_mm_add_sd(p, _mm_unpackhi_pd(p, p)));
    return s + _mm_cvtsd_f64(_mm_mul_sd(d2, d01));
}

static inline void bvh__v4_store3(float out[3], bo_v4 v) {
    float t[4];
    _mm_storeu_ps(t, v);
    out[0] = t[0];
    out[1] = t[1];
    out[2] = t[2];
}
#else
static inline void bvh__box_load(const aabb *b, bo_v4 *lo, bo_v4 *hi) {
    *lo = bo_v4_load3(b->min);
    *hi = bo_v4_load3(b->max);
}

static inline bo_v4 bvh__v4_centroid(bo_v4 lo, bo_v4 hi) {
    bo_v4 c;
    for (int k = 0; k < 4; ++k) {
        c.v[k] = 0.5f * lo.v[k] + 0.5f * hi.v[k];
    }
    return c;
}

static inline int bvh__v4_below(bo_v4 c, bo_v4 cmin, bo_v4 scale, bo_v4 split, int axis) {
    return (c.v[axis] - cmin.v[axis]) * scale.v[axis] < split.v[axis];
}

static inline double bvh__v4_half_area(bo_v4 lo, bo_v4 hi) {
    double dx = (double)hi.v[0] - (double)lo.v[0], dy = (double)hi.v[1] - (double)lo.v[1];
    double dz = (double)hi.v[2] - (double)lo.v[2];
    return dx * dy + dy * dz + dz * dx;
}

static inline void bvh__v4_store3(float out[3], bo_v4 v) {
    out[0] = v.v[0];
    out[1] = v.v[1];
    out[2] = v.v[2];
}
#endif

static inline float bvh__box_centroid(const aabb *b, int axis) {
    return 0.5f * b->min[axis] + 0.5f * b->max[axis];
}

static inline uint32_t bvh__bin_of(float c, float cmin, double scale, uint32_t n_bins) {
    double k = ((double)c - (double)cmin) * scale;
    uint32_t b = k <= 0.0 ? 0u : (uint32_t)k;
    return b >= n_bins ? n_bins - 1 : b;
}

/* The partition's test, shared by both splits, with the plan's values copied in (a
 * pointer to them would be reloaded after every store to the id array). Float bin
 * indices: bin_of_f(c) < split_bin exactly when the unclamped (c - cmin) * scale <
 * split_bin. */
typedef struct bvh__binned_cut {
    bo_v4 vcmin, vscale, vsplit;
    double scale;
    float cmin;
    int use_float, axis;
    uint32_t split_bin, nb;
} bvh__binned_cut;

static inline bvh__binned_cut bvh__binned_cut_make(const bvh__binned_plan *plan, int axis,
                                                   uint32_t split_bin) {
    bvh__binned_cut c;
    c.vcmin = bo_v4_set3(plan->cmin[0], plan->cmin[1], plan->cmin[2]);
    c.vscale = bo_v4_set3(plan->scale_f[0], plan->scale_f[1], plan->scale_f[2]);
    c.vsplit = bo_v4_splat((float)split_bin);
    c.scale = plan->scale[axis];
    c.cmin = plan->cmin[axis];
    c.use_float = plan->use_float;
    c.axis = axis;
    c.split_bin = split_bin;
    c.nb = plan->nb;
    return c;
}

/* Whether the record with box b and centroid c goes left. */
static inline int bvh__binned_goes_left(const bvh__binned_cut *cut, const aabb *b, bo_v4 c) {
    if (cut->use_float) {
        return bvh__v4_below(c, cut->vcmin, cut->vscale, cut->vsplit, cut->axis);
    }
    return bvh__bin_of(bvh__box_centroid(b, cut->axis), cut->cmin, cut->scale, cut->nb) <
           cut->split_bin;
}

/* ---- Shared steps (build_binned.c). ---- */

/* Writes a node's centroid bounds where its split will read them. */
void bvh__binned_stash(bvh__binned_ctx *ctx, uint32_t node, const float cmin[3],
                       const float cmax[3]);

/* The plan for a node of n primitives with centroid extents ext (all > 0 on some axis). */
void bvh__binned_plan_make(const bvh__binned_ctx *ctx, uint32_t n, const float cmin[3],
                           const double ext[3], bvh__binned_plan *plan /* out */);

/* Clears w's bins and bins slots [begin, end) into its set 0. */
void bvh__binned_bin(const bvh__binned_ctx *ctx, bvh__binned_worker *w, uint32_t begin,
                     uint32_t end, const bvh__binned_plan *plan);

/* The SAH sweep over w's bin set `set` for a node of n primitives. */
bvh__binned_best bvh__binned_sweep(bvh__binned_worker *w, int set, uint32_t n,
                                   const bvh__binned_plan *plan);

/* The object-median fallback of task t on `axis`, with both children's bounds stashed;
 * returns the split. */
uint32_t bvh__binned_median(bvh__binned_ctx *ctx, bvh__binned_worker *w, const bvh__task *t,
                            int axis);

/* The split of t by every thread of team together (bvh__builder_ops.split_team).
 * Defined in build_binned_team.c. */
uint32_t bvh__binned_split_team(void *vctx, bvh__team *team, uint32_t thread, const bvh__task *t);

#endif
