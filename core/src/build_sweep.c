/* Full-sweep SAH builder: at every node, every split position between consecutive
 * centroids on each of the three axes is evaluated exactly.
 *
 * The primitives are sorted by centroid once per axis (radix sort, ties by id) into
 * three arrays of (box, id) records, and each split partitions the other two arrays
 * stably, so every node costs O(n) sequential work and the build O(n log n).
 *
 * On a team: two axes are sorted at once, one thread each, and the third by slices
 * (per-slice digit counts, one stable scatter); the nodes near the root are split by
 * all threads together and the rest one thread per subtree (build_tree.c). A team
 * split sweeps each axis by slices: every thread bounds its slice first, so that each
 * can start its right-to-left and left-to-right sweeps from the bounds of the slices
 * after and before it. Bounds are mins and maxes, and the best split is the first in
 * the serial visiting order with the lowest (cost, balance), which slices combined in
 * order find as well: the split is the one-thread split.
 * Scratch is indexed by slot, so concurrent subtrees never share any. */
#include "build_sweep_internal.h"

#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#define RADIX_BITS    11
#define RADIX_BUCKETS (1u << RADIX_BITS)

typedef bvh__sweep_ctx sweep_ctx;
typedef bvh__sweep_best sweep_best;

/* ---- The sort. ---- */

/* Key and id buffers of one radix sort: 4 arrays of n + 1. They live in memory the
 * build fills later anyway (the scratch records, and order[2] before its own sort),
 * so the sort touches no fresh pages of its own: a first touch costs microseconds a
 * page on the build machines. */
typedef struct sort_buffers {
    uint32_t *keys[2], *ids[2];
} sort_buffers;

typedef struct sort_job {
    bvh__team *team;
    uint32_t n_parts, n;
    const aabb *boxes;
    sort_buffers buf[2];
    uint32_t *counts;  /* RADIX_BUCKETS per thread */
    uint32_t *offsets; /* RADIX_BUCKETS per thread */
    sweep_ctx *ctx;
    int root_slices; /* the root's slice entry, -1: none */
} sort_job;

static sort_buffers buffers_in(void *mem, uint32_t n) {
    uint32_t *u = mem;
    size_t n1 = (size_t)n + 1;
    sort_buffers b = {{u, u + n1}, {u + 2 * n1, u + 3 * n1}};
    return b;
}

/* One stable scatter by the digit at `shift` of part `part` of n_parts, [cb, ce), from
 * (ka, ia) into (kb, ib): bucket b of a part starts after every part's smaller buckets
 * and the earlier parts' bucket b, which is where a serial pass puts it. `team` is the
 * parts' team, NULL for one part; `count0` the first part's count row. */
static void radix_pass(sort_job *job, bvh__team *team, uint32_t *count0, uint32_t part,
                       uint32_t n_parts, uint32_t cb, uint32_t ce, int shift, const uint32_t *ka,
                       const uint32_t *ia, uint32_t *kb, uint32_t *ib) {
    uint32_t *count = count0 + (size_t)part * RADIX_BUCKETS;
    uint32_t *off = job->offsets + (size_t)(count0 - job->counts) + (size_t)part * RADIX_BUCKETS;
    memset(count, 0, sizeof(uint32_t) * RADIX_BUCKETS);
    for (uint32_t i = cb; i < ce; ++i) {
        ++count[(ka[i] >> shift) & (RADIX_BUCKETS - 1)];
    }
    bvh__team_barrier(team);
    uint32_t running = 0;
    for (uint32_t b = 0; b < RADIX_BUCKETS; ++b) {
        uint32_t total = 0, before = 0;
        for (uint32_t u = 0; u < n_parts; ++u) {
            uint32_t c = count0[(size_t)u * RADIX_BUCKETS + b];
            total += c;
            before += u < part ? c : 0;
        }
        off[b] = running + before;
        running += total;
    }
    for (uint32_t i = cb; i < ce; ++i) {
        uint32_t pos = off[(ka[i] >> shift) & (RADIX_BUCKETS - 1)]++;
        kb[pos] = ka[i];
        ib[pos] = ia[i];
    }
    /* The next pass reads the whole output and rewrites the counts. */
    bvh__team_barrier(team);
}

/* Sorts axis a into job->order[a] (centroid, ties by id: a stable LSD radix sort from
 * the id order), as part `part` of n_parts working on slices together. */
