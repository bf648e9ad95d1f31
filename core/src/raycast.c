/* ray_bvh: the flattened copy of a bvh_tree (layout in raycast_internal.h), made in one
 * preorder pass that gathers each leaf's triangles into contiguous slots. */
#include "core/raycast.h"

#include "bvh_internal.h"
#include "raycast_internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* A pending inner node of the source tree: where its flattened index must be written. */
typedef struct flat_item {
    uint32_t src;
    uint32_t parent; /* flattened parent; BVH_NONE for the root */
    uint32_t which;  /* child slot in the parent */
    uint32_t depth;
} flat_item;

typedef struct flat_ctx {
    const bvh_tree *tree;
    const mesh *m;
    ray_bvh *rb;
    uint32_t node_cap; /* nodes allocated */
    bo_error *err;
} flat_ctx;

/* Writes child c of flattened node dst. */
static void set_child(ray_bvh *rb, uint32_t dst, uint32_t c, const aabb *b, uint32_t ref,
                      uint32_t count) {
    if (rb->width == 4) {
        ray__node4 *n = &rb->nodes4[dst];
        for (size_t k = 0; k < 3; ++k) {
            n->bounds[2 * k][c] = b->min[k];
            n->bounds[2 * k + 1][c] = b->max[k];
        }
        n->ref[c] = ref;
        n->count[c] = count;
    } else {
        ray__node *n = &rb->nodes[dst];
        for (int k = 0; k < 3; ++k) {
            n->bounds[k][c] = b->min[k];
            n->bounds[k][2 + c] = b->max[k];
        }
        n->ref[c] = ref;
        n->count[c] = count;
    }
}

static void set_ref(ray_bvh *rb, uint32_t dst, uint32_t c, uint32_t ref) {
    if (rb->width == 4) {
        rb->nodes4[dst].ref[c] = ref;
    } else {
        rb->nodes[dst].ref[c] = ref;
    }
}

/* The children of a flattened node: the source node's two children, then, while there
 * is room, the inner child with the largest area replaced by its own two children
 * (the usual collapse of a binary tree into a wider one; the leaves stay the same). */
static uint32_t gather_children(const bvh_tree *t, uint32_t src, uint32_t width,
                                uint32_t out[4]) {
    const bvh_node *sn = &t->nodes[src];
    uint32_t n = 2;
    out[0] = sn->child[0];
    out[1] = sn->child[1];
    while (n < width) {
        uint32_t pick = UINT32_MAX;
        double pick_area = -1.0;
        for (uint32_t i = 0; i < n; ++i) {
            const bvh_node *c = &t->nodes[out[i]];
            if (bvh__is_leaf(c)) {
                continue;
            }
            aabb box = c->box;
            double area = aabb_half_area(&box);
            if (area > pick_area) {
                pick = i;
                pick_area = area;
            }
        }
        if (pick == UINT32_MAX) {
            break;
        }
        const bvh_node *c = &t->nodes[out[pick]];
        out[pick] = c->child[0];
        out[n++] = c->child[1];
    }
    return n;
}

/* Copies the leaf's triangles (degenerate ones left out) to the next slots. */
static bo_status emit_leaf(flat_ctx *cx, const bvh_node *leaf, uint32_t *ref, uint32_t *count) {
    ray_bvh *rb = cx->rb;
    *ref = rb->n_tris;
    *count = 0;
    if (leaf->n_prims > cx->tree->n_prims - rb->n_tris) {
        /* Only a tree whose links loop reaches a primitive twice. */
        return bo_error_set(cx->err, BO_ERR_INVALID_ARG,
                            "ray_bvh_create: the tree's leaves hold more than its %u primitives",
                            cx->tree->n_prims);
    }
    for (uint32_t i = 0; i < leaf->n_prims; ++i) {
        uint32_t p = cx->tree->prim_idx[leaf->child[0] + i];
        ray__tri *slot = &rb->tris[rb->n_tris];
        mesh_triangle(cx->m, p, slot->v, slot->v + 3, slot->v + 6);
        aabb tb = aabb_empty();
        for (size_t c = 0; c < 3; ++c) {
            aabb_grow_point(&tb, slot->v + 3 * c);
        }
        aabb leaf_box = leaf->box;
        if (!aabb_contains(&leaf_box, &tb)) {
            return bo_error_set(cx->err, BO_ERR_INVALID_ARG,
                                "ray_bvh_create: triangle %u lies outside the box of its leaf "
                                "(was the tree built over another mesh?)",
                                p);
        }
        if (ray__tri_degenerate(slot->v)) {
            continue; /* never hit: leave it out */
        }
        slot->prim_idx = p;
        ++rb->n_tris;
    }
    *count = rb->n_tris - *ref;
    ++rb->n_leaves;
    return BO_OK;
}

