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
 * it (a candidate must be strictly better to replace the best).
 *
 * A node's centroid bounds come from its parent's split, which grows them while it
 * partitions, and wait in the node's box until the final refit overwrites it. On a team,
 * the nodes near the root are split by all threads together (build_binned_team.c) and
 * the rest as here, one thread per subtree (build_tree.c). */
#include "build_binned_internal.h"

#include <float.h>
#include <stdlib.h>

/* Nodes with at least this many primitives bin into two sets of bins, even and odd
 * records apart, so that consecutive records in one bin do not wait on each other's
 * stores; smaller ones into one set, whose clearing and merging cost less. */
#define TWO_SETS_MIN 64u

typedef bvh__bin bin;
typedef bvh__binned_ctx binned_ctx;
typedef bvh__binned_worker binned_worker;

void bvh__binned_stash(binned_ctx *ctx, uint32_t node, const float cmin[3], const float cmax[3]) {
    aabb *b = &ctx->tree->nodes[node].box;
    for (int k = 0; k < 3; ++k) {
        b->min[k] = cmin[k];
        b->max[k] = cmax[k];
    }
}

/* Stashes the bounds of the children of t split at mid; ranges of 1 or 2 primitives
 * never ask for theirs. */
static void stash_children(binned_ctx *ctx, const bvh__task *t, uint32_t mid, float lb[2][3],
                           float rb[2][3]) {
    if (mid - t->begin >= 3) {
        bvh__binned_stash(ctx, t->first_child, lb[0], lb[1]);
    }
    if (t->end - mid >= 3) {
        bvh__binned_stash(ctx, t->first_child + 1, rb[0], rb[1]);
    }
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
static uint32_t refs_object_median(binned_ctx *ctx, binned_worker *w, uint32_t begin, uint32_t end,
                                   int axis) {
    uint32_t n = end - begin;
    if (!w->centroids) {
        /* Allocated on first use: most builds never get here, and untouched pages
         * cost nothing. A failed allocation degrades to a plain halving. */
        w->centroids = malloc(sizeof(float) * 3 * ((size_t)ctx->n_refs + 1));
        w->slot_idx = malloc(sizeof(uint32_t) * ((size_t)ctx->n_refs + 1));
        if (!w->centroids || !w->slot_idx) {
            free(w->centroids);
            free(w->slot_idx);
            w->centroids = NULL;
            w->slot_idx = NULL;
            return begin + n / 2;
        }
    }
    for (uint32_t i = 0; i < n; ++i) {
        for (int k = 0; k < 3; ++k) {
            w->centroids[3 * (size_t)i + (size_t)k] = bvh__box_centroid(&ctx->boxes[begin + i], k);
        }
        w->slot_idx[i] = i;
    }
    bvh__select_nth(w->slot_idx, 0, n, n / 2, w->centroids, axis);
    /* Apply the permutation in place, slot[begin + i] = old slot[begin + slot_idx[i]],
     * following cycles and marking done entries. */
    for (uint32_t i = 0; i < n; ++i) {
        if (w->slot_idx[i] == UINT32_MAX) {
            continue;
        }
        uint32_t j = i;
        aabb first_box = ctx->boxes[begin + i];
        uint32_t first_id = ctx->ids[begin + i];
        for (;;) {
            uint32_t src = w->slot_idx[j];
            w->slot_idx[j] = UINT32_MAX;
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

/* The centroid bounds of slots [begin, end), computed. */
static void range_bounds(const binned_ctx *ctx, uint32_t begin, uint32_t end, float b[2][3]) {
    bo_v4 vmin = bo_v4_splat(FLT_MAX), vmax = bo_v4_splat(-FLT_MAX);
    for (uint32_t i = begin; i < end; ++i) {
        bo_v4 lo, hi;
        bvh__box_load(&ctx->boxes[i], &lo, &hi);
        bo_v4 c = bvh__v4_centroid(lo, hi);
        vmin = bo_v4_min(c, vmin);
        vmax = bo_v4_max(c, vmax);
    }
    bvh__v4_store3(b[0], vmin);
    bvh__v4_store3(b[1], vmax);
}

uint32_t bvh__binned_median(binned_ctx *ctx, binned_worker *w, const bvh__task *t, int axis) {
    uint32_t mid = refs_object_median(ctx, w, t->begin, t->end, axis);
    float lb[2][3], rb[2][3];
    range_bounds(ctx, t->begin, mid, lb);
    range_bounds(ctx, mid, t->end, rb);
    stash_children(ctx, t, mid, lb, rb);
    return mid;
}

static void clear_bins(binned_worker *w, uint32_t n_sets, uint32_t nb) {
    bo_v4 empty_lo = bo_v4_splat(FLT_MAX), empty_hi = bo_v4_splat(-FLT_MAX);
    for (uint32_t s = 0; s < n_sets; ++s) {
        for (int a = 0; a < 3; ++a) {
            for (uint32_t b = 0; b < nb; ++b) {
                w->bins[s][a][b].lo = empty_lo;
                w->bins[s][a][b].hi = empty_hi;
                w->counts[s][a][b] = 0;
            }
        }
    }
}

static inline void bin_box(binned_worker *w, uint32_t s, const aabb *box, bo_v4 vcmin, bo_v4 vscale,
                           bo_v4 vlast) {
    bo_v4 lo, hi;
    bvh__box_load(box, &lo, &hi);
    int k[4];
    bo_v4_bin3(lo, hi, vcmin, vscale, vlast, k);
    bin_add(&w->bins[s][0][k[0]], &w->counts[s][0][k[0]], lo, hi);
    bin_add(&w->bins[s][1][k[1]], &w->counts[s][1][k[1]], lo, hi);
    bin_add(&w->bins[s][2][k[2]], &w->counts[s][2][k[2]], lo, hi);
}

/* Bins slots [begin, end) into set 0 (and set 1 for the odd records when n_sets is 2),
 * all three bin indices with one vector computation; the min/max clamp also maps an
 * infinite product to the last bin. A flat axis has scale 0 and so puts everything in
 * bin 0, where it is never read. */
static void bin_float(const binned_ctx *ctx, binned_worker *w, uint32_t begin, uint32_t end,
                      uint32_t n_sets, const bvh__binned_plan *plan) {
    const uint32_t nb = plan->nb;
    bo_v4 vcmin = bo_v4_set3(plan->cmin[0], plan->cmin[1], plan->cmin[2]);
    bo_v4 vscale = bo_v4_set3(plan->scale_f[0], plan->scale_f[1], plan->scale_f[2]);
    bo_v4 vlast = bo_v4_splat((float)(nb - 1));
    const aabb *boxes = ctx->boxes;
    uint32_t i = begin;
    if (n_sets == 2) {
        for (; i + 1 < end; i += 2) {
            bin_box(w, 0, &boxes[i], vcmin, vscale, vlast);
            bin_box(w, 1, &boxes[i + 1], vcmin, vscale, vlast);
        }
    }
    for (; i < end; ++i) {
        bin_box(w, 0, &boxes[i], vcmin, vscale, vlast);
    }
    if (n_sets == 2) {
        for (int a = 0; a < 3; ++a) {
            for (uint32_t b = 0; b < nb; ++b) {
                bin *into = &w->bins[0][a][b];
                const bin *from = &w->bins[1][a][b];
                into->lo = bo_v4_min(into->lo, from->lo);
                into->hi = bo_v4_max(into->hi, from->hi);
                w->counts[0][a][b] += w->counts[1][a][b];
            }
        }
    }
}

/* The same in double, for extents a float cannot hold. */
static void bin_double(const binned_ctx *ctx, binned_worker *w, uint32_t begin, uint32_t end,
                       const bvh__binned_plan *plan) {
    for (uint32_t i = begin; i < end; ++i) {
        const aabb *box = &ctx->boxes[i];
        bo_v4 vlo = bo_v4_load3(box->min), vhi = bo_v4_load3(box->max);
        for (int a = 0; a < 3; ++a) {
            if (plan->scale[a] != 0.0) {
                uint32_t b =
                    bvh__bin_of(bvh__box_centroid(box, a), plan->cmin[a], plan->scale[a], plan->nb);
                bin_add(&w->bins[0][a][b], &w->counts[0][a][b], vlo, vhi);
            }
        }
    }
}

static inline void bin_range(const binned_ctx *ctx, binned_worker *w, uint32_t begin, uint32_t end,
                             const bvh__binned_plan *plan) {
    uint32_t n_sets = plan->use_float && end - begin >= TWO_SETS_MIN ? 2u : 1u;
    clear_bins(w, n_sets, plan->nb);
    if (plan->use_float) {
        bin_float(ctx, w, begin, end, n_sets, plan);
    } else {
        bin_double(ctx, w, begin, end, plan);
    }
}

/* The SAH sweep of one axis over bin set `set`: the boundaries in order, a boundary
 * replacing the best only when strictly better (cost, then balance), as the axes are
 * visited in order, so ties go to the lowest axis and bin. */
static void sweep_axis(binned_worker *w, int set, int a, uint32_t n, uint32_t nb,
                       bvh__binned_best *best) {
    const bin *bins = w->bins[set][a];
    const uint32_t *counts = w->counts[set][a];
    bo_v4 lo = bo_v4_splat(FLT_MAX), hi = bo_v4_splat(-FLT_MAX);
    uint32_t cnt = 0;
    double area = 0.0;
    for (uint32_t b = nb - 1; b > 0; --b) {
        if (counts[b]) {
            lo = bo_v4_min(bins[b].lo, lo);
            hi = bo_v4_max(bins[b].hi, hi);
            cnt += counts[b];
            area = bvh__v4_half_area(lo, hi);
        }
        w->right_area[b] = area;
        w->right_count[b] = cnt;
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
        uint32_t rc = w->right_count[b];
        if (rc == 0) {
            break; /* and so for every later boundary */
        }
        double cost = bvh__v4_half_area(lo, hi) * (double)cnt + w->right_area[b] * (double)rc;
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

static inline bvh__binned_best sweep_bins(binned_worker *w, int set, uint32_t n,
                                          const bvh__binned_plan *plan) {
    bvh__binned_best best = {-1.0, -1, 0, UINT32_MAX};
    for (int a = 0; a < 3; ++a) {
        if (plan->scale[a] != 0.0) {
            sweep_axis(w, set, a, n, plan->nb, &best);
        }
    }
    return best;
}

/* The team split's entry points to the two steps above, which the one-thread split
 * calls directly (inlined: most nodes are small, and calls cost there). */
void bvh__binned_bin(const binned_ctx *ctx, binned_worker *w, uint32_t begin, uint32_t end,
                     const bvh__binned_plan *plan) {
    bin_range(ctx, w, begin, end, plan);
}

bvh__binned_best bvh__binned_sweep(binned_worker *w, int set, uint32_t n,
                                   const bvh__binned_plan *plan) {
    return sweep_bins(w, set, n, plan);
}

/* Partitions slots [begin, end) of t by the cut (left first), growing each side's
 * centroid bounds on the way, and stashes both children's bounds. Returns the first
 * right slot. */
static uint32_t partition(binned_ctx *ctx, const bvh__task *t, bvh__binned_cut cut) {
    bo_v4 lmin = bo_v4_splat(FLT_MAX), lmax = bo_v4_splat(-FLT_MAX);
    bo_v4 rmin = lmin, rmax = lmax;
    uint32_t i = t->begin, j = t->end;
    while (i < j) {
        bo_v4 lo, hi;
        bvh__box_load(&ctx->boxes[i], &lo, &hi);
        bo_v4 c = bvh__v4_centroid(lo, hi);
        if (bvh__binned_goes_left(&cut, &ctx->boxes[i], c)) {
            lmin = bo_v4_min(c, lmin);
            lmax = bo_v4_max(c, lmax);
            ++i;
        } else {
            rmin = bo_v4_min(c, rmin);
            rmax = bo_v4_max(c, rmax);
            swap_slots(ctx, i, --j);
        }
    }
    float lb[2][3], rb[2][3];
    bvh__v4_store3(lb[0], lmin);
    bvh__v4_store3(lb[1], lmax);
    bvh__v4_store3(rb[0], rmin);
    bvh__v4_store3(rb[1], rmax);
    stash_children(ctx, t, i, lb, rb);
    return i;
}

void bvh__binned_plan_make(const binned_ctx *ctx, uint32_t n, const float cmin[3],
                           const double ext[3], bvh__binned_plan *plan) {
    plan->nb = n < ctx->n_bins ? n : ctx->n_bins;
    plan->use_float = 1;
    for (int a = 0; a < 3; ++a) {
        plan->cmin[a] = cmin[a];
        plan->scale[a] = ext[a] > 0.0 ? (double)plan->nb / ext[a] : 0.0;
        plan->scale_f[a] = (float)plan->scale[a];
        plan->use_float &=
            (float)ext[a] < FLT_MAX && (plan->scale[a] == 0.0 || plan->scale_f[a] > 0.0f);
    }
}

/* The stashed centroid bounds of t's node, their extents, and the longest axis. */
static int node_extents(const binned_ctx *ctx, const bvh__task *t, float cmin[3], float cmax[3],
                        double ext[3]) {
    const aabb *b = &ctx->tree->nodes[t->node].box;
    int longest = 0;
    for (int k = 0; k < 3; ++k) {
        cmin[k] = b->min[k];
        cmax[k] = b->max[k];
        ext[k] = (double)cmax[k] - (double)cmin[k];
        if (ext[k] > ext[longest]) {
            longest = k;
        }
    }
    return longest;
}

static uint32_t binned_split(void *vctx, uint32_t worker, const bvh__task *t) {
    binned_ctx *ctx = vctx;
    binned_worker *w = &ctx->workers[worker];
    const uint32_t n = t->end - t->begin;
    if (n == 2) {
        return t->begin + 1; /* the only split there is */
    }
    float cmin[3], cmax[3];
    double ext[3];
    int longest = node_extents(ctx, t, cmin, cmax, ext);
    if (ext[longest] == 0.0) {
        /* Every centroid coincides, in both halves too. */
        float b[2][3] = {{cmin[0], cmin[1], cmin[2]}, {cmax[0], cmax[1], cmax[2]}};
        stash_children(ctx, t, t->begin + n / 2, b, b);
        return t->begin + n / 2;
    }
    if (t->depth >= BVH__BUILD_MAX_DEPTH) {
        return bvh__binned_median(ctx, w, t, longest);
    }
    bvh__binned_plan plan;
    bvh__binned_plan_make(ctx, n, cmin, ext, &plan);
    bin_range(ctx, w, t->begin, t->end, &plan);
    bvh__binned_best best = sweep_bins(w, 0, n, &plan);
    if (best.axis < 0) {
        return bvh__binned_median(ctx, w, t, longest);
    }
    return partition(ctx, t, bvh__binned_cut_make(&plan, best.axis, best.bin));
}

static aabb binned_leaf_box(const void *vctx, uint32_t slot) {
    const binned_ctx *ctx = vctx;
    return ctx->boxes[slot];
}

/* The root's centroid bounds, by slices on the team. */
typedef struct root_job {
    binned_ctx *ctx;
    uint32_t n_parts;
    float part[BVH__BUILD_MAX_THREADS][2][3];
} root_job;

static void root_bounds_part(void *arg, uint32_t thread) {
    root_job *job = arg;
    uint32_t cb, ce;
    bvh__chunk(0, job->ctx->n_refs, thread, job->n_parts, &cb, &ce);
    range_bounds(job->ctx, cb, ce, job->part[thread]);
}

static void stash_root_bounds(binned_ctx *ctx, bvh__team *team) {
    root_job *job = malloc(sizeof *job);
    float b[2][3];
    if (!job) {
        range_bounds(ctx, 0, ctx->n_refs, b);
    } else {
        job->ctx = ctx;
        job->n_parts = bvh__team_size(team);
        bvh__team_run(team, root_bounds_part, job);
        for (int k = 0; k < 3; ++k) {
            b[0][k] = FLT_MAX;
            b[1][k] = -FLT_MAX;
            for (uint32_t t = 0; t < job->n_parts; ++t) {
                b[0][k] = job->part[t][0][k] < b[0][k] ? job->part[t][0][k] : b[0][k];
                b[1][k] = job->part[t][1][k] > b[1][k] ? job->part[t][1][k] : b[1][k];
            }
        }
        free(job);
    }
    bvh__binned_stash(ctx, 0, b[0], b[1]);
}

static void free_ctx(binned_ctx *ctx, uint32_t n_workers) {
    for (uint32_t i = 0; ctx->workers && i < n_workers; ++i) {
        free(ctx->workers[i].slot_idx);
        free(ctx->workers[i].centroids);
    }
    free(ctx->back_left);
    free(ctx->front_right);
    free(ctx->moved_ids);
    free(ctx->moved_boxes);
    free(ctx->left);
    free(ctx->workers);
    free(ctx);
}

bo_status bvh__build_binned(bvh_tree *tree, const bvh_build_config *cfg, const bvh__build_par *par,
                            bo_error *err) {
    const uint32_t n = tree->n_prims;
    bvh__team *team = par->team && n >= par->tuning.par_min ? par->team : NULL;
    const uint32_t n_workers = bvh__team_size(team);
    binned_ctx *ctx = calloc(1, sizeof *ctx);
    if (!ctx) {
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the binned builder's state");
    }
    ctx->tree = tree;
    ctx->boxes = tree->prim_boxes;
    ctx->ids = tree->prim_idx;
    ctx->n_refs = n;
    ctx->n_bins = cfg->n_bins;
    ctx->workers = calloc(n_workers, sizeof *ctx->workers);
    bool ok = ctx->workers != NULL;
    if (ok && team) {
        ctx->left = malloc((size_t)n + 1);
        ctx->moved_boxes = malloc(sizeof(aabb) * ((size_t)n + 1));
        ctx->moved_ids = malloc(sizeof(uint32_t) * ((size_t)n + 1));
        ctx->front_right = malloc(sizeof(uint32_t) * ((size_t)n / 2 + 1));
        ctx->back_left = malloc(sizeof(uint32_t) * ((size_t)n / 2 + 1));
        ok = ctx->left && ctx->moved_boxes && ctx->moved_ids && ctx->front_right && ctx->back_left;
    }
    if (!ok) {
        free_ctx(ctx, n_workers);
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the binned builder's state");
    }
    if (n >= 3) {
        stash_root_bounds(ctx, team);
    }
    bvh__builder_ops ops = {ctx, binned_split, bvh__binned_split_team, binned_leaf_box};
    bo_status st = bvh__build_tree(tree, &ops, team, &par->tuning, err);
    free_ctx(ctx, n_workers);
    return st;
}