static void sort_axis(sort_job *job, bvh__team *team, uint32_t part, uint32_t n_parts, int a,
                      const sort_buffers *buf) {
    /* A thread alone (team NULL; `part` is its thread) counts in its own row. */
    uint32_t *count0 = job->counts + (team ? 0 : (size_t)part * RADIX_BUCKETS);
    if (!team) {
        part = 0;
        n_parts = 1;
    }
    uint32_t cb, ce;
    bvh__chunk(0, job->n, part, n_parts, &cb, &ce);
    uint32_t *ka = buf->keys[0], *kb = buf->keys[1];
    uint32_t *ia = buf->ids[0], *ib = buf->ids[1];
    for (uint32_t i = cb; i < ce; ++i) {
        const aabb *b = &job->boxes[i];
        ka[i] = bvh__float_key(0.5f * b->min[a] + 0.5f * b->max[a]);
        ia[i] = i;
    }
    for (int shift = 0; shift < 32; shift += RADIX_BITS) {
        radix_pass(job, team, count0, part, n_parts, cb, ce, shift, ka, ia, kb, ib);
        uint32_t *t = ka;
        ka = kb;
        kb = t;
        t = ia;
        ia = ib;
        ib = t;
    }
    bvh__prim_ref *ord = job->ctx->order[a];
    bvh__slice_track track;
    aabb *out = job->root_slices >= 0 ? bvh__sweep_slices(job->ctx, job->root_slices, a) : NULL;
    /* The gather's slices are the root's: its one part, or all of them for a thread
     * alone. */
    bvh__track_init(&track, out, 0, job->n, job->ctx->n_threads, cb, 0);
    for (uint32_t i = cb; i < ce; ++i) {
        ord[i].box = job->boxes[ia[i]];
        ord[i].id = ia[i];
        bvh__track_add(&track, i, &ord[i].box);
    }
    if (cb < ce) {
        bvh__track_end(&track);
    }
}

/* Axes 0 and 1 whole, one thread each (no barriers, no buckets shared between
 * threads), then axis 2 by slices on every thread. */
static void sort_main(void *arg, uint32_t thread) {
    sort_job *job = arg;
    if (job->n_parts == 1) {
        sort_axis(job, NULL, 0, 1, 0, &job->buf[0]);
        sort_axis(job, NULL, 0, 1, 1, &job->buf[1]);
    } else if (thread < 2) {
        /* Thread 1's buffers are order[2], which only the last sort fills. */
        sort_axis(job, NULL, thread, 1, (int)thread, &job->buf[thread]);
    }
    bvh__team_barrier(job->team);
    sort_axis(job, job->team, thread, job->n_parts, 2, &job->buf[0]);
}

static bo_status sort_orders(const bvh_tree *tree, bvh__team *team, sweep_ctx *ctx, bo_error *err) {
    sort_job job;
    job.team = team;
    job.n_parts = bvh__team_size(team);
    job.n = tree->n_prims;
    job.boxes = tree->prim_boxes;
    job.ctx = ctx;
    job.root_slices = team ? bvh__sweep_reserve(ctx, 0, job.n) : -1;
    /* 16 bytes a primitive in records of 28. */
    job.buf[0] = buffers_in(ctx->scratch, job.n);
    job.buf[1] = buffers_in(ctx->order[2], job.n);
    uint32_t *counts = malloc(sizeof(uint32_t) * 2 * RADIX_BUCKETS * job.n_parts);
    if (!counts) {
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the sweep builder's sort");
    }
    job.counts = counts;
    job.offsets = counts + (size_t)RADIX_BUCKETS * job.n_parts;
    bvh__team_run(team, sort_main, &job);
    free(counts);
    return BO_OK;
}

/* ---- Splitting. ---- */

/* Evaluates the split positions i in [ib, ie) of order[a] over the node [begin, end),
 * ib > begin: right_area[i] first, from `right` (the bounds of [ie, end)), then the
 * costs left to right from `left` (the bounds of at least [begin, ib - 1), at most
 * [begin, ib)). The accumulators live in scalars so that they stay in registers (an
 * aabb struct was spilled to the stack every step). */
