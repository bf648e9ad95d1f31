/* SAH leaf collapse. Subtrees are gathered by walking them, not by assuming their
 * primitives occupy a contiguous slot range: after reinsertion they do not. */
#include "bvh_internal.h"
#include "core/collapse.h"
#include "collapse_internal.h"

#include <stdlib.h>
#include <string.h>

void bvh_collapse_config_defaults(bvh_collapse_config *cfg) {
    cfg->max_leaf_size = 8;
    bvh_cost_params_defaults(&cfg->cost);
}

typedef struct emit_task {
    uint32_t old_id;
    uint32_t new_parent;
    uint32_t which;
} emit_task;

/* Post-order pass: subtree primitive counts, collapsed area-weighted costs and the
 * leaf decisions. order/stack/count/cost/make_leaf are caller scratch sized for the
 * tree. Returns the root's area-weighted cost. */
static double collapse_plan(const bvh_tree *tree, const bvh_collapse_config *cfg,
                            uint32_t *order, uint32_t *stack, uint32_t *count, double *cost,
                            uint8_t *make_leaf) {
    uint32_t n_order = 0;
    size_t sp = 0;
    stack[sp++] = tree->root;
    while (sp) {
        uint32_t id = stack[--sp];
        order[n_order++] = id;
        const bvh_node *n = &tree->nodes[id];
        if (!bvh__is_leaf(n)) {
            stack[sp++] = n->child[1];
            stack[sp++] = n->child[0];
        }
    }
    const double ct = cfg->cost.ct, ci = cfg->cost.ci;
    /* Preorder walked backwards visits children before parents. */
    for (uint32_t k = n_order; k-- > 0;) {
        uint32_t id = order[k];
        const bvh_node *n = &tree->nodes[id];
        double area = aabb_area(&n->box);
        if (bvh__is_leaf(n)) {
            count[id] = n->n_prims;
            cost[id] = ci * area * (double)n->n_prims;
            make_leaf[id] = 1;
            continue;
        }
        uint32_t l = n->child[0], r = n->child[1];
        count[id] = count[l] + count[r];
        double split_cost = ct * area + cost[l] + cost[r];
        double leaf_cost = ci * area * (double)count[id];
        if (count[id] <= cfg->max_leaf_size && leaf_cost <= split_cost) {
            make_leaf[id] = 1;
            cost[id] = leaf_cost;
        } else {
            make_leaf[id] = 0;
            cost[id] = split_cost;
        }
    }
    return cost[tree->root];
}

struct bvh_collapse_scratch {
    uint32_t *order, *stack, *count;
    double *cost;
    uint8_t *make_leaf;
    uint32_t cap_nodes;
};

bo_status bvh__collapse_scratch_create(uint32_t n_nodes, bvh_collapse_scratch **out,
                                       bo_error *err) {
    bvh_collapse_scratch *s = calloc(1, sizeof *s);
    if (s) {
        s->cap_nodes = n_nodes;
        s->order = malloc(sizeof(uint32_t) * ((size_t)n_nodes + 1));
        s->stack = malloc(sizeof(uint32_t) * (2 * (size_t)n_nodes + 2));
        s->count = malloc(sizeof(uint32_t) * ((size_t)n_nodes + 1));
        s->cost = malloc(sizeof(double) * ((size_t)n_nodes + 1));
        s->make_leaf = malloc((size_t)n_nodes + 1);
    }
    if (!s || !s->order || !s->stack || !s->count || !s->cost || !s->make_leaf) {
        bvh__collapse_scratch_destroy(s);
        *out = NULL;
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate collapse scratch");
    }
    *out = s;
    return BO_OK;
}

void bvh__collapse_scratch_destroy(bvh_collapse_scratch *s) {
    if (s) {
        free(s->order);
        free(s->stack);
        free(s->count);
        free(s->cost);
        free(s->make_leaf);
        free(s);
    }
}

double bvh__collapse_cost(const bvh_tree *tree, const bvh_collapse_config *cfg,
                          bvh_collapse_scratch *s) {
    double root_area = aabb_area(&tree->nodes[tree->root].box);
    double c = collapse_plan(tree, cfg, s->order, s->stack, s->count, s->cost, s->make_leaf);
    if (!(root_area > 0.0)) {
        /* All areas zero: count nodes as bvh_cost_sah does. */
        uint32_t n_inner = 0;
        for (uint32_t i = 0; i < tree->n_nodes; ++i) {
            n_inner += !bvh__is_leaf(&tree->nodes[i]);
        }
        return cfg->cost.ct * (double)n_inner + cfg->cost.ci * (double)tree->n_prims;
    }
    return c / root_area;
}

