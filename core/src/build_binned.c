/* Binned SAH builder: centroids binned along each axis, the best of the bin boundaries
 * by the SAH, object median when the centroids coincide.
 *
 * Works on an array of (box, id) records partitioned in place, so each pass reads
 * memory in order. Small nodes use as many bins as they have primitives (at most
 * n_bins): clearing and sweeping 3 x 32 bins for a 3-primitive node was most of the
 * build time. */
#include "build_internal.h"
#include "simd_internal.h"

#include <float.h>
#include <stdlib.h>

#define MAX_BINS 256

typedef struct bin {
    bo_v4 lo, hi;
    uint32_t count;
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
    bvh__prim_ref *refs;
    float *centroids; /* scratch for the object-median fallback, by slot */
    uint32_t *slot_idx;
    uint32_t n_refs;
    uint32_t n_bins;
    bin bins[3][MAX_BINS];
    bin bins2[3][MAX_BINS]; /* odd records: two sets break store-to-load chains */
    double right_area[MAX_BINS];
    uint32_t right_count[MAX_BINS];
    child_bounds pending[CHILD_STACK_MAX];
    uint32_t n_pending;
} binned_ctx;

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

static void bin_clear(bin *b) {
    b->lo = bo_v4_splat(FLT_MAX);
    b->hi = bo_v4_splat(-FLT_MAX);
    b->count = 0;
}

static inline void bin_add(bin *b, bo_v4 lo, bo_v4 hi) {
    b->lo = bo_v4_min(b->lo, lo);
    b->hi = bo_v4_max(b->hi, hi);
    ++b->count;
}

static void bin_merge(bin *into, const bin *from) {
    into->lo = bo_v4_min(into->lo, from->lo);
    into->hi = bo_v4_max(into->hi, from->hi);
    into->count += from->count;
}

/* Bin index in float when the extent fits a float (the common case), in double
 * otherwise; !(k < n) also catches an infinite k. */
static uint32_t bin_of_f(float c, float cmin, float scale, uint32_t n_bins) {
    float k = (c - cmin) * scale;
    return !(k < (float)n_bins) ? n_bins - 1 : (uint32_t)k;
}

static void acc_add(float lo[3], float hi[3], const bin *b) {
    float bl[4], bh[4];
    bo_v4_store(bl, b->lo);
    bo_v4_store(bh, b->hi);
    for (int k = 0; k < 3; ++k) {
        lo[k] = bl[k] < lo[k] ? bl[k] : lo[k];
        hi[k] = bh[k] > hi[k] ? bh[k] : hi[k];
    }
}

static double half_area(const float lo[3], const float hi[3]) {
    double dx = (double)hi[0] - (double)lo[0], dy = (double)hi[1] - (double)lo[1];
    double dz = (double)hi[2] - (double)lo[2];
    return dx * dy + dy * dz + dz * dx;
}

/* Object median over the records: select by centroid on `axis`. */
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
            ctx->centroids[3 * (size_t)i + (size_t)k] =
                bvh__ref_centroid(&ctx->refs[begin + i], k);
        }
        ctx->slot_idx[i] = i;
    }
    bvh__select_nth(ctx->slot_idx, 0, n, n / 2, ctx->centroids, axis);
    /* Apply the permutation through the scratch: refs[begin + i] = old[slot_idx[i]]. */
    for (uint32_t i = 0; i < n; ++i) {
        /* Cycle-following permutation in place, marking done entries. */
        if (ctx->slot_idx[i] == UINT32_MAX) {
            continue;
        }
        uint32_t j = i;
        bvh__prim_ref first = ctx->refs[begin + i];
        for (;;) {
            uint32_t src = ctx->slot_idx[j];
            ctx->slot_idx[j] = UINT32_MAX;
            if (src == i) {
                ctx->refs[begin + j] = first;
                break;
            }
            ctx->refs[begin + j] = ctx->refs[begin + src];
            j = src;
        }
    }
    return begin + n / 2;
}

