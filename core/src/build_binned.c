/* Binned SAH builder: centroids binned along each axis, the best of the bin boundaries
 * by the SAH, object median when the centroids coincide.
 *
 * Works in place on the tree's own arrays: while it builds, slot s of tree->prim_boxes
 * holds the box of primitive tree->prim_idx[s], and each split partitions both arrays,
 * so every pass reads memory in order and no copy of the boxes is made (on the shared
 * build machines a first touch of a page costs 10-20 us: a 28-byte record per
 * primitive cost more than all of the binning). The tree's boxes are refitted from that
 * slot order at the end; bvh_build then puts prim_boxes back in id order.
 *
 * Small nodes use as many bins as they have primitives (at most n_bins): clearing and
 * sweeping 3 x 32 bins for a 3-primitive node was most of the build time. The sweeps
 * skip empty bins: a boundary after an empty bin splits the primitives exactly as the
 * boundary before it, with the same cost and balance, so it can never be chosen over
 * it (a candidate must be strictly better to replace the best). */
#include "build_internal.h"
#include "simd_internal.h"

#include <float.h>
#include <stdlib.h>

#define MAX_BINS 256

/* Nodes with at least this many primitives bin into two sets of bins, even and odd
 * records apart, so that consecutive records in one bin do not wait on each other's
 * stores; smaller ones into one set, whose clearing and merging cost less. */
#define TWO_SETS_MIN 64u

typedef struct bin {
    bo_v4 lo, hi;
} bin;

/* Centroid bounds of a pending child range, computed while partitioning its parent. */
typedef struct child_bounds {
    uint32_t begin, end;
    float cmin[3], cmax[3];
} child_bounds;

/* Pending children are consumed in the driver's depth-first order (left first), so a
 * stack serves; an entry that is not on top when its range comes up is simply
 * recomputed. */
#define CHILD_STACK_MAX (2u * (BVH__BUILD_MAX_DEPTH + 64u))

typedef struct binned_ctx {
    aabb *boxes;      /* by slot while building: tree->prim_boxes */
    uint32_t *ids;    /* by slot: tree->prim_idx */
    float *centroids; /* scratch for the object-median fallback, by slot */
    uint32_t *slot_idx;
    uint32_t n_refs;
    uint32_t n_bins;
    bin bins[2][3][MAX_BINS];
    uint32_t counts[2][3][MAX_BINS];
    double right_area[MAX_BINS];
    uint32_t right_count[MAX_BINS];
    child_bounds pending[CHILD_STACK_MAX];
    uint32_t n_pending;
} binned_ctx;

/* ---- Four-lane helpers this file needs beyond simd_internal.h. ---- */

#if defined(__SSE2__)
/* Lanes 0-2: the box's min and max (lane 3 holds a neighbouring bound, never read). */
static inline void box_load(const aabb *b, bo_v4 *lo, bo_v4 *hi) {
    const float *f = (const float *)(const void *)b;
    *lo = _mm_loadu_ps(f);                               /* min0 min1 min2 max0 */
    __m128 t = _mm_loadu_ps(f + 2);                      /* min2 max0 max1 max2 */
    *hi = _mm_shuffle_ps(t, t, _MM_SHUFFLE(0, 3, 2, 1)); /* max0 max1 max2 min2 */
}

/* 0.5 lo + 0.5 hi per lane: bvh__ref_centroid's arithmetic. */
static inline bo_v4 v4_centroid(bo_v4 lo, bo_v4 hi) {
    __m128 half = _mm_set1_ps(0.5f);
    return _mm_add_ps(_mm_mul_ps(lo, half), _mm_mul_ps(hi, half));
}

/* Whether (c - cmin) * scale < split on `axis`, in float. */
static inline int v4_below(bo_v4 c, bo_v4 cmin, bo_v4 scale, bo_v4 split, int axis) {
    __m128 k = _mm_mul_ps(_mm_sub_ps(c, cmin), scale);
    return (_mm_movemask_ps(_mm_cmplt_ps(k, split)) >> axis) & 1;
}

/* half_area() of lanes 0-2, the same double arithmetic in the same order. */
static inline double v4_half_area(bo_v4 lo, bo_v4 hi) {
    __m128d d01 = _mm_sub_pd(_mm_cvtps_pd(hi), _mm_cvtps_pd(lo)); /* dx dy */
    __m128d d2 = _mm_sub_pd(_mm_cvtps_pd(_mm_movehl_ps(hi, hi)),
                            _mm_cvtps_pd(_mm_movehl_ps(lo, lo))); /* dz */
    __m128d p = _mm_mul_pd(d01, _mm_shuffle_pd(d01, d2, 1));      /* dx*dy dy*dz */
    double s = _mm_cvtsd_f64(_mm_add_sd(p, _mm_unpackhi_pd(p, p)));
    return s + _mm_cvtsd_f64(_mm_mul_sd(d2, d01));
}

