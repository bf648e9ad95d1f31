/* Reusable scratch for computing the collapsed cost repeatedly (the optimizer's
 * trace) without allocating each time. Private to core. */
#ifndef CORE_COLLAPSE_INTERNAL_H
#define CORE_COLLAPSE_INTERNAL_H

#include "bvh_internal.h"
#include "core/collapse.h"

typedef struct bvh_collapse_scratch bvh_collapse_scratch;

bo_status bvh__collapse_scratch_create(uint32_t n_nodes, bvh_collapse_scratch **out,
                                       bo_error *err);
void bvh__collapse_scratch_destroy(bvh_collapse_scratch *s);
/* The SAH cost bvh_collapse(tree, cfg) would leave, without changing the tree.
 * s must have been created for at least tree->n_nodes nodes. */
double bvh__collapse_cost(const bvh_tree *tree, const bvh_collapse_config *cfg,
                          bvh_collapse_scratch *s);

#endif