/* Flattens the inner node it->src into the next node; pushes its inner children. */
static bo_status emit_inner(flat_ctx *cx, const flat_item *it, flat_item *stack, size_t *sp) {
    ray_bvh *rb = cx->rb;
    uint32_t dst = rb->n_nodes++;
    if (it->parent != BVH_NONE) {
        set_ref(rb, it->parent, it->which, dst);
    }
    uint32_t ch[4];
    uint32_t n = gather_children(cx->tree, it->src, rb->width, ch);
    aabb empty = aabb_empty();
    for (uint32_t c = n; c < rb->width; ++c) {
        set_child(rb, dst, c, &empty, 0, 0);
    }
    for (uint32_t c = n; c-- > 0;) { /* the last pushed first, so child 0 comes next */
        const bvh_node *cn = &cx->tree->nodes[ch[c]];
        if (bvh__is_leaf(cn)) {
            uint32_t ref, count;
            bo_status st = emit_leaf(cx, cn, &ref, &count);
            if (st != BO_OK) {
                return st;
            }
            aabb box = cn->box;
            set_child(rb, dst, c, &box, ref, count);
            if (it->depth + 1 > rb->depth) {
                rb->depth = it->depth + 1;
            }
        } else {
            if (*sp > cx->tree->n_prims) {
                /* More pending nodes than a tree has inner nodes: its links loop. */
                return bo_error_set(cx->err, BO_ERR_INVALID_ARG,
                                    "ray_bvh_create: the tree has more inner nodes than "
                                    "primitives");
            }
            aabb box = cn->box;
            set_child(rb, dst, c, &box, BVH_NONE, RAY__INNER); /* ref patched later */
            flat_item *ci = &stack[(*sp)++];
            ci->src = ch[c];
            ci->parent = dst;
            ci->which = c;
            ci->depth = it->depth + 1;
        }
    }
    return BO_OK;
}

/* A root leaf becomes an inner node with the leaf as its only child. */
static bo_status emit_root_leaf(flat_ctx *cx) {
    ray_bvh *rb = cx->rb;
    const bvh_node *sn = &cx->tree->nodes[cx->tree->root];
    uint32_t dst = rb->n_nodes++;
    uint32_t ref, count;
    bo_status st = emit_leaf(cx, sn, &ref, &count);
    if (st != BO_OK) {
        return st;
    }
    aabb box = sn->box;
    set_child(rb, dst, 0, &box, ref, count);
    aabb empty = aabb_empty();
    for (uint32_t c = 1; c < rb->width; ++c) {
        set_child(rb, dst, c, &empty, 0, 0);
    }
    rb->depth = 1;
    return BO_OK;
}

/* The number of nodes flatten will emit: a dry run of its preorder walk, which reads the
 * source nodes only. Exact, so that the node array is allocated once at its size (an
 * upper bound plus a shrinking copy cost the copy and the first touch of both arrays'
 * pages). `stack` has room for n_prims + 1 entries. */
static uint32_t count_flat_nodes(const bvh_tree *tree, uint32_t width,
                                 uint32_t *stack) {
    if (bvh__is_leaf(&tree->nodes[tree->root])) {
        return 1;
    }
    uint32_t n_nodes = 0;
    size_t sp = 0;
    stack[sp++] = tree->root;
    while (sp > 0) {
        uint32_t src = stack[--sp];
        if (++n_nodes > tree->n_prims) {
            return UINT32_MAX; /* not a valid tree: flatten reports it */
        }
        uint32_t ch[4];
        uint32_t n = gather_children(tree, src, width, ch);
        for (uint32_t c = 0; c < n; ++c) {
            if (!bvh__is_leaf(&tree->nodes[ch[c]])) {
                if (sp > tree->n_prims) {
                    return UINT32_MAX; /* more pending than inner nodes: a loop */
                }
                stack[sp++] = ch[c];
            }
        }
    }
    return n_nodes;
}

static bo_status flatten(flat_ctx *cx) {
    const bvh_tree *tree = cx->tree;
    if (bvh__is_leaf(&tree->nodes[tree->root])) {
        return emit_root_leaf(cx);
    }
    /* At most one pending item per source inner node, and there are < n_prims. */
    flat_item *stack = malloc(sizeof *stack * ((size_t)tree->n_prims + 1));
    if (!stack) {
        return bo_error_set(cx->err, BO_ERR_NOMEM, "ray_bvh_create: no memory for %u items",
                            tree->n_prims);
    }
    bo_status st = BO_OK;
    size_t sp = 0;
    stack[sp++] = (flat_item){tree->root, BVH_NONE, 0, 0};
    while (sp > 0 && st == BO_OK) {
        flat_item it = stack[--sp];
        if (cx->rb->n_nodes >= cx->node_cap) {
            st = bo_error_set(cx->err, BO_ERR_INVALID_ARG,
                              "ray_bvh_create: the tree has more inner nodes than primitives");
            break;
        }
        st = emit_inner(cx, &it, stack, &sp);
    }
    free(stack);
    return st;
}