static inline void v4_store3(float out[3], bo_v4 v) {
    float t[4];
    _mm_storeu_ps(t, v);
    out[0] = t[0];
    out[1] = t[1];
    out[2] = t[2];
}
#else
static inline void box_load(const aabb *b, bo_v4 *lo, bo_v4 *hi) {
    *lo = bo_v4_load3(b->min);
    *hi = bo_v4_load3(b->max);
}

static inline bo_v4 v4_centroid(bo_v4 lo, bo_v4 hi) {
    bo_v4 c;
    for (int k = 0; k < 4; ++k) {
        c.v[k] = 0.5f * lo.v[k] + 0.5f * hi.v[k];
    }
    return c;
}

static inline int v4_below(bo_v4 c, bo_v4 cmin, bo_v4 scale, bo_v4 split, int axis) {
    return (c.v[axis] - cmin.v[axis]) * scale.v[axis] < split.v[axis];
}

static inline double v4_half_area(bo_v4 lo, bo_v4 hi) {
    double dx = (double)hi.v[0] - (double)lo.v[0], dy = (double)hi.v[1] - (double)lo.v[1];
    double dz = (double)hi.v[2] - (double)lo.v[2];
    return dx * dy + dy * dz + dz * dx;
}

static inline void v4_store3(float out[3], bo_v4 v) {
    out[0] = v.v[0];
    out[1] = v.v[1];
    out[2] = v.v[2];
}
#endif

static inline float box_centroid(const aabb *b, int axis) {
    return 0.5f * b->min[axis] + 0.5f * b->max[axis];
}

static void push_child(binned_ctx *ctx, uint32_t begin, uint32_t end, const float cmin[3],
                       const float cmax[3]) {
    /* Ranges of 1 or 2 primitives never ask for their bounds. */
    if (end - begin < 3 || ctx->n_pending == CHILD_STACK_MAX) {
        return;
    }
    child_bounds *c = &ctx->pending[ctx->n_pending++];
    c->begin = begin;
    c->end = end;
    for (int k = 0; k < 3; ++k) {
        c->cmin[k] = cmin[k];
        c->cmax[k] = cmax[k];
    }
}

static uint32_t bin_of(float c, float cmin, double scale, uint32_t n_bins) {
    double k = ((double)c - (double)cmin) * scale;
    uint32_t b = k <= 0.0 ? 0u : (uint32_t)k;
    return b >= n_bins ? n_bins - 1 : b;
}

static inline void bin_add(bin *b, uint32_t *count, bo_v4 lo, bo_v4 hi) {
    b->lo = bo_v4_min(b->lo, lo);
    b->hi = bo_v4_max(b->hi, hi);
    ++*count;
}

static void swap_slots(binned_ctx *ctx, uint32_t i, uint32_t j) {
    aabb tb = ctx->boxes[i];
    ctx->boxes[i] = ctx->boxes[j];
    ctx->boxes[j] = tb;
    uint32_t ti = ctx->ids[i];
    ctx->ids[i] = ctx->ids[j];
    ctx->ids[j] = ti;
}

/* Object median over the slots: select by centroid on `axis`. */
static uint32_t refs_object_median(binned_ctx *ctx, uint32_t begin, uint32_t end, int axis) {
    uint32_t n = end - begin;
    if (!ctx->centroids) {
        /* Allocated on first use: most builds never get here, and untouched pages
         * cost nothing. A failed allocation degrades to a plain halving. */
        ctx->centroids = malloc(sizeof(float) * 3 * ((size_t)ctx->n_refs + 1));
        ctx->slot_idx = malloc(sizeof(uint32_t) * ((size_t)ctx->n_refs + 1));
        if (!ctx->centroids || !ctx->slot_idx) {
            return begin + n / 2;
        }
    }
    for (uint32_t i = 0; i < n; ++i) {
        for (int k = 0; k < 3; ++k) {
            ctx->centroids[3 * (size_t)i + (size_t)k] = box_centroid(&ctx->boxes[begin + i], k);
        }
        ctx->slot_idx[i] = i;
    }
    bvh__select_nth(ctx->slot_idx, 0, n, n / 2, ctx->centroids, axis);
    /* Apply the permutation in place, slot[begin + i] = old slot[begin + slot_idx[i]],
     * following cycles and marking done entries. */
    for (uint32_t i = 0; i < n; ++i) {
        if (ctx->slot_idx[i] == UINT32_MAX) {
            continue;
        }
        uint32_t j = i;
        aabb first_box = ctx->boxes[begin + i];
        uint32_t first_id = ctx->ids[begin + i];
        for (;;) {
            uint32_t src = ctx->slot_idx[j];
            ctx->slot_idx[j] = UINT32_MAX;
            if (src == i) {
                ctx->boxes[begin + j] = first_box;
                ctx->ids[begin + j] = first_id;
                break;
            }
            ctx->boxes[begin + j] = ctx->boxes[begin + src];
            ctx->ids[begin + j] = ctx->ids[begin + src];
            j = src;
        }
    }
    return begin + n / 2;
}