static uint32_t binned_split(void *vctx, uint32_t begin, uint32_t end, uint32_t depth) {
    binned_ctx *ctx = vctx;
    const uint32_t n = end - begin;
    const uint32_t nb = n < ctx->n_bins ? n : ctx->n_bins;
    bvh__prim_ref *refs = ctx->refs;
    if (n == 2) {
        return begin + 1; /* the only split there is */
    }
    float cmin[3] = {FLT_MAX, FLT_MAX, FLT_MAX}, cmax[3] = {-FLT_MAX, -FLT_MAX, -FLT_MAX};
    if (ctx->n_pending && ctx->pending[ctx->n_pending - 1].begin == begin &&
        ctx->pending[ctx->n_pending - 1].end == end) {
        const child_bounds *c = &ctx->pending[--ctx->n_pending];
        for (int k = 0; k < 3; ++k) {
            cmin[k] = c->cmin[k];
            cmax[k] = c->cmax[k];
        }
    } else {
        for (uint32_t i = begin; i < end; ++i) {
            for (int k = 0; k < 3; ++k) {
                float c = bvh__ref_centroid(&refs[i], k);
                cmin[k] = c < cmin[k] ? c : cmin[k];
                cmax[k] = c > cmax[k] ? c : cmax[k];
            }
        }
    }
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
        for (uint32_t b = 0; b < nb; ++b) {
            bin_clear(&ctx->bins[a][b]);
            bin_clear(&ctx->bins2[a][b]);
        }
    }
    if (use_float) {
        /* All three bin indices with one vector computation; the min/max clamp also
         * maps an infinite product to the last bin. A flat axis has scale 0 and so
         * puts everything in bin 0, where it is never read. */
        bo_v4 vcmin = bo_v4_set3(cmin[0], cmin[1], cmin[2]);
        bo_v4 vscale = bo_v4_set3(scale_f[0], scale_f[1], scale_f[2]);
        bo_v4 vlast = bo_v4_splat((float)(nb - 1));
        for (uint32_t i = begin; i < end; ++i) {
            const aabb *box = &refs[i].box;
            bo_v4 vlo = bo_v4_load3(box->min), vhi = bo_v4_load3(box->max);
            int k[4];
            bo_v4_bin3(vlo, vhi, vcmin, vscale, vlast, k);
            bin(*set)[MAX_BINS] = ((i - begin) & 1u) ? ctx->bins2 : ctx->bins;
            bin_add(&set[0][k[0]], vlo, vhi);
            bin_add(&set[1][k[1]], vlo, vhi);
            bin_add(&set[2][k[2]], vlo, vhi);
        }
    } else {
        for (uint32_t i = begin; i < end; ++i) {
            const aabb *box = &refs[i].box;
            bo_v4 vlo = bo_v4_load3(box->min), vhi = bo_v4_load3(box->max);
            for (int a = 0; a < 3; ++a) {
                if (scale[a] != 0.0) {
                    float c = 0.5f * box->min[a] + 0.5f * box->max[a];
                    bin_add(&ctx->bins[a][bin_of(c, cmin[a], scale[a], nb)], vlo, vhi);
                }
            }
        }
    }
    for (int a = 0; a < 3; ++a) {
        for (uint32_t b = 0; b < nb; ++b) {
            if (ctx->bins2[a][b].count) {
                bin_merge(&ctx->bins[a][b], &ctx->bins2[a][b]);
            }
        }
    }
    double best_cost = -1.0;
    int best_axis = -1;
    uint32_t best_bin = 0, best_balance = UINT32_MAX;
    for (int a = 0; a < 3; ++a) {
        if (scale[a] == 0.0) {
            continue;
        }
        float lo[3] = {FLT_MAX, FLT_MAX, FLT_MAX}, hi[3] = {-FLT_MAX, -FLT_MAX, -FLT_MAX};
        uint32_t cnt = 0;
        for (uint32_t b = nb - 1; b > 0; --b) {
            acc_add(lo, hi, &ctx->bins[a][b]);
            cnt += ctx->bins[a][b].count;
            ctx->right_area[b] = cnt ? half_area(lo, hi) : 0.0;
            ctx->right_count[b] = cnt;
        }
        for (int k = 0; k < 3; ++k) {
            lo[k] = FLT_MAX;
            hi[k] = -FLT_MAX;
        }
        cnt = 0;
        for (uint32_t b = 1; b < nb; ++b) {
            acc_add(lo, hi, &ctx->bins[a][b - 1]);
            cnt += ctx->bins[a][b - 1].count;
            uint32_t rc = ctx->right_count[b];
            if (cnt == 0 || rc == 0) {
                continue;
            }
            double cost = half_area(lo, hi) * (double)cnt + ctx->right_area[b] * (double)rc;
            uint32_t balance = cnt > n / 2 ? cnt - n / 2 : n / 2 - cnt;
            if (best_axis < 0 || cost < best_cost ||
                (cost == best_cost && balance < best_balance)) {
                best_cost = cost;
                best_axis = a;
                best_bin = b;
                best_balance = balance;
            }
        }
    }
    if (best_axis < 0) {
        return refs_object_median(ctx, begin, end, longest);
    }
    /* Partition, growing each side's centroid bounds on the way: every record is
     * looked at exactly once before it settles. */
    float lmin[3] = {FLT_MAX, FLT_MAX, FLT_MAX}, lmax[3] = {-FLT_MAX, -FLT_MAX, -FLT_MAX};
    float rmin[3] = {FLT_MAX, FLT_MAX, FLT_MAX}, rmax[3] = {-FLT_MAX, -FLT_MAX, -FLT_MAX};
    uint32_t i = begin, j = end;
    while (i < j) {
        float cen[3];
        for (int k = 0; k < 3; ++k) {
            cen[k] = bvh__ref_centroid(&refs[i], k);
        }
        float c = cen[best_axis];
        uint32_t b = use_float ? bin_of_f(c, cmin[best_axis], scale_f[best_axis], nb)
                               : bin_of(c, cmin[best_axis], scale[best_axis], nb);
        float *lo = rmin, *hi = rmax;
        if (b < best_bin) {
            lo = lmin;
            hi = lmax;
            ++i;
        } else {
            --j;
            bvh__prim_ref t = refs[i];
            refs[i] = refs[j];
            refs[j] = t;
        }
        for (int k = 0; k < 3; ++k) {
            lo[k] = cen[k] < lo[k] ? cen[k] : lo[k];
            hi[k] = cen[k] > hi[k] ? cen[k] : hi[k];
        }
    }
    /* The driver takes the left child first: push it last. */
    push_child(ctx, i, end, rmin, rmax);
    push_child(ctx, begin, i, lmin, lmax);
    return i;
}

bo_status bvh__build_binned(bvh_tree *tree, const bvh_build_config *cfg, bo_error *err) {
    uint32_t n = tree->n_prims;
    bo_status st = BO_OK;
    binned_ctx *ctx = malloc(sizeof *ctx);
    bvh__prim_ref *refs = malloc(sizeof(bvh__prim_ref) * ((size_t)n + 1));
    if (!ctx || !refs) {
        st = bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the binned builder's state");
        goto done;
    }
    for (uint32_t i = 0; i < n; ++i) {
        refs[i].box = tree->prim_boxes[i];
        refs[i].id = i;
    }
    ctx->refs = refs;
    ctx->centroids = NULL;
    ctx->slot_idx = NULL;
    ctx->n_refs = n;
    ctx->n_pending = 0;
    ctx->n_bins = cfg->n_bins;
    st = bvh__build_topdown(tree, binned_split, ctx, err);
    if (st == BO_OK) {
        for (uint32_t i = 0; i < n; ++i) {
            tree->prim_idx[i] = refs[i].id;
        }
    }
    free(ctx->slot_idx);
    free(ctx->centroids);
done:
    free(refs);
    free(ctx);
    return st;
}
