/* The binned builder's team split: one node split by every thread of a team, with the
 * result of the one-thread split (build_binned.c) to the slot.
 *
 * Binning: each thread bins its slice of the slots into its own bins; after a barrier
 * every thread merges all of them (min, max and counts, which no order changes) and
 * sweeps them itself, so all reach the same split without another barrier.
 *
 * Partition: the one-thread partition swaps a right record at i with the last
 * unexamined slot, so its output is not the stable one; the order it leaves matters
 * (the coincident-centroid halving and the leaf slots depend on it). It is, with mid the
 * count of left records, f_1 < f_2 < ... < f_m the right records' slots below mid and
 * b_1 > b_2 > ... > b_m the left records' slots from mid on (b_0 = end):
 *   - the record at b_k moves to f_k, and the one at f_k to b_{k-1} - 1;
 *   - a right record at p > mid moves to p - 1; one at mid (if right) to b_m - 1;
 *   - the left records below mid stay.
 * (Checked against the loop for every left/right pattern up to 12 records.) So each
 * thread marks its slice's records, the threads rank their slices' f and b by counts,
 * copy the records from mid on aside, and then write every record where it goes. */
#include "build_binned_internal.h"

#include <float.h>

typedef bvh__binned_ctx binned_ctx;
typedef bvh__binned_worker binned_worker;

/* Merges every thread's bin set 0 into w's set 1. */
static void merge_bins(const binned_ctx *ctx, uint32_t n_threads, binned_worker *w, uint32_t nb) {
    bo_v4 empty_lo = bo_v4_splat(FLT_MAX), empty_hi = bo_v4_splat(-FLT_MAX);
    for (int a = 0; a < 3; ++a) {
        for (uint32_t b = 0; b < nb; ++b) {
            bo_v4 lo = empty_lo, hi = empty_hi;
            uint32_t count = 0;
            for (uint32_t u = 0; u < n_threads; ++u) {
                const binned_worker *from = &ctx->workers[u];
                lo = bo_v4_min(lo, from->bins[0][a][b].lo);
                hi = bo_v4_max(hi, from->bins[0][a][b].hi);
                count += from->counts[0][a][b];
            }
            w->bins[1][a][b].lo = lo;
            w->bins[1][a][b].hi = hi;
            w->counts[1][a][b] = count;
        }
    }
}

/* A split thread 0 makes alone (the object-median fallback), shared through ctx. */
static uint32_t median_by_thread0(binned_ctx *ctx, bvh__team *team, uint32_t thread,
                                  const bvh__task *t, int axis) {
    if (thread == 0) {
        ctx->team_mid = bvh__binned_median(ctx, &ctx->workers[0], t, axis);
    }
    bvh__team_barrier(team);
    return ctx->team_mid;
}

/* Step 1: marks the records of [cb, ce) and counts and bounds this thread's sides. */
static void mark_slice(binned_ctx *ctx, binned_worker *w, uint32_t cb, uint32_t ce,
                       bvh__binned_cut cut) {
    bo_v4 lmin = bo_v4_splat(FLT_MAX), lmax = bo_v4_splat(-FLT_MAX);
    bo_v4 rmin = lmin, rmax = lmax;
    uint32_t n_left = 0;
    for (uint32_t i = cb; i < ce; ++i) {
        bo_v4 lo, hi;
        bvh__box_load(&ctx->boxes[i], &lo, &hi);
        bo_v4 c = bvh__v4_centroid(lo, hi);
        int left = bvh__binned_goes_left(&cut, &ctx->boxes[i], c);
        ctx->left[i] = (uint8_t)left;
        if (left) {
            lmin = bo_v4_min(c, lmin);
            lmax = bo_v4_max(c, lmax);
            ++n_left;
        } else {
            rmin = bo_v4_min(c, rmin);
            rmax = bo_v4_max(c, rmax);
        }
    }
    w->n_left = n_left;
    w->lmin = lmin;
    w->lmax = lmax;
    w->rmin = rmin;
    w->rmax = rmax;
}

