/* The sweep builder's team split: one node split by every thread of a team, with the
 * result of the one-thread split (build_sweep.c).
 *
 * Sweep: each thread takes the positions of its slice of each order, starting its
 * right-to-left sweep from the bounds of the slices after it and its left-to-right
 * sweep from those before it. The slice bounds come from the split that made the node
 * (or from the sort, for the root), recorded while it partitioned; only a node without
 * them costs a pass to bound them. Each thread keeps the best of its positions (the
 * serial rule: lowest cost, then balance, then first), and every thread combines them
 * in the serial visiting order, axis by axis and slice by slice: the serial choice.
 *
 * Partition: the threads mark the sides of their slices of the split axis (bounding the
 * children's slices of it on the way), then the two other orders are partitioned
 * stably, one thread each (bounding their children's slices), through disjoint halves
 * of the node's scratch. */
#include "build_sweep_internal.h"

#include <stdbool.h>
#include <string.h>

typedef bvh__sweep_ctx sweep_ctx;
typedef bvh__sweep_best sweep_best;

static bool better(const sweep_best *c, const sweep_best *best) {
    return c->axis >= 0 && (best->axis < 0 || c->cost < best->cost ||
                            (c->cost == best->cost && c->balance < best->balance));
}

static int find_slices(const sweep_ctx *ctx, uint32_t node) {
    for (uint32_t e = 0; e < ctx->n_slices; ++e) {
        if (ctx->slice_node[e] == node) {
            return (int)e;
        }
    }
    return -1;
}

/* The bounds of thread u's slice of order[a] over t. */
static const aabb *slice_of(const sweep_ctx *ctx, int e, int a, uint32_t u) {
    return e >= 0 ? &bvh__sweep_slices(ctx, e, a)[u] : &ctx->parts[u].slice[a];
}

static sweep_best team_sweep(sweep_ctx *ctx, bvh__team *team, uint32_t thread, const bvh__task *t,
                             const double extent[3], uint32_t cb, uint32_t ce) {
    const uint32_t n_threads = bvh__team_size(team);
    bvh__sweep_part *p = &ctx->parts[thread];
    /* The same entry (or none) on every thread: the table changes only between splits. */
    int e = find_slices(ctx, t->node);
    if (e < 0) {
        for (int a = 0; a < 3; ++a) {
            p->slice[a] =
                extent[a] != 0.0 ? bvh__sweep_bounds(ctx->order[a], cb, ce) : aabb_empty();
        }
        bvh__team_barrier(team);
    }
    for (int a = 0; a < 3; ++a) {
        p->best[a] = (sweep_best){0.0, -1, 0, UINT32_MAX};
        if (extent[a] == 0.0) {
            continue;
        }
        aabb left = aabb_empty(), right = aabb_empty();
        for (uint32_t u = 0; u < n_threads; ++u) {
            if (u != thread) {
                bvh__grow(u < thread ? &left : &right, slice_of(ctx, e, a, u));
            }
        }
        uint32_t ib = cb > t->begin + 1 ? cb : t->begin + 1;
        if (ib < ce) {
            bvh__sweep_positions(ctx, a, t->begin, t->end, ib, ce, &left, &right, &p->best[a]);
        }
    }
    bvh__team_barrier(team);
    sweep_best best = {0.0, -1, 0, UINT32_MAX};
    for (int a = 0; a < 3; ++a) {
        for (uint32_t u = 0; u < n_threads; ++u) {
            if (better(&ctx->parts[u].best[a], &best)) {
                best = ctx->parts[u].best[a];
            }
        }
    }
    return best;
}

/* Marks [cb, ce) of order[axis] left of pos or not, bounding the records of each child
 * slice met into marked[child][slice] when marked is not NULL. */
static void mark_slice(sweep_ctx *ctx, int axis, const bvh__task *t, uint32_t pos, uint32_t cb,
                       uint32_t ce, aabb (*marked)[BVH__BUILD_MAX_THREADS]) {
    const bvh__prim_ref *ord = ctx->order[axis];
    for (int side = 0; side < 2; ++side) {
        uint32_t lo = side ? pos : t->begin, hi = side ? t->end : pos;
        uint32_t from = cb > lo ? cb : lo, to = ce < hi ? ce : hi;
        if (from >= to) {
            continue;
        }
        bvh__slice_track track;
        bvh__track_init(&track, marked ? marked[side] : NULL, lo, hi, ctx->n_threads, from, 0);
        for (uint32_t i = from; i < to; ++i) {
            ctx->left_side[0][ord[i].id] = side == 0;
            bvh__track_add(&track, i, &ord[i].box);
        }
        bvh__track_end(&track);
    }
}

/* The stable partition of order[begin, end) at mid through buf (which holds the smaller
 * side), bounding the children's slices into lout and rout (NULL: not). */
