/* Internals of the insertion optimizer shared by optimize*.c and white-box tests. */
#ifndef CORE_OPTIMIZE_INTERNAL_H
#define CORE_OPTIMIZE_INTERNAL_H

#include "bvh_internal.h"
#include "core/optimize.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

/* splitmix64: small, seedable, and the same on every platform. */
static inline uint64_t bvh__rng_next(uint64_t *state) {
    uint64_t z = (*state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* Uniform in [0, n) (n > 0); the tiny modulo bias does not matter here. */
static inline uint32_t bvh__rng_below(uint64_t *state, uint32_t n) {
    return (uint32_t)(bvh__rng_next(state) % n);
}

/* aabb_area(b), bit for bit, in SSE2 lanes where there are some (every x86-64): the
 * optimizer asks for areas in all of its loops. The box is read as two overlapping
 * loads, (min0, min1, min2, max0) and (min2, max0, max1, max2), inside the aabb. */
static inline double bvh__box_area(const aabb *b) {
#if defined(__SSE2__)
    __m128 lo = _mm_loadu_ps(&b->min[0]);
    __m128 hi = _mm_loadu_ps(&b->min[2]);
    __m128 mx = _mm_shuffle_ps(hi, hi, _MM_SHUFFLE(0, 3, 2, 1));
    if (_mm_movemask_ps(_mm_cmpgt_ps(lo, mx)) & 7) {
        return 0.0; /* empty */
    }
    __m128d d01 = _mm_sub_pd(_mm_cvtps_pd(mx), _mm_cvtps_pd(lo));
    __m128d d2 = _mm_sub_sd(_mm_cvtss_sd(d01, _mm_movehl_ps(mx, mx)),
                            _mm_cvtss_sd(d01, _mm_movehl_ps(lo, lo)));
    double dx = _mm_cvtsd_f64(d01);
    double dy = _mm_cvtsd_f64(_mm_unpackhi_pd(d01, d01));
    double dz = _mm_cvtsd_f64(d2);
    return 2.0 * (dx * dy + dy * dz + dz * dx);
#else
    return aabb_area(b);
#endif
}

static inline double bvh__node_area(const bvh_node *n) {
    return bvh__box_area(&n->box);
}

/* The end-point grid of the SAH-EP objective (optimize_endpoints_internal.h). Where a
 * pointer to one is NULL, the SAH objective runs, on areas. */
typedef struct bvh__ep_grid bvh__ep_grid;

/* Min-heap entry of the reinsertion search. */
typedef struct bvh__heap_entry {
    double induced;
    uint32_t node;
} bvh__heap_entry;

/* Scratch the search reuses: no allocation per move. */
typedef struct bvh__search_heap {
    bvh__heap_entry *items;
    uint32_t n, cap;
} bvh__search_heap;

/* Finds the node Y of `tree` that minimises the growth of the summed inner-node area
 * when a new node joins Y and a subtree with box x (x is not in the tree):
 *   SA(Y u x) + sum over ancestors A of Y of [SA(A u x) - SA(A)].
 * Best-first branch and bound over induced cost; exact. Returns Y and, in *cost, the
 * growth. heap must have room for tree->n_nodes entries. */
uint32_t bvh__find_insertion(const bvh_tree *tree, const aabb *x, bvh__search_heap *heap,
                             double *cost);
/* The same search, started with the cost at node `hint` (BVH_NONE: none) as its bound:
 * the result is as exact, and `hint` is returned unless some node is strictly better.
 * A good hint (the place a subtree was just taken from) prunes most of the queue. */
uint32_t bvh__find_insertion_from(const bvh_tree *tree, const aabb *x, uint32_t hint,
                                  bvh__search_heap *heap, double *cost);
/* bvh__find_insertion_from with the SAH-EP measure m' of ep in place of the area (m'
 * grows with the box, so the bounds hold and the result is as exact); *cost in m'
 * units. A separate instantiation, so the SAH search pays nothing for it. */
uint32_t bvh__find_insertion_ep_from(const bvh_tree *tree, const bvh__ep_grid *ep, const aabb *x,
                                     uint32_t hint, bvh__search_heap *heap, double *cost);

/* One link record of the undo log. */
typedef struct bvh__link_save {
    uint32_t node, parent, child0, child1;
} bvh__link_save;

#define BVH__UNDO_MAX 16

/* One box record of the undo log. */
typedef struct bvh__box_save {
    aabb box;
    uint32_t node;
} bvh__box_save;

/* Room of the box log: three walks to the root and the two free nodes per move. */
#define BVH__BOX_LOG_MAX 4096u

/* The SAH leaf collapse's plan (collapse.h) kept for every node while nodes move: the
 * primitive count of each subtree and its area-weighted cost after the collapse, so the
 * collapsed cost of the whole tree is cost[root] / SA(root) at any time. A move changes
 * only the nodes on the root paths of the nodes it relinks, so only those are recomputed
 * (bottom-up, by the same formula as bvh__collapse_cost: the values are bit-identical to
 * a collapse plan from scratch). */
typedef struct bvh__collapsed_costs {
    uint32_t *count;
    double *cost;
    uint32_t *mark;        /* stamp of the last update that visited the node */
    uint32_t *stack;       /* the nodes the last update visited, breadth first */
    uint32_t *saved_count; /* their values before it, by visiting slot */
    double *saved_cost;
    uint32_t n_visited;
    uint32_t stamp;
    uint32_t max_leaf;
    double ct, ci;
} bvh__collapsed_costs;

/* Allocates the arrays for tree->n_nodes nodes and computes every node. area: the
 * nodes' areas by id, or NULL (computed). */
bo_status bvh__ccost_init(bvh__collapsed_costs *cc, const bvh_tree *tree,
                          const bvh_collapse_config *cfg, const double *area, bo_error *err);
void bvh__ccost_free(bvh__collapsed_costs *cc);
/* Recomputes the nodes on the root paths of nodes[0, n) (BVH_NONE entries skipped;
 * n <= BVH__UNDO_MAX, the nodes a move relinked), remembering their old values. */
void bvh__ccost_update(bvh__collapsed_costs *cc, const bvh_tree *tree, const uint32_t *nodes,
                       uint32_t n);
/* Puts back the values the last update replaced: after a move is undone, the tree is
 * the one before it, and so are these. */
void bvh__ccost_restore(bvh__collapsed_costs *cc);
/* The collapsed cost of the tree as it stands (normalised by the root's area). */
double bvh__ccost_value(const bvh__collapsed_costs *cc, const bvh_tree *tree);

/* The nodes whose selection measure may have changed since the last measure-based
 * selection: every node on the root path of a node a kept move relinked (their boxes,
 * their children's boxes or their links changed), and every node whose settled mark
 * changed. A walk up stops at a node already listed (its path to the root is). */
typedef struct bvh__dirty_set {
    uint32_t *ids;
    uint32_t *mark; /* == stamp: listed */
    uint32_t n, stamp;
    bool all;       /* everything (at the start, and after the root changed) */
} bvh__dirty_set;

static inline void bvh__dirty_add_path(bvh__dirty_set *d, const bvh_tree *tree, uint32_t id) {
    for (uint32_t i = id; i != BVH_NONE && d->mark[i] != d->stamp; i = tree->nodes[i].parent) {
        d->mark[i] = d->stamp;
        d->ids[d->n++] = i;
    }
}

/* The remove-and-reinsert move on inner node n_idx (which needs a grandparent).
 * Returns the change of the summed inner-node area; *applied is false when the move
 * was not possible. Without cc, a move that raises the area sum is undone (returned
 * change 0, *kept false). With cc (kept up to date by the move), a move is kept when it
 * lowers the collapsed cost, or leaves it equal without raising the area sum; otherwise
 * it is undone. */
typedef struct bvh__mover {
    bvh__search_heap heap;
    bvh__link_save undo[BVH__UNDO_MAX];
    uint32_t n_undo;
    /* The boxes the move overwrote, oldest first, so an undone move puts them back
     * instead of refitting every logged node's root path. NULL (or a move that
     * overflows cap_box): the undo refits, which gives the same boxes on a tree whose
     * boxes are the unions of their children's (every builder's output, and what the
     * moves keep). */
    bvh__box_save *box_log;
    uint32_t n_box, cap_box;
    bvh__collapsed_costs *cc; /* NULL: judge moves by the area sum alone */
    /* By node id: the node's area when a move of it last changed nothing (undone, or
     * kept without lowering either cost), else -1. A node whose area still equals it is
     * "settled": the measure-based selection passes it over until its box changes.
     * NULL: not kept. */
    double *settled;
    bvh__dirty_set *dirty; /* NULL: no measure-based selection to keep up to date */
    /* SAH_EP: every area above (the changes returned, the settled marks, which child
     * goes first, the searches) is the measure m' of this grid. NULL: areas. */
    const bvh__ep_grid *ep;
} bvh__mover;

/* Zeroes *mv and gives it a search heap for a tree of n_nodes nodes and a full box log;
 * BO_ERR_NOMEM when either allocation fails (*mv may still be freed). */
bo_status bvh__mover_init(bvh__mover *mv, uint32_t n_nodes);
/* Frees what bvh__mover_init allocated. */
void bvh__mover_free(bvh__mover *mv);

double bvh__move_node(bvh_tree *tree, bvh__mover *mv, uint32_t n_idx, bool *applied,
                      bool *kept);

/* The move of bvh__move_node, always undone: the tree (boxes, links, root) is as it
 * was afterwards, bit for bit. *applied as there; y1, y2: where the move put the larger
 * and the smaller child (next to which node), *identity: those rebuild the tree as it
 * was. Returns the area change the move had. Uses mv's heap and logs only (cc, settled
 * and dirty are not touched). */
double bvh__move_probe(bvh_tree *tree, bvh__mover *mv, uint32_t n_idx, bool *applied,
                       uint32_t *y1, uint32_t *y2, bool *identity);
/* bvh__move_node with the searches replaced by the given targets (from bvh__move_probe
 * on a tree whose nodes on the root paths of n_idx, y1 and y2, and n_idx's children and
 * sibling, are as they are now): judged, kept or undone as there. */
double bvh__move_node_to(bvh_tree *tree, bvh__mover *mv, uint32_t n_idx, uint32_t y1,
                         uint32_t y2, bool *applied, bool *kept);

/* The batch-parallel mode (optimize_parallel.c): each batch's moves are searched on
 * the tree as it was at the batch's start, on n_threads threads, and applied in the
 * batch's order on one thread where they do not conflict with the moves applied
 * before them (others are searched again in a further round, the last round's as
 * bvh__move_node). The result does not depend on n_threads. */
typedef struct bvh__par bvh__par;

/* Outcome of one batch in either mode. */
typedef struct bvh__batch_stats {
    uint32_t tried, kept;
    uint32_t redone; /* parallel mode: searches done again after a conflict */
    double delta;    /* summed area change of the kept moves */
} bvh__batch_stats;

/* ep: the objective's grid for the threads' searches (NULL: SAH), borrowed. */
bo_status bvh__par_create(const bvh_tree *tree, uint32_t n_threads, const bvh__ep_grid *ep,
                          bvh__par **out, bo_error *err);
void bvh__par_destroy(bvh__par *par);
/* Runs the moves of batch[0, n) on tree with mv (the run's mover) and adds to *stats.
 * Returns false when stop() (may be NULL) returned true at one of the checks between
 * moves of the applying pass; the moves applied so far stand and the tree is valid. */
bool bvh__par_run_batch(bvh__par *par, bvh_tree *tree, bvh__mover *mv, const uint32_t *batch,
                        uint32_t n, bool (*stop)(void *user), void *stop_user,
                        bvh__batch_stats *stats);

/* Sum of the areas of all inner nodes. */
double bvh__inner_area_sum(const bvh_tree *tree);
/* The same with the measure m' of ep (NULL: bvh__inner_area_sum), in the same order. */
double bvh__inner_measure_sum(const bvh_tree *tree, const bvh__ep_grid *ep);

/* The selection step: fills out[0..k) with the batch's node ids. scratch holds room for
 * 2 * tree->n_nodes doubles/ids. Returns the number chosen. */
typedef struct bvh__selector {
    double *measure;   /* by candidate slot */
    uint32_t *cand;    /* candidate node ids */
    uint32_t cap;
    /* The mover's settled areas, or NULL: a measure-based selection passes over settled
     * nodes while others are left. Random selection ignores them (retried settled
     * nodes rarely move, but the few that do are needed for the final cost). */
    const double *settled;
    /* With dirty: the measure of every node kept by node id (-1: not selectable), so a
     * measure-based selection recomputes only the dirty nodes. NULL: all every time. */
    bvh__dirty_set *dirty;
    double *node_measure;
    /* With pick_mark (room for tree->n_nodes): random selection draws node ids instead
     * of listing the candidates; pick_stamp marks the ones drawn in this batch. */
    uint32_t *pick_mark;
    uint32_t pick_stamp;
    /* With dirty: a measure that at least k selectable nodes probably reach (0: none
     * known). The kept selection lists only the nodes at or above it, and lists all
     * when fewer than k are; the top k are the same either way. */
    double list_floor;
    /* With above (room for tree->n_nodes, and in_above zeroed): the nodes whose kept
     * measure is at least list_floor, kept between batches so the listing reads only
     * them (in_above: listed). NULL: every node is scanned. */
    uint32_t *above;
    uint8_t *in_above;
    uint32_t n_above;
    bool above_valid;
    /* The nodes' areas by id, for the next recomputation of every kept measure only
     * (then cleared: they go out of date as nodes move). NULL: computed. */
    const double *node_area;
    /* SAH_EP: the measures rank by m' of this grid instead of the area (node_area and
     * settled then hold m' too). NULL: areas. */
    const bvh__ep_grid *ep;
} bvh__selector;

uint32_t bvh__select_batch(const bvh_tree *tree, bvh__selector *sel, bvh_select_measure m,
                           uint32_t k, uint64_t *rng, uint32_t *out);

/* Test builds: true when every node outside the dirty set has its kept measure equal to
 * one computed now (selection by m; true for random selection, where nothing is kept);
 * else false and *bad the first node that differs. */
bool bvh__select_check_kept(const bvh_tree *tree, const bvh__selector *sel,
                            bvh_select_measure m, uint32_t *bad);

/* The combined measure of inner node n: M_sum * M_min * M_area, with the divisions
 * floored relative to SA(n). Exposed for tests. */
double bvh__measure_combined(const bvh_tree *tree, uint32_t n_idx);

/* Sets the last trace point's ray costs (the checkpoint of the tree returned); no-op
 * on an empty trace. */
void bvh__trace_set_last_ray_cost(bvh_trace *trace, const double value[2]);

#endif
