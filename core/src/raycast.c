/* ray_bvh: the flattened copy of a bvh_tree (layout in raycast_internal.h), made in one
 * preorder pass that gathers each leaf's triangles into contiguous slots. */
#include "core/raycast.h"

#include "bvh_internal.h"
#include "raycast_internal.h"

#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

/* A pending inner node of the source tree: where its flattened index must be written. */
typedef struct flat_item {
    uint32_t src;
    uint32_t parent; /* flattened parent; BVH_NONE for the root */
    uint32_t which;  /* child slot in the parent */
    uint32_t depth;
} flat_item;

/* A leaf met by the preorder walk: what fill_leaves needs of its source node (read
 * again later, the nodes would be cache misses) and the child slot it fills. Its
 * triangles are copied afterwards, in slot order. */
typedef struct flat_leaf {
    aabb box;
    uint32_t first_prim, n_prims; /* its range of tree->prim_idx */
    uint32_t dst, which;
} flat_leaf;

typedef struct flat_ctx {
    const bvh_tree *tree;
    const mesh *m;
    ray_bvh *rb;
    uint32_t node_cap; /* nodes allocated */
    flat_leaf *leaves; /* n_prims entries: a leaf holds at least one primitive */
    uint32_t n_slots;  /* slots handed out to the leaves so far */
    uint32_t n_threads; /* for the copy of the corners */
    bo_error *err;
} flat_ctx;