static void partition_tracked(const sweep_ctx *ctx, bvh__prim_ref *order, uint32_t begin,
                              uint32_t mid, uint32_t end, bvh__prim_ref *buf, aabb *lout,
                              aabb *rout) {
    const uint32_t n_parts = ctx->n_threads;
    bvh__slice_track lt, rt;
    if (end - mid <= mid - begin) {
        bvh__track_init(&lt, lout, begin, mid, n_parts, begin, 0);
        bvh__track_init(&rt, rout, mid, end, n_parts, mid, 0);
        uint32_t w = begin, r = 0;
        for (uint32_t i = begin; i < end; ++i) {
            if (ctx->left_side[0][order[i].id]) {
                order[w] = order[i];
                bvh__track_add(&lt, w, &order[w].box);
                ++w;
            } else {
                buf[r] = order[i];
                bvh__track_add(&rt, mid + r, &buf[r].box);
                ++r;
            }
        }
        memcpy(order + w, buf, sizeof(bvh__prim_ref) * r);
    } else {
        bvh__track_init(&lt, lout, begin, mid, n_parts, mid - 1, 1);
        bvh__track_init(&rt, rout, mid, end, n_parts, end - 1, 1);
        uint32_t w = end, l = mid - begin;
        for (uint32_t i = end; i-- > begin;) {
            if (ctx->left_side[0][order[i].id]) {
                buf[--l] = order[i];
                bvh__track_add(&lt, begin + l, &buf[l].box);
            } else {
                order[--w] = order[i];
                bvh__track_add(&rt, w, &order[w].box);
            }
        }
        memcpy(order + begin, buf, sizeof(bvh__prim_ref) * (mid - begin));
    }
    bvh__track_end(&lt);
    bvh__track_end(&rt);
}

static void team_partition(sweep_ctx *ctx, bvh__team *team, uint32_t thread, const bvh__task *t,
                           int axis, uint32_t pos, uint32_t cb, uint32_t ce) {
    const uint32_t n_threads = bvh__team_size(team), n = t->end - t->begin;
    /* Decided alike on every thread; thread 0 alone writes the table, and the others
     * read its entries after the barrier. */
    bool track = pos - t->begin >= ctx->team_min || t->end - pos >= ctx->team_min;
    if (thread == 0) {
        ctx->child_slices[0] = bvh__sweep_reserve(ctx, t->first_child, pos - t->begin);
        ctx->child_slices[1] = bvh__sweep_reserve(ctx, t->first_child + 1, t->end - pos);
    }
    aabb(*marked)[BVH__BUILD_MAX_THREADS] = ctx->parts[thread].marked;
    if (track) {
        for (uint32_t u = 0; u < n_threads; ++u) {
            marked[0][u] = aabb_empty();
            marked[1][u] = aabb_empty();
        }
    }
    mark_slice(ctx, axis, t, pos, cb, ce, track ? marked : NULL);
    bvh__team_barrier(team);
    int entry[2] = {ctx->child_slices[0], ctx->child_slices[1]};
    if (thread == 0) {
        for (int side = 0; side < 2; ++side) {
            if (entry[side] < 0) {
                continue;
            }
            aabb *out = bvh__sweep_slices(ctx, entry[side], axis);
            for (uint32_t u = 0; u < n_threads; ++u) {
                for (uint32_t v = 0; v < n_threads; ++v) {
                    bvh__grow(&out[u], &ctx->parts[v].marked[side][u]);
                }
            }
        }
    }
    /* Each side buffers its smaller part, at most n / 2 records. */
    int job = 0;
    for (int a = 0; a < 3; ++a) {
        if (a == axis) {
            continue;
        }
        if ((uint32_t)job % n_threads == thread) {
            bvh__prim_ref *buf = ctx->scratch + t->begin + (job == 0 ? 0 : n / 2);
            aabb *lout = entry[0] >= 0 ? bvh__sweep_slices(ctx, entry[0], a) : NULL;
            aabb *rout = entry[1] >= 0 ? bvh__sweep_slices(ctx, entry[1], a) : NULL;
            partition_tracked(ctx, ctx->order[a], t->begin, pos, t->end, buf, lout, rout);
        }
        ++job;
    }
}

uint32_t bvh__sweep_split_team(void *vctx, bvh__team *team, uint32_t thread, const bvh__task *t) {
    sweep_ctx *ctx = vctx;
    const uint32_t n_threads = bvh__team_size(team);
    const uint32_t begin = t->begin, end = t->end, n = end - begin;
    uint32_t cb, ce;
    bvh__chunk(begin, end, thread, n_threads, &cb, &ce);
    double extent[3];
    int longest = bvh__sweep_extents(ctx, begin, end, extent);
    sweep_best best = {0.0, -1, 0, UINT32_MAX};
    if (extent[longest] > 0.0 && t->depth < BVH__BUILD_MAX_DEPTH) {
        best = team_sweep(ctx, team, thread, t, extent, cb, ce);
    }
    if (best.axis < 0) {
        /* Coincident centroids or the depth cap, as on one thread. */
        best.axis = longest;
        best.pos = begin + n / 2;
    }
    /* The sweep's last barrier keeps right_area until every thread is done with it. */
    team_partition(ctx, team, thread, t, best.axis, best.pos, cb, ce);
    return best.pos;
}
