/* Shared machinery of the top-down builders (private to core). */
#ifndef CORE_BUILD_INTERNAL_H
#define CORE_BUILD_INTERNAL_H

#include "bvh_internal.h"
#include "core/build.h"

/* Chooses a split of the primitives in slots [begin, end) (end - begin >= 2), reorders
 * them so the left side comes first, and returns the first slot of the right side,
 * strictly inside (begin, end). `depth` is the node's depth, for the depth cap. */
typedef uint32_t (*bvh__split_fn)(void *ctx, uint32_t begin, uint32_t end, uint32_t depth);

/* Runs a top-down build over tree->prim_idx (all primitives) with one primitive per
 * leaf. Boxes are left to bvh_build's final refit, so a builder may fill prim_idx
 * after the driver returns. tree must have room for 2n-1 nodes. */
bo_status bvh__build_topdown(bvh_tree *tree, bvh__split_fn split, void *ctx, bo_error *err);

/* Centroids of the primitive boxes: 3 floats per primitive. */
float *bvh__centroids(const bvh_tree *tree);

/* Bounds of the centroids of idx[begin, end). */
aabb bvh__centroid_bounds(const uint32_t *idx, uint32_t begin, uint32_t end,
                          const float *centroids);

/* Object-median split on `axis`: partial sort by centroid, split at the middle. */
uint32_t bvh__split_object_median(uint32_t *idx, uint32_t begin, uint32_t end,
                                  const float *centroids, int axis);

/* A primitive's box with its id: builders sweep and partition arrays of these so that
 * their passes read memory in order instead of gathering boxes through an index. */
typedef struct bvh__prim_ref {
    aabb box;
    uint32_t id;
} bvh__prim_ref;

static inline float bvh__ref_centroid(const bvh__prim_ref *r, int axis) {
    return 0.5f * r->box.min[axis] + 0.5f * r->box.max[axis];
}

/* bvh__alloc without the boxes: tree->prim_boxes (room for n_prims + 1) is left for the
 * caller to fill, prim_idx is 0..n_prims-1. Defined in bvh.c. */
bo_status bvh__alloc_unfilled(uint32_t n_prims, uint32_t cap_nodes, bvh_tree **out /* out */,
                              bo_error *err);

/* The builders. Median and sweep leave the boxes to the caller's refit
 * (bvh__refit_topdown_order). Binned works in place on prim_boxes and prim_idx, refits
 * the tree itself, and leaves prim_boxes in slot order (the box of prim_idx[s] at s):
 * the caller writes them back by id. */
bo_status bvh__build_median(bvh_tree *tree, const bvh_build_config *cfg, bo_error *err);
bo_status bvh__build_sweep(bvh_tree *tree, const bvh_build_config *cfg, bo_error *err);
bo_status bvh__build_binned(bvh_tree *tree, const bvh_build_config *cfg, bo_error *err);

#endif
