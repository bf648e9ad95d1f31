/* Internals of the insertion optimizer shared by optimize*.c and white-box tests. */
#ifndef CORE_OPTIMIZE_INTERNAL_H
#define CORE_OPTIMIZE_INTERNAL_H

#include "bvh_internal.h"
#include "core/optimize.h"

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

static inline double bvh__node_area(const bvh_node *n) {
    return aabb_area(&n->box);
}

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

/* One link record of the undo log. */
typedef struct bvh__link_save {
    uint32_t node, parent, child0, child1;
} bvh__link_save;

#define BVH__UNDO_MAX 16

/* The remove-and-reinsert move on inner node n_idx (which needs a grandparent).
 * Returns the change of the summed inner-node area; *applied is false when the move
 * was not possible. When keep_if_worse is false and the change is positive, the move
 * is undone and the returned change is 0. */
typedef struct bvh__mover {
    bvh__search_heap heap;
    bvh__link_save undo[BVH__UNDO_MAX];
    uint32_t n_undo;
} bvh__mover;

double bvh__move_node(bvh_tree *tree, bvh__mover *mv, uint32_t n_idx, bool *applied,
                      bool *kept);

/* Sum of the areas of all inner nodes. */
double bvh__inner_area_sum(const bvh_tree *tree);

/* The selection step: fills out[0..k) with the batch's node ids. scratch holds room for
 * 2 * tree->n_nodes doubles/ids. Returns the number chosen. */
typedef struct bvh__selector {
    double *measure;   /* by candidate slot */
    uint32_t *cand;    /* candidate node ids */
    uint32_t cap;
} bvh__selector;

uint32_t bvh__select_batch(const bvh_tree *tree, bvh__selector *sel, bvh_select_measure m,
                           uint32_t k, uint64_t *rng, uint32_t *out);

/* The combined measure of inner node n: M_sum * M_min * M_area, with the divisions
 * floored relative to SA(n). Exposed for tests. */
double bvh__measure_combined(const bvh_tree *tree, uint32_t n_idx);

#endif
