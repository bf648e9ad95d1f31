/* The SAH cost of a tree, recomputed from scratch in double:
 *   C = (C_T * sum_inner SA(n) + C_I * sum_leaves SA(l) * prims(l)) / SA(root).
 * Defaults C_T = 3, C_I = 2. Costs are comparable only with the same constants and the
 * same leaf policy, so every report prints both. */
#ifndef CORE_COST_H
#define CORE_COST_H

#include "core/bvh.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct bvh_cost_params {
    double ct; /* cost of traversing an inner node */
    double ci; /* cost of intersecting one primitive */
} bvh_cost_params;

/* ct = 3, ci = 2. */
void bvh_cost_params_defaults(bvh_cost_params *params);

/* params NULL means defaults. When the root's area is zero (every primitive on one point
 * or line), all areas are taken as equal, which makes C = C_T * inner + C_I * prims. */
double bvh_cost_sah(const bvh_tree *tree, const bvh_cost_params *params);

/* sum of SA(n) over inner nodes, divided by SA(root): the only part of the cost a
 * subtree move changes while every leaf holds one primitive. */
double bvh_cost_inner_area_ratio(const bvh_tree *tree);

#ifdef __cplusplus
}
#endif

#endif