/* The centroid bounds of slots [begin, end): from the parent's partition when it left
 * them on the pending stack, else recomputed. */
static void centroid_bounds(binned_ctx *ctx, uint32_t begin, uint32_t end, float cmin[3],
                            float cmax[3]) {
    if (ctx->n_pending && ctx->pending[ctx->n_pending - 1].begin == begin &&
        ctx->pending[ctx->n_pending - 1].end == end) {
        const child_bounds *c = &ctx->pending[--ctx->n_pending];
        for (int k = 0; k < 3; ++k) {
            cmin[k] = c->cmin[k];
            cmax[k] = c->cmax[k];
        }
        return;
    }
    bo_v4 vmin = bo_v4_splat(FLT_MAX), vmax = bo_v4_splat(-FLT_MAX);
    for (uint32_t i = begin; i < end; ++i) {
        bo_v4 lo, hi;
        box_load(&ctx->boxes[i], &lo, &hi);
        bo_v4 c = v4_centroid(lo, hi);
        vmin = bo_v4_min(c, vmin);
        vmax = bo_v4_max(c, vmax);
    }
    v4_store3(cmin, vmin);
    v4_store3(cmax, vmax);
}

static void clear_bins(binned_ctx *ctx, uint32_t n_sets, uint32_t nb) {
    bo_v4 empty_lo = bo_v4_splat(FLT_MAX), empty_hi = bo_v4_splat(-FLT_MAX);
    for (uint32_t s = 0; s < n_sets; ++s) {
        for (int a = 0; a < 3; ++a) {
            for (uint32_t b = 0; b < nb; ++b) {
                ctx->bins[s][a][b].lo = empty_lo;
                ctx->bins[s][a][b].hi = empty_hi;
                ctx->counts[s][a][b] = 0;
            }
        }
    }
}

static inline void bin_box(binned_ctx *ctx, uint32_t s, const aabb *box, bo_v4 vcmin, bo_v4 vscale,
                           bo_v4 vlast) {
    bo_v4 lo, hi;
    box_load(box, &lo, &hi);
    int k[4];
    bo_v4_bin3(lo, hi, vcmin, vscale, vlast, k);
    bin_add(&ctx->bins[s][0][k[0]], &ctx->counts[s][0][k[0]], lo, hi);
    bin_add(&ctx->bins[s][1][k[1]], &ctx->counts[s][1][k[1]], lo, hi);
    bin_add(&ctx->bins[s][2][k[2]], &ctx->counts[s][2][k[2]], lo, hi);
}

/* Bins slots [begin, end) into set 0 (and set 1 for the odd records when n_sets is 2),
 * all three bin indices with one vector computation; the min/max clamp also maps an
 * infinite product to the last bin. A flat axis has scale 0 and so puts everything in
 * bin 0, where it is never read. */
static void bin_float(binned_ctx *ctx, uint32_t begin, uint32_t end, uint32_t n_sets, uint32_t nb,
                      const float cmin[3], const float scale_f[3]) {
    bo_v4 vcmin = bo_v4_set3(cmin[0], cmin[1], cmin[2]);
    bo_v4 vscale = bo_v4_set3(scale_f[0], scale_f[1], scale_f[2]);
    bo_v4 vlast = bo_v4_splat((float)(nb - 1));
    const aabb *boxes = ctx->boxes;
    uint32_t i = begin;
    if (n_sets == 2) {
        for (; i + 1 < end; i += 2) {
            bin_box(ctx, 0, &boxes[i], vcmin, vscale, vlast);
            bin_box(ctx, 1, &boxes[i + 1], vcmin, vscale, vlast);
        }
    }
    for (; i < end; ++i) {
        bin_box(ctx, 0, &boxes[i], vcmin, vscale, vlast);
    }
    if (n_sets == 2) {
        for (int a = 0; a < 3; ++a) {
            for (uint32_t b = 0; b < nb; ++b) {
                bin *into = &ctx->bins[0][a][b];
                const bin *from = &ctx->bins[1][a][b];
                into->lo = bo_v4_min(into->lo, from->lo);
                into->hi = bo_v4_max(into->hi, from->hi);
                ctx->counts[0][a][b] += ctx->counts[1][a][b];
            }
        }
    }
}