/* Writes child c of flattened node dst. */
static void set_child(ray_bvh *rb, uint32_t dst, uint32_t c, const aabb *b, uint32_t ref,
                      uint32_t count) {
    if (rb->width == 8) {
        ray__node8 *n = &rb->nodes8[dst];
        for (size_t k = 0; k < 3; ++k) {
            n->bounds[2 * k][c] = b->min[k];
            n->bounds[2 * k + 1][c] = b->max[k];
        }
        n->ref[c] = ref;
        n->count[c] = count;
    } else if (rb->width == 4) {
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
    if (rb->width == 8) {
        rb->nodes8[dst].ref[c] = ref;
    } else if (rb->width == 4) {
        rb->nodes4[dst].ref[c] = ref;
    } else {
        rb->nodes[dst].ref[c] = ref;
    }
}

/* The children of a flattened node: the source node's two children, then, while there
 * is room, the inner child with the largest area replaced by its own two children
 * (the usual collapse of a binary tree into a wider one, by the SAH's hit probability;
 * the leaves stay the same). At width 8 the children are then ordered by area, largest
 * first: the any-hit kernels visit them in slot order, and the child a ray most likely
 * enters is the likeliest to hold an occluder. */
static uint32_t gather_children(const bvh_tree *t, uint32_t src, uint32_t width,
                                uint32_t out[8]) {
    const bvh_node *sn = &t->nodes[src];
    double area[8]; /* each child's half area; -1 for a leaf (never opened) */
    uint32_t n = 0;
    for (uint32_t c = 0; c < 2; ++c) {
        const bvh_node *cn = &t->nodes[sn->child[c]];
        aabb box = cn->box;
        out[n] = sn->child[c];
        area[n++] = bvh__is_leaf(cn) ? -1.0 : aabb_half_area(&box);
    }
    while (n < width) {
        uint32_t pick = 0;
        for (uint32_t i = 1; i < n; ++i) {
            pick = area[i] > area[pick] ? i : pick;
        }
        if (area[pick] < 0.0) {
            break; /* only leaves left */
        }
        const bvh_node *c = &t->nodes[out[pick]];
        for (uint32_t k = 0; k < 2; ++k) {
            const bvh_node *g = &t->nodes[c->child[k]];
            aabb box = g->box;
            uint32_t slot = k == 0 ? pick : n++;
            out[slot] = c->child[k];
            area[slot] = bvh__is_leaf(g) ? -1.0 : aabb_half_area(&box);
        }
    }
    if (width == 8) {
        for (uint32_t i = 0; i < n; ++i) { /* leaves too: the order is by every area */
            if (area[i] < 0.0) {
                aabb box = t->nodes[out[i]].box;
                area[i] = aabb_half_area(&box);
            }
        }
        for (uint32_t i = 1; i < n; ++i) { /* insertion sort; equal areas keep their order */
            uint32_t x = out[i];
            double a = area[i];
            uint32_t j = i;
            while (j > 0 && area[j - 1] < a) {
                out[j] = out[j - 1];
                area[j] = area[j - 1];
                --j;
            }
            out[j] = x;
            area[j] = a;
        }
    }
    return n;
}

/* Hands the leaf the next leaf->n_prims slots; its triangles are copied later. */
static bo_status emit_leaf(flat_ctx *cx, uint32_t src, uint32_t dst, uint32_t which,
                           uint32_t *ref, uint32_t *count) {
    const bvh_node *leaf = &cx->tree->nodes[src];
    *ref = 0;
    *count = 0;
    if (leaf->n_prims > cx->tree->n_prims - cx->n_slots ||
        cx->rb->n_leaves == cx->tree->n_prims) {
        /* Only a tree whose links loop reaches a primitive (or a leaf) twice. */
        return bo_error_set(cx->err, BO_ERR_INVALID_ARG,
                            "ray_bvh_create: the tree's leaves hold more than its %u primitives",
                            cx->tree->n_prims);
    }
    *ref = cx->n_slots;
    *count = leaf->n_prims;
    cx->n_slots += leaf->n_prims;
    cx->leaves[cx->rb->n_leaves++] =
        (flat_leaf){leaf->box, leaf->child[0], leaf->n_prims, dst, which};
    return BO_OK;
}

static void set_leaf(ray_bvh *rb, uint32_t dst, uint32_t c, uint32_t ref, uint32_t count) {
    uint32_t *refs = rb->width == 8   ? rb->nodes8[dst].ref
                     : rb->width == 4 ? rb->nodes4[dst].ref
                                      : rb->nodes[dst].ref;
    uint32_t *counts = rb->width == 8   ? rb->nodes8[dst].count
                       : rb->width == 4 ? rb->nodes4[dst].count
                                        : rb->nodes[dst].count;
    refs[c] = ref;
    counts[c] = count;
}

/* How far ahead fill_leaves asks for a slot's index triple, and for its corners. */
#define PREFETCH_INDICES 32u
#define PREFETCH_CORNERS 16u

/* Slots [begin, end) of a copy of the corners (copy_corners_threads). */
typedef struct corner_part {
    const mesh *m;
    ray__tri *tris;
    uint32_t begin, end;
} corner_part;

static void *copy_corners(void *arg) {
    const corner_part *part = arg;
    const uint32_t *ix = mesh_indices(part->m);
    const float *pos = mesh_positions(part->m);
    ray__tri *tris = part->tris;
    for (uint32_t s = part->begin; s < part->end; ++s) {
        if (s + PREFETCH_INDICES < part->end) {
            __builtin_prefetch(ix + 3 * (size_t)tris[s + PREFETCH_INDICES].prim_idx);
        }
        if (s + PREFETCH_CORNERS < part->end) {
            const uint32_t *c = ix + 3 * (size_t)tris[s + PREFETCH_CORNERS].prim_idx;
            for (int k = 0; k < 3; ++k) {
                __builtin_prefetch(pos + 3 * (size_t)c[k]);
            }
        }
        ray__tri *slot = &tris[s];
        mesh_triangle(part->m, slot->prim_idx, slot->v, slot->v + 3, slot->v + 6);
    }
    return NULL;
}

/* Trees at least this large copy their corners on cx->n_threads threads: the copy is
 * cache misses and page faults, which overlap on two cores (starting a thread costs
 * about 50 us). */
#define THREADED_SLOTS 65536u
#define MAX_COPY_THREADS 8u

/* The corners of every slot (whose prim_idx is set), in equal shares of the slots. */
static void copy_corners_threads(flat_ctx *cx) {
    uint32_t n = cx->n_threads < MAX_COPY_THREADS ? cx->n_threads : MAX_COPY_THREADS;
    if (n < 2 || cx->n_slots < THREADED_SLOTS) {
        corner_part all = {cx->m, cx->rb->tris, 0, cx->n_slots};
        (void)copy_corners(&all);
        return;
    }
    corner_part parts[MAX_COPY_THREADS];
    pthread_t threads[MAX_COPY_THREADS];
    bool started[MAX_COPY_THREADS] = {false};
    for (uint32_t i = 0; i < n; ++i) {
        parts[i] = (corner_part){cx->m, cx->rb->tris, (uint32_t)((uint64_t)cx->n_slots * i / n),
                                 (uint32_t)((uint64_t)cx->n_slots * (i + 1) / n)};
    }
    for (uint32_t i = 1; i < n; ++i) {
        started[i] = pthread_create(&threads[i], NULL, copy_corners, &parts[i]) == 0;
    }
    (void)copy_corners(&parts[0]);
    for (uint32_t i = 1; i < n; ++i) {
        if (started[i]) {
            (void)pthread_join(threads[i], NULL);
        } else {
            (void)copy_corners(&parts[i]); /* no thread: the caller's share grows */
        }
    }
}

/* Copies every leaf's triangles into its slots, then drops the degenerate ones (never
 * hit) and checks each triangle against its leaf's box. The tree's leaf order is the
 * space's, the mesh's is the file's: each slot's corners are a few cache misses, so the
 * copy runs over all slots in order with the index triples and the corners of the slots
 * ahead prefetched (done leaf by leaf, the misses came one after another: most of the
 * flattening time), in shares on several threads for a large tree. */
static bo_status fill_leaves(flat_ctx *cx) {
    ray_bvh *rb = cx->rb;
    const bvh_tree *tree = cx->tree;
    uint32_t s = 0;
    for (uint32_t l = 0; l < rb->n_leaves; ++l) {
        const flat_leaf *fl = &cx->leaves[l];
        for (uint32_t i = 0; i < fl->n_prims; ++i) {
            rb->tris[s++].prim_idx = tree->prim_idx[fl->first_prim + i];
        }
    }
    copy_corners_threads(cx);
    uint32_t kept = 0;
    s = 0;
    for (uint32_t l = 0; l < rb->n_leaves; ++l) {
        const flat_leaf *fl = &cx->leaves[l];
        uint32_t first = kept;
        for (uint32_t i = 0; i < fl->n_prims; ++i, ++s) {
            const ray__tri *slot = &rb->tris[s];
            aabb tb = aabb_empty();
            for (size_t c = 0; c < 3; ++c) {
                aabb_grow_point(&tb, slot->v + 3 * c);
            }
            if (!aabb_contains(&fl->box, &tb)) {
                return bo_error_set(cx->err, BO_ERR_INVALID_ARG,
                                    "ray_bvh_create: triangle %u lies outside the box of its "
                                    "leaf (was the tree built over another mesh?)",
                                    slot->prim_idx);
            }
            if (!ray__tri_degenerate(slot->v)) {
                rb->tris[kept++] = *slot; /* kept <= s: moves down only */
            }
        }
        set_leaf(rb, fl->dst, fl->which, first, kept - first);
    }
    rb->n_tris = kept;
    return BO_OK;
}

/* Flattens the inner node it->src into the next node; pushes its inner children. */
static bo_status emit_inner(flat_ctx *cx, const flat_item *it, flat_item *stack, size_t *sp) {
    ray_bvh *rb = cx->rb;
    uint32_t dst = rb->n_nodes++;
    if (it->parent != BVH_NONE) {
        set_ref(rb, it->parent, it->which, dst);
    }
    uint32_t ch[8];
    uint32_t n = gather_children(cx->tree, it->src, rb->width, ch);
    aabb empty = aabb_empty();
    for (uint32_t c = n; c < rb->width; ++c) {
        set_child(rb, dst, c, &empty, 0, 0);
    }
    for (uint32_t c = n; c-- > 0;) { /* the last pushed first, so child 0 comes next */
        const bvh_node *cn = &cx->tree->nodes[ch[c]];
        if (bvh__is_leaf(cn)) {
            uint32_t ref, count;
            bo_status st = emit_leaf(cx, ch[c], dst, c, &ref, &count);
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
    bo_status st = emit_leaf(cx, cx->tree->root, dst, 0, &ref, &count);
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

static bo_status walk(flat_ctx *cx) {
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

/* The preorder walk that lays out the nodes, then the triangles' copy. */
static bo_status flatten(flat_ctx *cx) {
    cx->leaves = malloc(sizeof *cx->leaves * (size_t)cx->tree->n_prims);
    if (!cx->leaves) {
        return bo_error_set(cx->err, BO_ERR_NOMEM, "ray_bvh_create: no memory for %u leaves",
                            cx->tree->n_prims);
    }
    bo_status st = walk(cx);
    if (st == BO_OK) {
        st = fill_leaves(cx);
    }
    free(cx->leaves);
    return st;
}

void ray_bvh_config_defaults(ray_bvh_config *cfg) {
    cfg->width = 8;
    cfg->isa = RAY_ISA_AUTO;
    cfg->n_threads = 1;
}

static size_t node_size(uint32_t width) {
    return width == 8 ? sizeof(ray__node8) : width == 4 ? sizeof(ray__node4) : sizeof(ray__node);
}

/* Node memory, 64-byte aligned, for n nodes of the given width. */
static void *alloc_nodes(uint32_t width, size_t n) {
    size_t bytes = node_size(width) * (n > 0 ? n : 1);
    return aligned_alloc(64, (bytes + 63) / 64 * 64);
}

static void *node_mem(const ray_bvh *rb) {
    return rb->width == 8   ? (void *)rb->nodes8
           : rb->width == 4 ? (void *)rb->nodes4
                            : (void *)rb->nodes;
}

static void set_node_mem(ray_bvh *rb, void *mem) {
    rb->nodes = rb->width == 2 ? mem : NULL;
    rb->nodes4 = rb->width == 4 ? mem : NULL;
    rb->nodes8 = rb->width == 8 ? mem : NULL;
}

ray__isa ray__isa_best(void) {
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl")) {
        return RAY__ISA_AVX512;
    }
    if (__builtin_cpu_supports("avx2")) {
        return RAY__ISA_AVX2;
    }
#endif
    return RAY__ISA_SSE2;
}

/* The kernels for a requested instruction set: the one asked for, at most the best the
 * CPU has (an ISA the CPU lacks falls back, never faults). AUTO asks for AVX2: on the
 * AVX-512 machines here the AVX-512 kernels traced at 0.90x the AVX2 ones (median over
 * sponza, conference and sibenik, bench/results/isa_compare.md). */
static ray__isa pick_isa(ray_isa want) {
    ray__isa best = ray__isa_best();
    ray__isa asked = want == RAY_ISA_SSE2     ? RAY__ISA_SSE2
                     : want == RAY_ISA_AVX512 ? RAY__ISA_AVX512
                                              : RAY__ISA_AVX2;
    return asked < best ? asked : best;
}

bo_status ray_bvh_create(const bvh_tree *tree, const mesh *m, const ray_bvh_config *cfg,
                         ray_bvh **out, bo_error *err) {
    *out = NULL;
    ray_bvh_config def;
    if (!cfg) {
        ray_bvh_config_defaults(&def);
        cfg = &def;
    }
    if (cfg->width != 2 && cfg->width != 4 && cfg->width != 8) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "ray_bvh_create: width %u (2, 4 or 8)",
                            cfg->width);
    }
    if (cfg->isa != RAY_ISA_AUTO && cfg->isa != RAY_ISA_SSE2 && cfg->isa != RAY_ISA_AVX2 &&
        cfg->isa != RAY_ISA_AVX512) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "ray_bvh_create: unknown isa %d",
                            (int)cfg->isa);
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
    rb->isa = pick_isa(cfg->isa);
    /* One flattened node per source inner node at most (a binary tree over n leaves has
     * n - 1 of them, and n_nodes counts every node). Allocated at that bound instead of
     * a counting pass over the tree: the pages past the nodes actually written are never
     * touched, so they cost nothing. */
    uint32_t n_alloc = tree->n_nodes / 2 + 1;
    if (n_alloc > tree->n_prims) {
        n_alloc = tree->n_prims; /* >= inner nodes + 1; flatten stops there with an error */
    }
    set_node_mem(rb, alloc_nodes(rb->width, n_alloc));
    rb->tris = malloc(sizeof(ray__tri) * (size_t)tree->n_prims);
    if (!node_mem(rb) || !rb->tris) {
        goto nomem;
    }
    flat_ctx cx = {tree, m, rb, n_alloc, NULL, 0, cfg->n_threads, err};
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
        free(rb->slot_key);
        free(rb->key_lo);
        free(rb->key_hi);
        free(rb);
    }
}

void ray_bvh_get_info(const ray_bvh *rb, ray_bvh_info *out) {
    out->width = rb->width;
    out->isa = rb->width != 8                 ? RAY_ISA_SSE2
               : rb->isa == RAY__ISA_AVX512 ? RAY_ISA_AVX512
               : rb->isa == RAY__ISA_AVX2   ? RAY_ISA_AVX2
                                            : RAY_ISA_SSE2;
    out->n_nodes = rb->n_nodes;
    out->n_leaves = rb->n_leaves;
    out->n_tris = rb->n_tris;
    out->depth = rb->depth;
    out->bytes = sizeof *rb + node_size(rb->width) * rb->n_nodes + sizeof(ray__tri) * rb->n_tris;
    if (rb->slot_key != NULL) {
        out->bytes += sizeof(uint32_t) * (rb->n_tris + 2 * (size_t)rb->n_nodes * rb->width);
    }
}
