/* SAH cost of a whole tree, from scratch, in double. */
#include "bvh_internal.h"
#include "core/cost.h"

void bvh_cost_params_defaults(bvh_cost_params *params) {
    params->ct = 3.0;
    params->ci = 2.0;
}

double bvh_cost_sah(const bvh_tree *tree, const bvh_cost_params *params) {
    bvh_cost_params defaults;
    if (!params) {
        bvh_cost_params_defaults(&defaults);
        params = &defaults;
    }
    if (tree->root == BVH_NONE) {
        return 0.0;
    }
    /* Every node in the array belongs to the tree (builders, the optimizer and the
     * collapse keep it so; bvh_validate checks it), so one linear pass suffices. */
    double inner = 0.0, leaves = 0.0;
    uint32_t n_inner = 0;
    for (uint32_t i = 0; i < tree->n_nodes; ++i) {
        const bvh_node *n = &tree->nodes[i];
        double a = aabb_area(&n->box);
        if (bvh__is_leaf(n)) {
            leaves += a * (double)n->n_prims;
        } else {
            inner += a;
            ++n_inner;
        }
    }
    double root_area = aabb_area(&tree->nodes[tree->root].box);
    if (root_area <= 0.0) {
        return params->ct * (double)n_inner + params->ci * (double)tree->n_prims;
    }
    return (params->ct * inner + params->ci * leaves) / root_area;
}

double bvh_cost_inner_area_ratio(const bvh_tree *tree) {
    double inner = 0.0;
    for (uint32_t i = 0; i < tree->n_nodes; ++i) {
        const bvh_node *n = &tree->nodes[i];
        if (!bvh__is_leaf(n)) {
            inner += aabb_area(&n->box);
        }
    }
    double root_area = aabb_area(&tree->nodes[tree->root].box);
    return root_area > 0.0 ? inner / root_area : 0.0;
}
