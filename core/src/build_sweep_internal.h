/* The sweep SAH builder's state and helpers, shared by its sort and one-thread split
 * (build_sweep.c) and its team split (build_sweep_team.c). Private to core. */
#ifndef CORE_BUILD_SWEEP_INTERNAL_H
#define CORE_BUILD_SWEEP_INTERNAL_H

#include "build_internal.h"

#include <float.h>

/* The best split so far: the lowest cost, then the best balance, then the first. */
typedef struct bvh__sweep_best {
    double cost;
    int axis; /* -1: none yet */
    uint32_t pos, balance;
} bvh__sweep_best;

/* One thread's part of a team split, read by the others after a barrier. */
typedef struct bvh__sweep_part {
    aabb slice[3];           /* bounds of the thread's slice of order[axis] */
    bvh__sweep_best best[3]; /* the best split among the slice's positions, per axis */
    aabb marked[2][BVH__BUILD_MAX_THREADS]; /* split-axis bounds of each child slice */
} bvh__sweep_part;

typedef struct bvh__sweep_ctx {
    bvh__prim_ref *order[3];
    bvh__prim_ref *scratch; /* by slot */
    /* By primitive id, one array per thread: subtrees built side by side have their
     * ids interleaved, and one shared array had both threads writing the same cache
     * lines at every split. A team split uses thread 0's. */
    uint8_t *left_side[BVH__BUILD_MAX_THREADS];
    double *right_area;     /* by slot */
    bvh__sweep_part *parts; /* by thread */
    /* A team split starts its sweeps from the bounds of every thread's slice of each
     * order. The split (or sort) that made a node records them for it, when the node
     * is large enough to be split by the team (team_min), so that the team split need
     * not read the records once more for them: entry e holds node slice_node[e], and its
     * slices of axis a are slice_box[(3 e + a) n_threads ...]. */
    uint32_t n_threads, team_min;
    uint32_t *slice_node;
    aabb *slice_box;
    uint32_t n_slices, cap_slices;
    int child_slices[2]; /* the current team split's children's entries, -1: none */
} bvh__sweep_ctx;

static inline aabb *bvh__sweep_slices(const bvh__sweep_ctx *ctx, int e, int axis) {
    return ctx->slice_box + ((size_t)e * 3 + (size_t)axis) * ctx->n_threads;
}

/* A new entry for `node` over n records, all its boxes empty; -1 when n is below
 * team_min or the table is full (the team split then bounds its slices itself). */
int bvh__sweep_reserve(bvh__sweep_ctx *ctx, uint32_t node, uint32_t n);

/* *acc grown by b, in scalars (an aabb passed by value was spilled every step). */
static inline void bvh__grow(aabb *acc, const aabb *b) {
    for (int k = 0; k < 3; ++k) {
        acc->min[k] = b->min[k] < acc->min[k] ? b->min[k] : acc->min[k];
        acc->max[k] = b->max[k] > acc->max[k] ? b->max[k] : acc->max[k];
    }
}

/* Bounds the slices of a side [lo, hi) (cut into n_parts by bvh__chunk) from records
 * arriving at consecutive positions, going up or down, into out[]: each slice it
 * reaches is overwritten, the others keep what they held. out NULL: nothing is
 * tracked. */
typedef struct bvh__slice_track {
    aabb *out;
    aabb acc;
    uint32_t lo, hi, n_parts, part;
    uint32_t edge; /* going up: the current slice's end; down: its start */
    int down;
} bvh__slice_track;

static inline uint32_t bvh__slice_edge(const bvh__slice_track *t, uint32_t part, int end) {
    uint32_t cb, ce;
    bvh__chunk(t->lo, t->hi, part, t->n_parts, &cb, &ce);
    return end ? ce : cb;
}

/* Starts tracking at position `first` in [lo, hi) (nothing for an empty side). */
static inline void bvh__track_init(bvh__slice_track *t, aabb *out, uint32_t lo, uint32_t hi,
                                   uint32_t n_parts, uint32_t first, int down) {
    t->out = out;
    t->acc = aabb_empty();
    t->lo = lo;
    t->hi = hi;
    t->n_parts = n_parts;
    t->down = down;
    if (!out || lo >= hi) {
        t->out = NULL;
        return;
    }
    t->part = down ? n_parts - 1 : 0;
    t->edge = bvh__slice_edge(t, t->part, !down);
    while (down ? first < t->edge : first >= t->edge) {
        t->part = down ? t->part - 1 : t->part + 1;
        t->edge = bvh__slice_edge(t, t->part, !down);
    }
}

static inline void bvh__track_add(bvh__slice_track *t, uint32_t pos, const aabb *b) {
    if (!t->out) {
        return;
    }
    while (t->down ? pos < t->edge : pos >= t->edge) {
        t->out[t->part] = t->acc;
        t->acc = aabb_empty();
        t->part = t->down ? t->part - 1 : t->part + 1;
        t->edge = bvh__slice_edge(t, t->part, !t->down);
    }
    bvh__grow(&t->acc, b);
}

static inline void bvh__track_end(bvh__slice_track *t) {
    if (t->out) {
        t->out[t->part] = t->acc;
    }
}

/* The centroid extents of [begin, end) per axis, from the sorted orders; returns the
 * longest axis. */
static inline int bvh__sweep_extents(const bvh__sweep_ctx *ctx, uint32_t begin, uint32_t end,
                                     double extent[3]) {
    int longest = 0;
    for (int a = 0; a < 3; ++a) {
        extent[a] = (double)bvh__ref_centroid(&ctx->order[a][end - 1], a) -
                    (double)bvh__ref_centroid(&ctx->order[a][begin], a);
        if (extent[a] > extent[longest]) {
            longest = a;
        }
    }
    return longest;
}

/* ---- Shared steps (build_sweep.c). ---- */

/* Evaluates the split positions [ib, ie) of order[a] over [begin, end), ib > begin,
 * from the bounds `left` of at least [begin, ib - 1) (at most [begin, ib)) and `right`
 * of [ie, end), into *best. */
void bvh__sweep_positions(bvh__sweep_ctx *ctx, int a, uint32_t begin, uint32_t end, uint32_t ib,
                          uint32_t ie, const aabb *left, const aabb *right, bvh__sweep_best *best);

/* The bounds of ord[cb, ce). */
aabb bvh__sweep_bounds(const bvh__prim_ref *ord, uint32_t cb, uint32_t ce);

/* The split of t by every thread of team together (bvh__builder_ops.split_team).
 * Defined in build_sweep_team.c. */
uint32_t bvh__sweep_split_team(void *vctx, bvh__team *team, uint32_t thread, const bvh__task *t);

#endif