/* The same in double, for extents a float cannot hold. */
static void bin_double(binned_ctx *ctx, uint32_t begin, uint32_t end, uint32_t nb,
                       const float cmin[3], const double scale[3]) {
    for (uint32_t i = begin; i < end; ++i) {
        const aabb *box = &ctx->boxes[i];
        bo_v4 vlo = bo_v4_load3(box->min), vhi = bo_v4_load3(box->max);
        for (int a = 0; a < 3; ++a) {
            if (scale[a] != 0.0) {
                uint32_t b = bin_of(box_centroid(box, a), cmin[a], scale[a], nb);
                bin_add(&ctx->bins[0][a][b], &ctx->counts[0][a][b], vlo, vhi);
            }
        }
    }
}

typedef struct best_split {
    double cost;
    int axis; /* -1: none found */
    uint32_t bin, balance;
} best_split;

/* The SAH sweep of one axis over set 0: the boundaries in order, a boundary replacing
 * the best only when strictly better (cost, then balance), as the axes are visited in
 * order, so ties go to the lowest axis and bin. */
static void sweep_axis(binned_ctx *ctx, int a, uint32_t n, uint32_t nb, best_split *best) {
    const bin *bins = ctx->bins[0][a];
    const uint32_t *counts = ctx->counts[0][a];
    bo_v4 lo = bo_v4_splat(FLT_MAX), hi = bo_v4_splat(-FLT_MAX);
    uint32_t cnt = 0;
    double area = 0.0;
    for (uint32_t b = nb - 1; b > 0; --b) {
        if (counts[b]) {
            lo = bo_v4_min(bins[b].lo, lo);
            hi = bo_v4_max(bins[b].hi, hi);
            cnt += counts[b];
            area = v4_half_area(lo, hi);
        }
        ctx->right_area[b] = area;
        ctx->right_count[b] = cnt;
    }
    lo = bo_v4_splat(FLT_MAX);
    hi = bo_v4_splat(-FLT_MAX);
    cnt = 0;
    for (uint32_t b = 1; b < nb; ++b) {
        if (counts[b - 1] == 0) {
            continue; /* the same split as at b - 1 (or none) */
        }
        lo = bo_v4_min(bins[b - 1].lo, lo);
        hi = bo_v4_max(bins[b - 1].hi, hi);
        cnt += counts[b - 1];
        uint32_t rc = ctx->right_count[b];
        if (rc == 0) {
            break; /* and so for every later boundary */
        }
        double cost = v4_half_area(lo, hi) * (double)cnt + ctx->right_area[b] * (double)rc;
        uint32_t balance = cnt > n / 2 ? cnt - n / 2 : n / 2 - cnt;
        if (best->axis < 0 || cost < best->cost ||
            (cost == best->cost && balance < best->balance)) {
            best->cost = cost;
            best->axis = a;
            best->bin = b;
            best->balance = balance;
        }
    }
}

/* Partitions slots [begin, end) by bin (left: bin < split_bin), growing each side's
 * centroid bounds on the way, and pushes both children's bounds. Returns the first
 * right slot. Float bin indices: bin_of_f(c) < split_bin exactly when the unclamped
 * (c - cmin) * scale < split_bin. */
static uint32_t partition(binned_ctx *ctx, uint32_t begin, uint32_t end, int axis,
                          uint32_t split_bin, int use_float, const float cmin[3],
                          const float scale_f[3], const double scale[3], uint32_t nb) {
    bo_v4 lmin = bo_v4_splat(FLT_MAX), lmax = bo_v4_splat(-FLT_MAX);
    bo_v4 rmin = lmin, rmax = lmax;
    bo_v4 vcmin = bo_v4_set3(cmin[0], cmin[1], cmin[2]);
    bo_v4 vscale = bo_v4_set3(scale_f[0], scale_f[1], scale_f[2]);
    bo_v4 vsplit = bo_v4_splat((float)split_bin);
    uint32_t i = begin, j = end;
    while (i < j) {
        bo_v4 lo, hi;
        box_load(&ctx->boxes[i], &lo, &hi);
        bo_v4 c = v4_centroid(lo, hi);
        int left;
        if (use_float) {
            left = v4_below(c, vcmin, vscale, vsplit, axis);
        } else {
            float ca = box_centroid(&ctx->boxes[i], axis);
            left = bin_of(ca, cmin[axis], scale[axis], nb) < split_bin;
        }
        if (left) {
            lmin = bo_v4_min(c, lmin);
            lmax = bo_v4_max(c, lmax);
            ++i;
        } else {
            rmin = bo_v4_min(c, rmin);
            rmax = bo_v4_max(c, rmax);
            swap_slots(ctx, i, --j);
        }
    }
    float b[4][3];
    v4_store3(b[0], lmin);
    v4_store3(b[1], lmax);
    v4_store3(b[2], rmin);
    v4_store3(b[3], rmax);
    /* The driver takes the left child first: push it last. */
    push_child(ctx, i, end, b[2], b[3]);
    push_child(ctx, begin, i, b[0], b[1]);
    return i;
}

