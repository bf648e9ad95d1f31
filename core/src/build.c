/* bvh_build: input checks, dispatch to a builder, and the top-down driver they share. */
#include "build_internal.h"

#include <stdlib.h>
#include <string.h>

void bvh_build_config_defaults(bvh_build_config *cfg) {
    cfg->builder = BVH_BUILDER_SWEEP;
    cfg->n_bins = 32;
}

static const char *const builder_names[] = {"median", "sweep", "binned"};

const char *bvh_builder_name(bvh_builder builder) {
    if ((unsigned)builder > BVH_BUILDER_BINNED) {
        return "unknown";
    }
    return builder_names[builder];
}

bool bvh_builder_parse(const char *name, bvh_builder *out) {
    for (unsigned i = 0; i <= BVH_BUILDER_BINNED; ++i) {
        if (name && strcmp(name, builder_names[i]) == 0) {
            *out = (bvh_builder)i;
            return true;
        }
    }
    return false;
}

/* Where the primitive boxes come from: an array, or a mesh's triangles. */
typedef struct box_source {
    const aabb *boxes; /* NULL: the triangles of m */
    const mesh *m;
} box_source;

/* Writes the boxes of src, by id, to dst (n of them). */
static void fill_boxes(const box_source *src, aabb *dst, uint32_t n) {
    if (src->boxes) {
        memcpy(dst, src->boxes, sizeof(aabb) * n);
    } else {
        mesh_triangle_boxes(src->m, dst);
    }
}

static bo_status check_config(uint32_t n_prims, const bvh_build_config *cfg, bo_error *err) {
    if (n_prims == 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "cannot build a BVH over zero primitives");
    }
    if (n_prims > (UINT32_MAX - 1) / 2) {
        return bo_error_set(err, BO_ERR_LIMIT, "%u primitives exceed the BVH's node ids",
                            n_prims);
    }
    if (cfg->builder == BVH_BUILDER_BINNED && (cfg->n_bins < 2 || cfg->n_bins > 256)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "bin count %u is outside 2..256",
                            cfg->n_bins);
    }
    return BO_OK;
}

static bo_status check_boxes(const aabb *boxes, uint32_t n_prims, bo_error *err) {
    for (uint32_t i = 0; i < n_prims; ++i) {
        if (!aabb_is_finite(&boxes[i]) || aabb_is_empty(&boxes[i])) {
            return bo_error_set(err, BO_ERR_INVALID_ARG,
                                "primitive %u has an empty or non-finite box", i);
        }
    }
    return BO_OK;
}

/* Runs the configured builder on a tree whose prim_boxes hold src's boxes and leaves
 * its boxes refitted. */
static bo_status run_builder(bvh_tree *tree, const bvh_build_config *cfg, const box_source *src,
                             bo_error *err) {
    bo_status st;
    switch (cfg->builder) {
        case BVH_BUILDER_MEDIAN:
            st = bvh__build_median(tree, cfg, err);
            break;
        case BVH_BUILDER_SWEEP:
            st = bvh__build_sweep(tree, cfg, err);
            break;
        case BVH_BUILDER_BINNED:
            /* It refits from its slot-ordered boxes; put them back by id. */
            st = bvh__build_binned(tree, cfg, err);
            if (st == BO_OK) {
                fill_boxes(src, tree->prim_boxes, tree->n_prims);
            }
            return st;
        default:
            return bo_error_set(err, BO_ERR_INVALID_ARG, "unknown builder %d",
                                (int)cfg->builder);
    }
    if (st == BO_OK) {
        bvh__refit_topdown_order(tree);
    }
    return st;
}

bo_status bvh_build(const aabb *prim_boxes, uint32_t n_prims, const bvh_build_config *cfg,
                    bvh_tree **out, bo_error *err) {
    *out = NULL;
    bvh_build_config defaults;
    if (!cfg) {
        bvh_build_config_defaults(&defaults);
        cfg = &defaults;
    }
    bo_status st = check_config(n_prims, cfg, err);
    if (st == BO_OK) {
        st = check_boxes(prim_boxes, n_prims, err);
    }
    if (st != BO_OK) {
        return st;
    }
    bvh_tree *tree = NULL;
    st = bvh__alloc(prim_boxes, n_prims, 2 * n_prims - 1, &tree, err);
    if (st != BO_OK) {
        return st;
    }
    box_source src = {prim_boxes, NULL};
    st = run_builder(tree, cfg, &src, err);
    if (st != BO_OK) {
        bvh_destroy(tree);
        return st;
    }
    *out = tree;
    return BO_OK;
}

