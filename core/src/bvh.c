/* bvh_tree storage, read access, statistics and refitting. */
#include "build_internal.h"
#include "bvh_internal.h"

#include <stdlib.h>
#include <string.h>

bo_status bvh__alloc_unfilled(uint32_t n_prims, uint32_t cap_nodes, bvh_tree **out,
                              bo_error *err) {
    *out = NULL;
    bvh_tree *t = calloc(1, sizeof *t);
    if (!t) {
        goto nomem;
    }
    t->n_prims = n_prims;
    t->cap_nodes = cap_nodes;
    t->nodes = malloc(sizeof(bvh_node) * ((size_t)cap_nodes + 1));
    t->prim_idx = malloc(sizeof(uint32_t) * ((size_t)n_prims + 1));
    t->prim_boxes = malloc(sizeof(aabb) * ((size_t)n_prims + 1));
    if (!t->nodes || !t->prim_idx || !t->prim_boxes) {
        goto nomem;
    }
    for (uint32_t i = 0; i < n_prims; ++i) {
        t->prim_idx[i] = i;
    }
    t->root = BVH_NONE;
    *out = t;
    return BO_OK;
nomem:
    bvh_destroy(t);
    return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate a BVH for %u primitives", n_prims);
}

bo_status bvh__alloc(const aabb *prim_boxes, uint32_t n_prims, uint32_t cap_nodes,
                     bvh_tree **out, bo_error *err) {
    bo_status st = bvh__alloc_unfilled(n_prims, cap_nodes, out, err);
    if (st == BO_OK) {
        memcpy((*out)->prim_boxes, prim_boxes, sizeof(aabb) * n_prims);
    }
    return st;
}

void bvh_destroy(bvh_tree *tree) {
    if (tree) {
        free(tree->nodes);
        free(tree->prim_idx);
        free(tree->prim_boxes);
        free(tree);
    }
}

bo_status bvh_clone(const bvh_tree *tree, bvh_tree **out, bo_error *err) {
    bvh_tree *c = NULL;
    bo_status st = bvh__alloc(tree->prim_boxes, tree->n_prims, tree->n_nodes, &c, err);
    if (st != BO_OK) {
        *out = NULL;
        return st;
    }
    memcpy(c->nodes, tree->nodes, sizeof(bvh_node) * tree->n_nodes);
    memcpy(c->prim_idx, tree->prim_idx, sizeof(uint32_t) * tree->n_prims);
    c->n_nodes = tree->n_nodes;
    c->root = tree->root;
    *out = c;
    return BO_OK;
}

uint32_t bvh_root(const bvh_tree *tree) {
    return tree->root;
}

uint32_t bvh_n_nodes(const bvh_tree *tree) {
    return tree->n_nodes;
}

uint32_t bvh_n_prims(const bvh_tree *tree) {
    return tree->n_prims;
}

bool bvh_node_is_leaf(const bvh_tree *tree, uint32_t node_idx) {
    return bvh__is_leaf(&tree->nodes[node_idx]);
}

aabb bvh_node_box(const bvh_tree *tree, uint32_t node_idx) {
    return tree->nodes[node_idx].box;
}

uint32_t bvh_node_parent(const bvh_tree *tree, uint32_t node_idx) {
    return tree->nodes[node_idx].parent;
}

uint32_t bvh_node_child(const bvh_tree *tree, uint32_t node_idx, int which) {
    const bvh_node *n = &tree->nodes[node_idx];
    return bvh__is_leaf(n) ? BVH_NONE : n->child[which ? 1 : 0];
}

void bvh_node_prims(const bvh_tree *tree, uint32_t node_idx, const uint32_t **prims,
                    uint32_t *n_prims) {
    const bvh_node *n = &tree->nodes[node_idx];
    if (bvh__is_leaf(n)) {
        *prims = tree->prim_idx + n->child[0];
        *n_prims = n->n_prims;
    } else {
        *prims = NULL;
        *n_prims = 0;
    }
}

const aabb *bvh_prim_boxes(const bvh_tree *tree) {
    return tree->prim_boxes;
}

void bvh_stats_compute(const bvh_tree *tree, bvh_stats *out) {
    memset(out, 0, sizeof *out);
    out->n_nodes = tree->n_nodes;
    out->n_prims = tree->n_prims;
    if (tree->root == BVH_NONE) {
        return;
    }
    /* Depth by walking parent links from each leaf would be quadratic on deep trees;
     * a preorder walk with an explicit stack of (node, depth) is linear. */
    uint32_t *stack = malloc(sizeof(uint32_t) * 2 * ((size_t)tree->n_nodes + 1));
    if (!stack) {
        return;
    }
    size_t sp = 0;
    stack[sp++] = tree->root;
    stack[sp++] = 0;
    while (sp) {
        uint32_t d = stack[--sp];
        uint32_t id = stack[--sp];
        const bvh_node *n = &tree->nodes[id];
        if (d > out->depth) {
            out->depth = d;
        }
        if (bvh__is_leaf(n)) {
            ++out->n_leaves;
            if (n->n_prims > out->max_leaf_size) {
                out->max_leaf_size = n->n_prims;
            }
        } else {
            ++out->n_inner;
            for (int c = 0; c < 2; ++c) {
                stack[sp++] = n->child[c];
                stack[sp++] = d + 1;
            }
        }
    }
    free(stack);
}

aabb bvh__leaf_box(const bvh_tree *tree, const bvh_node *leaf) {
    aabb b = aabb_empty();
    for (uint32_t i = 0; i < leaf->n_prims; ++i) {
        b = aabb_union(b, tree->prim_boxes[tree->prim_idx[leaf->child[0] + i]]);
    }
    return b;
}

void bvh__refit_topdown_order(bvh_tree *tree) {
    for (uint32_t i = tree->n_nodes; i-- > 0;) {
        bvh_node *n = &tree->nodes[i];
        if (bvh__is_leaf(n)) {
            n->box = bvh__leaf_box(tree, n);
        } else {
            n->box = aabb_union(tree->nodes[n->child[0]].box, tree->nodes[n->child[1]].box);
        }
    }
}

void bvh__refit_path(bvh_tree *tree, uint32_t node_idx) {
    for (uint32_t i = node_idx; i != BVH_NONE; i = tree->nodes[i].parent) {
        bvh_node *n = &tree->nodes[i];
        if (bvh__is_leaf(n)) {
            n->box = bvh__leaf_box(tree, n);
        } else {
            n->box = aabb_union(tree->nodes[n->child[0]].box, tree->nodes[n->child[1]].box);
        }
    }
}