/* Thread 0: both children's centroid bounds from the threads' parts. */
static void stash_team_children(binned_ctx *ctx, uint32_t n_threads, const bvh__task *t,
                                uint32_t mid) {
    bo_v4 lmin = bo_v4_splat(FLT_MAX), lmax = bo_v4_splat(-FLT_MAX);
    bo_v4 rmin = lmin, rmax = lmax;
    for (uint32_t u = 0; u < n_threads; ++u) {
        const binned_worker *w = &ctx->workers[u];
        lmin = bo_v4_min(w->lmin, lmin);
        lmax = bo_v4_max(w->lmax, lmax);
        rmin = bo_v4_min(w->rmin, rmin);
        rmax = bo_v4_max(w->rmax, rmax);
    }
    float b[2][3];
    if (mid - t->begin >= 3) {
        bvh__v4_store3(b[0], lmin);
        bvh__v4_store3(b[1], lmax);
        bvh__binned_stash(ctx, t->first_child, b[0], b[1]);
    }
    if (t->end - mid >= 3) {
        bvh__v4_store3(b[0], rmin);
        bvh__v4_store3(b[1], rmax);
        bvh__binned_stash(ctx, t->first_child + 1, b[0], b[1]);
    }
}

/* Where each thread's slice ranks its front-right and back-left records. */
typedef struct ranks {
    uint32_t mid, m;
    uint32_t front_base[BVH__BUILD_MAX_THREADS]; /* rank of the slice's first f */
    uint32_t back_base[BVH__BUILD_MAX_THREADS];  /* rank of the slice's last-slot b */
} ranks;

/* Step 2, on every thread alike: the ranks from the slices' left counts. Only the slice
 * holding mid needs a look at the marks. */
static void compute_ranks(const binned_ctx *ctx, uint32_t n_threads, const bvh__task *t, ranks *r) {
    uint32_t front_right[BVH__BUILD_MAX_THREADS], back_left[BVH__BUILD_MAX_THREADS];
    uint32_t mid = t->begin;
    for (uint32_t u = 0; u < n_threads; ++u) {
        mid += ctx->workers[u].n_left;
    }
    for (uint32_t u = 0; u < n_threads; ++u) {
        uint32_t cb, ce, n_left = ctx->workers[u].n_left;
        bvh__chunk(t->begin, t->end, u, n_threads, &cb, &ce);
        if (ce <= mid) {
            front_right[u] = (ce - cb) - n_left;
            back_left[u] = 0;
        } else if (cb >= mid) {
            front_right[u] = 0;
            back_left[u] = n_left;
        } else {
            uint32_t below = 0;
            for (uint32_t i = cb; i < mid; ++i) {
                below += ctx->left[i];
            }
            front_right[u] = (mid - cb) - below;
            back_left[u] = n_left - below;
        }
    }
    uint32_t m = 0;
    for (uint32_t u = 0; u < n_threads; ++u) {
        r->front_base[u] = m;
        m += front_right[u];
    }
    uint32_t k = 0;
    for (uint32_t u = n_threads; u-- > 0;) {
        r->back_base[u] = k;
        k += back_left[u];
    }
    r->mid = mid;
    r->m = m;
}

/* Step 3: lists this slice's f and b by rank and copies its records from mid on aside. */
static void list_slice(binned_ctx *ctx, const ranks *r, uint32_t thread, uint32_t cb, uint32_t ce) {
    const uint32_t mid = r->mid;
    uint32_t k = r->front_base[thread];
    for (uint32_t i = cb; i < ce && i < mid; ++i) {
        if (!ctx->left[i]) {
            ctx->front_right[k++] = i;
        }
    }
    uint32_t lo = cb > mid ? cb : mid;
    k = r->back_base[thread];
    for (uint32_t i = ce; i-- > lo;) {
        if (ctx->left[i]) {
            ctx->back_left[k++] = i;
        }
        ctx->moved_boxes[i - mid] = ctx->boxes[i];
        ctx->moved_ids[i - mid] = ctx->ids[i];
    }
}

/* Step 4: writes this slice's right records from mid on, and the f/b records of this
 * thread's share of the ranks, where the one-thread partition leaves them. Every
 * destination is written once, and nothing read here is written here by another
 * thread: reads are of the copies and of f slots, which only their rank's owner
 * rewrites. */