static inline void sweep_positions(sweep_ctx *ctx, int a, uint32_t begin, uint32_t end, uint32_t ib,
                                   uint32_t ie, const aabb *left, const aabb *right,
                                   sweep_best *best) {
    const bvh__prim_ref *ord = ctx->order[a];
    double *right_area = ctx->right_area;
    const uint32_t n = end - begin;
    float x0 = right->min[0], y0 = right->min[1], z0 = right->min[2];
    float x1 = right->max[0], y1 = right->max[1], z1 = right->max[2];
    for (uint32_t i = ie; i-- > ib;) {
        const aabb *b = &ord[i].box;
        x0 = b->min[0] < x0 ? b->min[0] : x0;
        y0 = b->min[1] < y0 ? b->min[1] : y0;
        z0 = b->min[2] < z0 ? b->min[2] : z0;
        x1 = b->max[0] > x1 ? b->max[0] : x1;
        y1 = b->max[1] > y1 ? b->max[1] : y1;
        z1 = b->max[2] > z1 ? b->max[2] : z1;
        double dx = (double)x1 - (double)x0, dy = (double)y1 - (double)y0;
        double dz = (double)z1 - (double)z0;
        right_area[i] = dx * dy + dy * dz + dz * dx;
    }
    x0 = left->min[0], y0 = left->min[1], z0 = left->min[2];
    x1 = left->max[0], y1 = left->max[1], z1 = left->max[2];
    for (uint32_t i = ib; i < ie; ++i) {
        const aabb *b = &ord[i - 1].box;
        x0 = b->min[0] < x0 ? b->min[0] : x0;
        y0 = b->min[1] < y0 ? b->min[1] : y0;
        z0 = b->min[2] < z0 ? b->min[2] : z0;
        x1 = b->max[0] > x1 ? b->max[0] : x1;
        y1 = b->max[1] > y1 ? b->max[1] : y1;
        z1 = b->max[2] > z1 ? b->max[2] : z1;
        double dx = (double)x1 - (double)x0, dy = (double)y1 - (double)y0;
        double dz = (double)z1 - (double)z0;
        double cost =
            (dx * dy + dy * dz + dz * dx) * (double)(i - begin) + right_area[i] * (double)(end - i);
        if (best->axis < 0 || cost <= best->cost) {
            uint32_t l = i - begin;
            uint32_t balance = l > n / 2 ? l - n / 2 : n / 2 - l;
            if (best->axis < 0 || cost < best->cost || balance < best->balance) {
                best->cost = cost;
                best->axis = a;
                best->pos = i;
                best->balance = balance;
            }
        }
    }
}

void bvh__sweep_positions(sweep_ctx *ctx, int a, uint32_t begin, uint32_t end, uint32_t ib,
                          uint32_t ie, const aabb *left, const aabb *right, sweep_best *best) {
    sweep_positions(ctx, a, begin, end, ib, ie, left, right, best);
}

aabb bvh__sweep_bounds(const bvh__prim_ref *ord, uint32_t cb, uint32_t ce) {
    aabb b = aabb_empty();
    for (uint32_t i = cb; i < ce; ++i) {
        bvh__grow(&b, &ord[i].box);
    }
    return b;
}

int bvh__sweep_reserve(sweep_ctx *ctx, uint32_t node, uint32_t n) {
    if (n < 2 || n < ctx->team_min || ctx->n_slices == ctx->cap_slices) {
        return -1;
    }
    int e = (int)ctx->n_slices++;
    ctx->slice_node[e] = node;
    aabb *b = bvh__sweep_slices(ctx, e, 0);
    for (uint32_t i = 0; i < 3 * ctx->n_threads; ++i) {
        b[i] = aabb_empty();
    }
    return e;
}

/* Moves the records marked left (by id in side) to the front of order[begin, end),
 * keeping order, through buf, which holds min(left, right) records. */
static void stable_partition(const uint8_t *side, bvh__prim_ref *order, uint32_t begin,
                             uint32_t mid, uint32_t end, bvh__prim_ref *buf) {
    if (end - mid <= mid - begin) {
        uint32_t w = begin, r = 0;
        for (uint32_t i = begin; i < end; ++i) {
            if (side[order[i].id]) {
                order[w++] = order[i];
            } else {
                buf[r++] = order[i];
            }
        }
        memcpy(order + w, buf, sizeof(bvh__prim_ref) * r);
    } else {
        uint32_t w = end, l = mid - begin;
        for (uint32_t i = end; i-- > begin;) {
            if (side[order[i].id]) {
                buf[--l] = order[i];
            } else {
                order[--w] = order[i];
            }
        }
        memcpy(order + begin, buf, sizeof(bvh__prim_ref) * (mid - begin));
    }
}

static void mark_left(const bvh__prim_ref *ord, uint8_t *side, uint32_t cb, uint32_t ce,
                      uint32_t pos) {
    for (uint32_t i = cb; i < ce; ++i) {
        side[ord[i].id] = i < pos;
    }
}