void ray_bvh_config_defaults(ray_bvh_config *cfg) {
    cfg->width = 4;
}

static size_t node_size(uint32_t width) {
    return width == 4 ? sizeof(ray__node4) : sizeof(ray__node);
}

/* Node memory, 64-byte aligned, for n nodes of the given width. */
static void *alloc_nodes(uint32_t width, size_t n) {
    size_t bytes = node_size(width) * (n > 0 ? n : 1);
    return aligned_alloc(64, (bytes + 63) / 64 * 64);
}

static void *node_mem(const ray_bvh *rb) {
    return rb->width == 4 ? (void *)rb->nodes4 : (void *)rb->nodes;
}

static void set_node_mem(ray_bvh *rb, void *mem) {
    rb->nodes = rb->width == 4 ? NULL : mem;
    rb->nodes4 = rb->width == 4 ? mem : NULL;
}

bo_status ray_bvh_create(const bvh_tree *tree, const mesh *m, const ray_bvh_config *cfg,
                         ray_bvh **out, bo_error *err) {
    *out = NULL;
    ray_bvh_config def;
    if (!cfg) {
        ray_bvh_config_defaults(&def);
        cfg = &def;
    }
    if (cfg->width != 2 && cfg->width != 4) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "ray_bvh_create: width %u (2 or 4)",
                            cfg->width);
    }
    if (!tree || !m || tree->root == BVH_NONE || tree->n_prims == 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "ray_bvh_create: %s",
                            (!tree || !m) ? "NULL tree or mesh" : "the tree is empty");
    }
    if (tree->n_prims != mesh_n_triangles(m)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "ray_bvh_create: the tree has %u primitives but the mesh %u "
                            "triangles",
                            tree->n_prims, mesh_n_triangles(m));
    }
    ray_bvh *rb = calloc(1, sizeof *rb);
    bo_status st = BO_ERR_NOMEM;
    if (!rb) {
        goto nomem;
    }
    rb->width = cfg->width;
    uint32_t *count_stack = malloc(sizeof *count_stack * ((size_t)tree->n_prims + 1));
    if (!count_stack) {
        goto nomem;
    }
    uint32_t n_alloc = count_flat_nodes(tree, rb->width, count_stack);
    free(count_stack);
    if (n_alloc > tree->n_prims) {
        n_alloc = tree->n_prims; /* >= inner nodes + 1; flatten stops there with an error */
    }
    set_node_mem(rb, alloc_nodes(rb->width, n_alloc));
    rb->tris = malloc(sizeof(ray__tri) * (size_t)tree->n_prims);
    if (!node_mem(rb) || !rb->tris) {
        goto nomem;
    }
    flat_ctx cx = {tree, m, rb, n_alloc, err};
    st = flatten(&cx);
    if (st != BO_OK) {
        goto fail;
    }
    /* The pushed entries belong to distinct inner ancestors of the current node, at most
     * width - 1 each. */
    rb->stack_need = (rb->width - 1) * rb->depth + 2;
    if (rb->n_tris > 0 && rb->n_tris < tree->n_prims) {
        ray__tri *t = realloc(rb->tris, sizeof(ray__tri) * rb->n_tris);
        if (t) {
            rb->tris = t;
        }
    }
    *out = rb;
    return BO_OK;
nomem:
    st = bo_error_set(err, BO_ERR_NOMEM, "ray_bvh_create: no memory for %u triangles",
                      tree->n_prims);
fail:
    ray_bvh_destroy(rb);
    return st;
}

void ray_bvh_destroy(ray_bvh *rb) {
    if (rb) {
        free(node_mem(rb));
        free(rb->tris);
        free(rb);
    }
}

void ray_bvh_get_info(const ray_bvh *rb, ray_bvh_info *out) {
    out->width = rb->width;
    out->n_nodes = rb->n_nodes;
    out->n_leaves = rb->n_leaves;
    out->n_tris = rb->n_tris;
    out->depth = rb->depth;
    out->bytes = sizeof *rb + node_size(rb->width) * rb->n_nodes + sizeof(ray__tri) * rb->n_tris;
}