static void move_slice(binned_ctx *ctx, const ranks *r, uint32_t thread, uint32_t n_threads,
                       const bvh__task *t, uint32_t cb, uint32_t ce) {
    const uint32_t mid = r->mid, m = r->m;
    const uint32_t b_m = m ? ctx->back_left[m - 1] : t->end;
    for (uint32_t i = cb > mid ? cb : mid; i < ce; ++i) {
        if (!ctx->left[i]) {
            uint32_t to = i > mid ? i - 1 : b_m - 1;
            ctx->boxes[to] = ctx->moved_boxes[i - mid];
            ctx->ids[to] = ctx->moved_ids[i - mid];
        }
    }
    uint32_t kb, ke;
    bvh__chunk(0, m, thread, n_threads, &kb, &ke);
    for (uint32_t k = kb; k < ke; ++k) {
        uint32_t f = ctx->front_right[k], b = ctx->back_left[k];
        uint32_t to = (k == 0 ? t->end : ctx->back_left[k - 1]) - 1;
        ctx->boxes[to] = ctx->boxes[f];
        ctx->ids[to] = ctx->ids[f];
        ctx->boxes[f] = ctx->moved_boxes[b - mid];
        ctx->ids[f] = ctx->moved_ids[b - mid];
    }
}

static uint32_t team_partition(binned_ctx *ctx, bvh__team *team, uint32_t thread,
                               const bvh__task *t, const bvh__binned_cut *cut) {
    const uint32_t n_threads = bvh__team_size(team);
    uint32_t cb, ce;
    bvh__chunk(t->begin, t->end, thread, n_threads, &cb, &ce);
    mark_slice(ctx, &ctx->workers[thread], cb, ce, *cut);
    bvh__team_barrier(team);
    ranks r;
    compute_ranks(ctx, n_threads, t, &r);
    if (thread == 0) {
        stash_team_children(ctx, n_threads, t, r.mid);
    }
    list_slice(ctx, &r, thread, cb, ce);
    bvh__team_barrier(team);
    move_slice(ctx, &r, thread, n_threads, t, cb, ce);
    return r.mid;
}

uint32_t bvh__binned_split_team(void *vctx, bvh__team *team, uint32_t thread, const bvh__task *t) {
    binned_ctx *ctx = vctx;
    const uint32_t n_threads = bvh__team_size(team);
    const uint32_t n = t->end - t->begin;
    if (n == 2) {
        return t->begin + 1;
    }
    /* The steps of binned_split, in its order. */
    const aabb *nb = &ctx->tree->nodes[t->node].box;
    float cmin[3], cmax[3];
    double ext[3];
    int longest = 0;
    for (int k = 0; k < 3; ++k) {
        cmin[k] = nb->min[k];
        cmax[k] = nb->max[k];
        ext[k] = (double)cmax[k] - (double)cmin[k];
        if (ext[k] > ext[longest]) {
            longest = k;
        }
    }
    if (ext[longest] == 0.0) {
        if (thread == 0) {
            if (n / 2 >= 3) {
                bvh__binned_stash(ctx, t->first_child, cmin, cmax);
            }
            if (n - n / 2 >= 3) {
                bvh__binned_stash(ctx, t->first_child + 1, cmin, cmax);
            }
        }
        return t->begin + n / 2;
    }
    if (t->depth >= BVH__BUILD_MAX_DEPTH) {
        return median_by_thread0(ctx, team, thread, t, longest);
    }
    bvh__binned_plan plan;
    bvh__binned_plan_make(ctx, n, cmin, ext, &plan);
    binned_worker *w = &ctx->workers[thread];
    uint32_t cb, ce;
    bvh__chunk(t->begin, t->end, thread, n_threads, &cb, &ce);
    bvh__binned_bin(ctx, w, cb, ce, &plan);
    bvh__team_barrier(team);
    merge_bins(ctx, n_threads, w, plan.nb);
    bvh__binned_best best = bvh__binned_sweep(w, 1, n, &plan);
    if (best.axis < 0) {
        return median_by_thread0(ctx, team, thread, t, longest);
    }
    bvh__binned_cut cut = bvh__binned_cut_make(&plan, best.axis, best.bin);
    /* The first barrier in the partition also keeps the bins until every thread has
     * merged them. */
    return team_partition(ctx, team, thread, t, &cut);
}
