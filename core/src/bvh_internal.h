/* The node layout of bvh_tree: the only place it is defined. Private to core. */
#ifndef CORE_BVH_INTERNAL_H
#define CORE_BVH_INTERNAL_H

#include <stdint.h>

#include "core/aabb.h"
#include "core/bvh.h"
#include "core/status.h"

/* Inner node: n_prims == 0, child[0..1] are node ids.
 * Leaf: n_prims > 0, child[0] is the first slot in tree->prim_idx, child[1] unused. */
typedef struct bvh_node {
    aabb box;
    uint32_t parent;
    uint32_t child[2];
    uint32_t n_prims;
} bvh_node;

struct bvh_tree {
    bvh_node *nodes;
    uint32_t n_nodes;
    uint32_t cap_nodes;
    uint32_t root;
    uint32_t n_prims;
    uint32_t *prim_idx; /* leaf slots -> primitive ids */
    aabb *prim_boxes;   /* by primitive id */
};

/* Deepest tree the top-down builders make before they fall back to object-median
 * splits: bounds build time on inputs where the SAH would peel off one primitive at a
 * time (nested boxes), and keeps traversal stacks small. */
#define BVH__BUILD_MAX_DEPTH 128u

static inline int bvh__is_leaf(const bvh_node *n) {
    return n->n_prims != 0;
}

/* Allocates a tree for n_prims primitives with room for cap_nodes nodes; copies the
 * boxes. prim_idx is filled with 0..n_prims-1. */
bo_status bvh__alloc(const aabb *prim_boxes, uint32_t n_prims, uint32_t cap_nodes,
                     bvh_tree **out, bo_error *err);

/* Recomputes every box bottom-up, for trees whose nodes are stored parents before
 * children (the builders' order). */
void bvh__refit_topdown_order(bvh_tree *tree);

/* Recomputes the boxes from node_idx up to the root. */
void bvh__refit_path(bvh_tree *tree, uint32_t node_idx);

/* Box of a leaf from its primitives. */
aabb bvh__leaf_box(const bvh_tree *tree, const bvh_node *leaf);

/* Sortable unsigned key of a float: the order of keys is the order of the floats. */
static inline uint32_t bvh__float_key(float f) {
    union {
        float f;
        uint32_t u;
    } v = {f};
    return (v.u & 0x80000000u) ? ~v.u : (v.u | 0x80000000u);
}

/* Reorders idx[begin, end) so that the element of rank k (by centroid on axis, ties by
 * index) is at position k, smaller ones before it and larger ones after. */
void bvh__select_nth(uint32_t *idx, uint32_t begin, uint32_t end, uint32_t k,
                     const float *centroids, int axis);

#endif
