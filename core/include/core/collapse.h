/* SAH leaf collapse: turns subtrees into multi-primitive leaves where that is cheaper.
 * Bottom-up, a subtree N with n primitives becomes one leaf when
 *   C_I * SA(N) * n <= C_T * SA(N) + cost(L) + cost(R)   and   n <= max_leaf_size,
 * where cost(X) is X's area-weighted SAH cost as it stands after its own collapse. */
#ifndef CORE_COLLAPSE_H
#define CORE_COLLAPSE_H

#include <stdint.h>

#include "core/bvh.h"
#include "core/cost.h"
#include "core/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct bvh_collapse_config {
    uint32_t max_leaf_size; /* >= 1 */
    bvh_cost_params cost;
} bvh_collapse_config;

/* max_leaf_size = 8, cost = bvh_cost_params_defaults. */
void bvh_collapse_config_defaults(bvh_collapse_config *cfg);

/* Rewrites the tree in place (node ids change). Works on any valid tree, including one
 * whose subtrees no longer hold contiguous primitive ranges. cfg NULL means defaults. */
bo_status bvh_collapse(bvh_tree *tree, const bvh_collapse_config *cfg, bo_error *err);

/* The SAH cost the tree would have after bvh_collapse(tree, cfg), computed without
 * changing it. cfg NULL means defaults. */
bo_status bvh_collapse_cost(const bvh_tree *tree, const bvh_collapse_config *cfg,
                            double *cost_out, bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
