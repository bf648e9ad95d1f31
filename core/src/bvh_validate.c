/* bvh_validate: the tree invariants every test and fuzzer checks after each step. */
#include "bvh_internal.h"

#include <math.h>
#include <stdlib.h>

static bool box_has_nan(const aabb *b) {
    for (int k = 0; k < 3; ++k) {
        if (isnan(b->min[k]) || isnan(b->max[k])) {
            return true;
        }
    }
    return false;
}

bo_status bvh_validate(const bvh_tree *tree, bo_error *err) {
    bo_status st = BO_OK;
    uint8_t *seen_node = NULL, *seen_prim = NULL;
    uint32_t *stack = NULL;
    if (tree->n_prims == 0 || tree->root >= tree->n_nodes) {
        return bo_error_set(err, BO_ERR_INTERNAL, "bvh: root %u out of range (%u nodes)",
                            tree->root, tree->n_nodes);
    }
    if (tree->nodes[tree->root].parent != BVH_NONE) {
        return bo_error_set(err, BO_ERR_INTERNAL, "bvh: root %u has parent %u", tree->root,
                            tree->nodes[tree->root].parent);
    }
    seen_node = calloc((size_t)tree->n_nodes + 1, 1);
    seen_prim = calloc((size_t)tree->n_prims + 1, 1);
    stack = malloc(sizeof(uint32_t) * (2 * (size_t)tree->n_nodes + 2));
    if (!seen_node || !seen_prim || !stack) {
        st = bo_error_set(err, BO_ERR_NOMEM, "bvh_validate: out of memory");
        goto done;
    }
    uint32_t n_reached = 0, n_prims_reached = 0;
    size_t sp = 0;
    stack[sp++] = tree->root;
    while (sp) {
        uint32_t id = stack[--sp];
        if (seen_node[id]) {
            st = bo_error_set(err, BO_ERR_INTERNAL, "bvh: node %u reached twice", id);
            goto done;
        }
        seen_node[id] = 1;
        ++n_reached;
        const bvh_node *n = &tree->nodes[id];
        if (box_has_nan(&n->box)) {
            st = bo_error_set(err, BO_ERR_INTERNAL, "bvh: node %u has a NaN bound", id);
            goto done;
        }
        aabb expect;
        if (bvh__is_leaf(n)) {
            if ((uint64_t)n->child[0] + n->n_prims > tree->n_prims) {
                st = bo_error_set(err, BO_ERR_INTERNAL, "bvh: leaf %u slots %u+%u out of range",
                                  id, n->child[0], n->n_prims);
                goto done;
            }
            for (uint32_t i = 0; i < n->n_prims; ++i) {
                uint32_t p = tree->prim_idx[n->child[0] + i];
                if (p >= tree->n_prims) {
                    st = bo_error_set(err, BO_ERR_INTERNAL, "bvh: leaf %u holds bad primitive %u",
                                      id, p);
                    goto done;
                }
                if (seen_prim[p]) {
                    st = bo_error_set(err, BO_ERR_INTERNAL, "bvh: primitive %u in two leaves", p);
                    goto done;
                }
                seen_prim[p] = 1;
                ++n_prims_reached;
            }
            expect = bvh__leaf_box(tree, n);
        } else {
            for (int c = 0; c < 2; ++c) {
                uint32_t ch = n->child[c];
                if (ch >= tree->n_nodes) {
                    st = bo_error_set(err, BO_ERR_INTERNAL, "bvh: node %u child %u out of range",
                                      id, ch);
                    goto done;
                }
                if (tree->nodes[ch].parent != id) {
                    st = bo_error_set(err, BO_ERR_INTERNAL,
                                      "bvh: node %u has parent %u but is a child of %u", ch,
                                      tree->nodes[ch].parent, id);
                    goto done;
                }
                stack[sp++] = ch;
            }
            expect = aabb_union(tree->nodes[n->child[0]].box, tree->nodes[n->child[1]].box);
        }
        if (!aabb_equal(&expect, &n->box)) {
            st = bo_error_set(err, BO_ERR_INTERNAL,
                              "bvh: node %u box [%g %g %g]-[%g %g %g] is not the union of its "
                              "contents [%g %g %g]-[%g %g %g]",
                              id, (double)n->box.min[0], (double)n->box.min[1],
                              (double)n->box.min[2], (double)n->box.max[0],
                              (double)n->box.max[1], (double)n->box.max[2],
                              (double)expect.min[0], (double)expect.min[1],
                              (double)expect.min[2], (double)expect.max[0],
                              (double)expect.max[1], (double)expect.max[2]);
            goto done;
        }
    }
    if (n_reached != tree->n_nodes) {
        st = bo_error_set(err, BO_ERR_INTERNAL, "bvh: %u of %u nodes reachable from the root",
                          n_reached, tree->n_nodes);
        goto done;
    }
    if (n_prims_reached != tree->n_prims) {
        st = bo_error_set(err, BO_ERR_INTERNAL, "bvh: %u of %u primitives in leaves",
                          n_prims_reached, tree->n_prims);
        goto done;
    }
done:
    free(stack);
    free(seen_prim);
    free(seen_node);
    return st;
}

bo_status bvh_validate_mesh(const bvh_tree *tree, const mesh *m, bo_error *err) {
    if (mesh_n_triangles(m) != tree->n_prims) {
        return bo_error_set(err, BO_ERR_INTERNAL, "bvh: %u primitives for a mesh of %u triangles",
                            tree->n_prims, mesh_n_triangles(m));
    }
    for (uint32_t t = 0; t < tree->n_prims; ++t) {
        aabb b = mesh_triangle_bounds(m, t);
        if (!aabb_equal(&b, &tree->prim_boxes[t])) {
            return bo_error_set(err, BO_ERR_INTERNAL, "bvh: box of primitive %u differs from "
                                "triangle %u", t, t);
        }
    }
    return bvh_validate(tree, err);
}