static uint32_t sweep_split(void *vctx, uint32_t worker, const bvh__task *t) {
    sweep_ctx *ctx = vctx;
    uint8_t *side = ctx->left_side[worker];
    const uint32_t begin = t->begin, end = t->end, n = end - begin;
    double extent[3];
    int longest = bvh__sweep_extents(ctx, begin, end, extent);
    sweep_best best = {0.0, -1, begin + n / 2, UINT32_MAX};
    if (extent[longest] > 0.0 && t->depth < BVH__BUILD_MAX_DEPTH) {
        aabb none = aabb_empty();
        for (int a = 0; a < 3; ++a) {
            if (extent[a] != 0.0) { /* the order along a flat axis is only the id order */
                sweep_positions(ctx, a, begin, end, begin + 1, end, &none, &none, &best);
            }
        }
    }
    if (best.axis < 0) {
        /* Coincident centroids or the depth cap: object median on the longest axis,
         * which the sorted order gives for free. */
        best.axis = longest;
        best.pos = begin + n / 2;
    }
    mark_left(ctx->order[best.axis], side, begin, end, best.pos);
    for (int a = 0; a < 3; ++a) {
        if (a != best.axis) {
            stable_partition(side, ctx->order[a], begin, best.pos, end, ctx->scratch + begin);
        }
    }
    return best.pos;
}

static aabb sweep_leaf_box(const void *vctx, uint32_t slot) {
    const sweep_ctx *ctx = vctx;
    return ctx->order[0][slot].box;
}

typedef struct ids_job {
    bvh_tree *tree;
    const bvh__prim_ref *order;
    uint32_t n_parts;
} ids_job;

/* Every single-primitive range holds the same record in all three arrays. */
static void write_ids_part(void *arg, uint32_t thread) {
    ids_job *job = arg;
    uint32_t cb, ce;
    bvh__chunk(0, job->tree->n_prims, thread, job->n_parts, &cb, &ce);
    for (uint32_t i = cb; i < ce; ++i) {
        job->tree->prim_idx[i] = job->order[i].id;
    }
}

bo_status bvh__build_sweep(bvh_tree *tree, const bvh_build_config *cfg, const bvh__build_par *par,
                           bo_error *err) {
    (void)cfg;
    const uint32_t n = tree->n_prims;
    const size_t n1 = (size_t)n + 1;
    bvh__team *team = par->team && n >= par->tuning.par_min ? par->team : NULL;
    bo_status st = BO_OK;
    sweep_ctx ctx = {0};
    for (int a = 0; a < 3; ++a) {
        ctx.order[a] = malloc(sizeof(bvh__prim_ref) * n1);
    }
    ctx.scratch = malloc(sizeof(bvh__prim_ref) * n1);
    ctx.right_area = malloc(sizeof(double) * n1);
    ctx.n_threads = bvh__team_size(team);
    bool sides = true;
    for (uint32_t w = 0; w < ctx.n_threads; ++w) {
        ctx.left_side[w] = malloc(n1);
        sides = sides && ctx.left_side[w];
    }
    ctx.team_min = par->tuning.team_min;
    ctx.parts = malloc(sizeof(bvh__sweep_part) * ctx.n_threads);
    if (team) {
        ctx.cap_slices = 2 * BVH__TEAM_SPLITS_MAX + 1;
        ctx.slice_node = malloc(sizeof(uint32_t) * ctx.cap_slices);
        ctx.slice_box = malloc(sizeof(aabb) * 3 * ctx.n_threads * ctx.cap_slices);
    }
    if (!ctx.order[0] || !ctx.order[1] || !ctx.order[2] || !ctx.scratch || !sides ||
        !ctx.right_area || !ctx.parts || (team && (!ctx.slice_node || !ctx.slice_box))) {
        st = bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the sweep builder's state");
        goto done;
    }
    st = sort_orders(tree, team, &ctx, err);
    if (st != BO_OK) {
        goto done;
    }
    bvh__builder_ops ops = {&ctx, sweep_split, bvh__sweep_split_team, sweep_leaf_box};
    st = bvh__build_tree(tree, &ops, team, &par->tuning, err);
    if (st == BO_OK) {
        ids_job job = {tree, ctx.order[0], bvh__team_size(team)};
        bvh__team_run(team, write_ids_part, &job);
    }
done:
    free(ctx.slice_box);
    free(ctx.slice_node);
    free(ctx.parts);
    free(ctx.right_area);
    for (uint32_t w = 0; w < ctx.n_threads; ++w) {
        free(ctx.left_side[w]);
    }
    free(ctx.scratch);
    for (int a = 0; a < 3; ++a) {
        free(ctx.order[a]);
    }
    return st;
}
