/* The binary BVH: nodes with parent links, leaves holding one or more primitives.
 *
 * Node ids are uint32_t indices; BVH_NONE marks "no node" (the root's parent).
 * A tree stores a copy of its primitives' boxes, so it needs no mesh to be refitted,
 * validated or costed. Read access is through the functions below; the node layout
 * itself is private to core (src/bvh_internal.h). */
#ifndef CORE_BVH_H
#define CORE_BVH_H

#include <stdbool.h>
#include <stdint.h>

#include "core/aabb.h"
#include "core/mesh.h"
#include "core/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BVH_NONE UINT32_MAX

typedef struct bvh_tree bvh_tree;

void bvh_destroy(bvh_tree *tree);
/* A deep copy. */
bo_status bvh_clone(const bvh_tree *tree, bvh_tree **out, bo_error *err);

uint32_t bvh_root(const bvh_tree *tree);
uint32_t bvh_n_nodes(const bvh_tree *tree);
uint32_t bvh_n_prims(const bvh_tree *tree);

bool bvh_node_is_leaf(const bvh_tree *tree, uint32_t node_idx);
aabb bvh_node_box(const bvh_tree *tree, uint32_t node_idx);
uint32_t bvh_node_parent(const bvh_tree *tree, uint32_t node_idx);
/* Child 0 or 1 of an inner node; BVH_NONE for a leaf. */
uint32_t bvh_node_child(const bvh_tree *tree, uint32_t node_idx, int which);
/* The primitive ids of a leaf (borrowed; n = 0 for an inner node). */
void bvh_node_prims(const bvh_tree *tree, uint32_t node_idx, const uint32_t **prims,
                    uint32_t *n_prims);
/* The primitive boxes the tree was built over (borrowed, n_prims entries). */
const aabb *bvh_prim_boxes(const bvh_tree *tree);

typedef struct bvh_stats {
    uint32_t n_nodes;
    uint32_t n_inner;
    uint32_t n_leaves;
    uint32_t n_prims;
    uint32_t depth;         /* edges on the longest root-to-leaf path (0: the root is a leaf) */
    uint32_t max_leaf_size; /* most primitives in one leaf */
} bvh_stats;

void bvh_stats_compute(const bvh_tree *tree, bvh_stats *out);

/* Checks the tree's invariants: every primitive in exactly one leaf; every node
 * reachable once from the root; parent links consistent; each inner box equal to the
 * union of its children's boxes and each leaf box equal to the union of its primitives'
 * boxes (recomputed); no NaN; counts consistent. Fails with BO_ERR_INTERNAL and a
 * message naming the node. */
bo_status bvh_validate(const bvh_tree *tree, bo_error *err);

/* bvh_validate, plus: the tree's primitive boxes are the boxes of m's triangles. */
bo_status bvh_validate_mesh(const bvh_tree *tree, const mesh *m, bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
