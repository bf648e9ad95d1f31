/* A caterpillar tree by hand: inner node i has leaf i and inner node i + 1 as children,
 * as deep as a binary tree over the mesh can be (the traversal stacks come from the
 * heap at every width). For the raycaster's tests. */
#ifndef BO_TEST_CATERPILLAR_H
#define BO_TEST_CATERPILLAR_H

#include "bvh_internal.h"
#include "check.h"
#include "core/mesh.h"

#include <stdlib.h>

static inline bvh_tree *caterpillar(const mesh *m) {
    uint32_t n = mesh_n_triangles(m);
    aabb *boxes = malloc(sizeof(aabb) * n);
    mesh_triangle_boxes(m, boxes);
    bvh_tree *t = NULL;
    CHECK_OK(bvh__alloc(boxes, n, 2 * n - 1, &t, NULL), (bo_error *)NULL);
    free(boxes);
    for (uint32_t i = 0; i + 1 < n; ++i) {
        bvh_node *in = &t->nodes[i];
        in->n_prims = 0;
        in->parent = i == 0 ? BVH_NONE : i - 1;
        in->child[0] = n - 1 + i;
        in->child[1] = i + 2 < n ? i + 1 : 2 * n - 2;
        bvh_node *lf = &t->nodes[n - 1 + i];
        lf->n_prims = 1;
        lf->child[0] = i;
        lf->parent = i;
    }
    bvh_node *last = &t->nodes[2 * n - 2];
    last->n_prims = 1;
    last->child[0] = n - 1;
    last->parent = n - 2;
    t->n_nodes = 2 * n - 1;
    t->root = 0;
    bvh__refit_topdown_order(t);
    return t;
}

#endif