bo_status bvh_collapse_cost(const bvh_tree *tree, const bvh_collapse_config *cfg,
                            double *cost_out, bo_error *err) {
    bvh_collapse_config defaults;
    if (!cfg) {
        bvh_collapse_config_defaults(&defaults);
        cfg = &defaults;
    }
    if (cfg->max_leaf_size < 1) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "maximum leaf size must be at least 1");
    }
    bvh_collapse_scratch *s = NULL;
    bo_status st = bvh__collapse_scratch_create(tree->n_nodes, &s, err);
    if (st != BO_OK) {
        return st;
    }
    *cost_out = bvh__collapse_cost(tree, cfg, s);
    bvh__collapse_scratch_destroy(s);
    return BO_OK;
}

bo_status bvh_collapse(bvh_tree *tree, const bvh_collapse_config *cfg, bo_error *err) {
    bvh_collapse_config defaults;
    if (!cfg) {
        bvh_collapse_config_defaults(&defaults);
        cfg = &defaults;
    }
    if (cfg->max_leaf_size < 1) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "maximum leaf size must be at least 1");
    }
    const uint32_t nn = tree->n_nodes;
    bo_status st = BO_OK;
    uint32_t *order = malloc(sizeof(uint32_t) * ((size_t)nn + 1));
    uint32_t *stack = malloc(sizeof(uint32_t) * (2 * (size_t)nn + 2));
    uint32_t *count = malloc(sizeof(uint32_t) * ((size_t)nn + 1));
    double *cost = malloc(sizeof(double) * ((size_t)nn + 1));
    uint8_t *make_leaf = malloc((size_t)nn + 1);
    bvh_node *new_nodes = malloc(sizeof(bvh_node) * ((size_t)nn + 1));
    uint32_t *new_idx = malloc(sizeof(uint32_t) * ((size_t)tree->n_prims + 1));
    emit_task *tasks = malloc(sizeof(emit_task) * ((size_t)nn + 1));
    if (!order || !stack || !count || !cost || !make_leaf || !new_nodes || !new_idx || !tasks) {
        st = bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the leaf collapse's state");
        goto done;
    }
    collapse_plan(tree, cfg, order, stack, count, cost, make_leaf);
    /* Emit the new tree in preorder, parents before children. */
    uint32_t n_new = 0, n_slots = 0;
    size_t tp = 0;
    tasks[tp++] = (emit_task){tree->root, BVH_NONE, 0};
    while (tp) {
        emit_task t = tasks[--tp];
        uint32_t id = n_new++;
        bvh_node *dst = &new_nodes[id];
        dst->parent = t.new_parent;
        if (t.new_parent != BVH_NONE) {
            new_nodes[t.new_parent].child[t.which] = id;
        }
        const bvh_node *src = &tree->nodes[t.old_id];
        if (!make_leaf[t.old_id]) {
            dst->n_prims = 0;
            tasks[tp++] = (emit_task){src->child[1], id, 1};
            tasks[tp++] = (emit_task){src->child[0], id, 0};
            continue;
        }
        dst->n_prims = count[t.old_id];
        dst->child[0] = n_slots;
        dst->child[1] = 0;
        size_t sp = 0;
        stack[sp++] = t.old_id;
        while (sp) {
            const bvh_node *g = &tree->nodes[stack[--sp]];
            if (bvh__is_leaf(g)) {
                memcpy(new_idx + n_slots, tree->prim_idx + g->child[0],
                       sizeof(uint32_t) * g->n_prims);
                n_slots += g->n_prims;
            } else {
                stack[sp++] = g->child[1];
                stack[sp++] = g->child[0];
            }
        }
    }
    memcpy(tree->nodes, new_nodes, sizeof(bvh_node) * n_new);
    memcpy(tree->prim_idx, new_idx, sizeof(uint32_t) * n_slots);
    tree->n_nodes = n_new;
    tree->root = 0;
    bvh__refit_topdown_order(tree);
done:
    free(tasks);
    free(new_idx);
    free(new_nodes);
    free(make_leaf);
    free(cost);
    free(count);
    free(stack);
    free(order);
    return st;
}