static uint32_t binned_split(void *vctx, uint32_t begin, uint32_t end, uint32_t depth) {
    binned_ctx *ctx = vctx;
    const uint32_t n = end - begin;
    const uint32_t nb = n < ctx->n_bins ? n : ctx->n_bins;
    if (n == 2) {
        return begin + 1; /* the only split there is */
    }
    float cmin[3], cmax[3];
    centroid_bounds(ctx, begin, end, cmin, cmax);
    int longest = 0;
    double ext[3];
    for (int k = 0; k < 3; ++k) {
        ext[k] = (double)cmax[k] - (double)cmin[k];
        if (ext[k] > ext[longest]) {
            longest = k;
        }
    }
    if (ext[longest] == 0.0) {
        return begin + n / 2; /* every centroid coincides */
    }
    if (depth >= BVH__BUILD_MAX_DEPTH) {
        return refs_object_median(ctx, begin, end, longest);
    }
    double scale[3];
    float scale_f[3];
    int use_float = 1;
    for (int a = 0; a < 3; ++a) {
        scale[a] = ext[a] > 0.0 ? (double)nb / ext[a] : 0.0;
        scale_f[a] = (float)scale[a];
        use_float &= (float)ext[a] < FLT_MAX && (scale[a] == 0.0 || scale_f[a] > 0.0f);
    }
    uint32_t n_sets = use_float && n >= TWO_SETS_MIN ? 2u : 1u;
    clear_bins(ctx, n_sets, nb);
    if (use_float) {
        bin_float(ctx, begin, end, n_sets, nb, cmin, scale_f);
    } else {
        bin_double(ctx, begin, end, nb, cmin, scale);
    }
    best_split best = {-1.0, -1, 0, UINT32_MAX};
    for (int a = 0; a < 3; ++a) {
        if (scale[a] != 0.0) {
            sweep_axis(ctx, a, n, nb, &best);
        }
    }
    if (best.axis < 0) {
        return refs_object_median(ctx, begin, end, longest);
    }
    return partition(ctx, begin, end, best.axis, best.bin, use_float, cmin, scale_f, scale, nb);
}

/* bvh__refit_topdown_order with the leaves' boxes read from the slot-ordered boxes
 * (leaf box = the union of the empty box and its one box, which is that box). */
static void refit_from_slots(bvh_tree *tree) {
    for (uint32_t i = tree->n_nodes; i-- > 0;) {
        bvh_node *nd = &tree->nodes[i];
        if (bvh__is_leaf(nd)) {
            aabb b = aabb_empty();
            for (uint32_t k = 0; k < nd->n_prims; ++k) {
                b = aabb_union(b, tree->prim_boxes[nd->child[0] + k]);
            }
            nd->box = b;
        } else {
            nd->box = aabb_union(tree->nodes[nd->child[0]].box, tree->nodes[nd->child[1]].box);
        }
    }
}

bo_status bvh__build_binned(bvh_tree *tree, const bvh_build_config *cfg, bo_error *err) {
    bo_status st = BO_OK;
    binned_ctx *ctx = malloc(sizeof *ctx);
    if (!ctx) {
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the binned builder's state");
    }
    ctx->boxes = tree->prim_boxes;
    ctx->ids = tree->prim_idx;
    ctx->centroids = NULL;
    ctx->slot_idx = NULL;
    ctx->n_refs = tree->n_prims;
    ctx->n_pending = 0;
    ctx->n_bins = cfg->n_bins;
    st = bvh__build_topdown(tree, binned_split, ctx, err);
    if (st == BO_OK) {
        refit_from_slots(tree);
    }
    free(ctx->slot_idx);
    free(ctx->centroids);
    free(ctx);
    return st;
}