bo_status bvh_build_mesh(const mesh *m, const bvh_build_config *cfg, bvh_tree **out,
                         bo_error *err) {
    *out = NULL;
    uint32_t n = mesh_n_triangles(m);
    if (n == 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "cannot build a BVH over an empty mesh");
    }
    bvh_build_config defaults;
    if (!cfg) {
        bvh_build_config_defaults(&defaults);
        cfg = &defaults;
    }
    bo_status st = check_config(n, cfg, err);
    if (st != BO_OK) {
        return st;
    }
    /* The boxes go straight into the tree: no temporary array to fill, copy and free. */
    bvh_tree *tree = NULL;
    st = bvh__alloc_unfilled(n, 2 * n - 1, &tree, err);
    if (st != BO_OK) {
        return st;
    }
    box_source src = {NULL, m};
    fill_boxes(&src, tree->prim_boxes, n);
    st = check_boxes(tree->prim_boxes, n, err);
    if (st == BO_OK) {
        st = run_builder(tree, cfg, &src, err);
    }
    if (st != BO_OK) {
        bvh_destroy(tree);
        return st;
    }
    *out = tree;
    return BO_OK;
}

float *bvh__centroids(const bvh_tree *tree) {
    float *c = malloc(sizeof(float) * 3 * ((size_t)tree->n_prims + 1));
    if (c) {
        for (uint32_t i = 0; i < tree->n_prims; ++i) {
            aabb_centroid(&tree->prim_boxes[i], c + 3 * (size_t)i);
        }
    }
    return c;
}

aabb bvh__centroid_bounds(const uint32_t *idx, uint32_t begin, uint32_t end,
                          const float *centroids) {
    aabb b = aabb_empty();
    for (uint32_t i = begin; i < end; ++i) {
        aabb_grow_point(&b, centroids + 3 * (size_t)idx[i]);
    }
    return b;
}

typedef struct build_task {
    uint32_t node, begin, end, depth;
} build_task;

bo_status bvh__build_topdown(bvh_tree *tree, bvh__split_fn split, void *ctx, bo_error *err) {
    uint32_t n = tree->n_prims;
    /* Depth-first with the right child pushed last: at most one pending task per level
     * plus one, and the depth is capped, but size for the worst case anyway. */
    build_task *stack = malloc(sizeof(build_task) * ((size_t)n + 1));
    if (!stack) {
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the build stack");
    }
    tree->root = 0;
    tree->n_nodes = 1;
    tree->nodes[0].parent = BVH_NONE;
    size_t sp = 0;
    stack[sp++] = (build_task){0, 0, n, 0};
    while (sp) {
        build_task t = stack[--sp];
        bvh_node *node = &tree->nodes[t.node];
        if (t.end - t.begin == 1) {
            node->n_prims = 1;
            node->child[0] = t.begin;
            node->child[1] = 0;
            continue;
        }
        uint32_t mid = split(ctx, t.begin, t.end, t.depth);
        if (mid <= t.begin || mid >= t.end) {
            free(stack);
            return bo_error_set(err, BO_ERR_INTERNAL, "builder split [%u,%u) at %u", t.begin,
                                t.end, mid);
        }
        uint32_t l = tree->n_nodes, r = tree->n_nodes + 1;
        tree->n_nodes += 2;
        node->n_prims = 0;
        node->child[0] = l;
        node->child[1] = r;
        tree->nodes[l].parent = t.node;
        tree->nodes[r].parent = t.node;
        stack[sp++] = (build_task){r, mid, t.end, t.depth + 1};
        stack[sp++] = (build_task){l, t.begin, mid, t.depth + 1};
    }
    free(stack);
    return BO_OK;
}
