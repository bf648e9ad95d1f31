/* bvh_file: the encoder, the checksum, the mesh hash and the meta checks. The decoder is
 * bvh_file_decode.c. */
#include "bvh_file_internal.h"
#include "bvh_internal.h"
#include "core/build.h"

#include <math.h>
#include <stdlib.h>

void bvh_file_meta_defaults(bvh_file_meta *meta) {
    memset(meta, 0, sizeof *meta);
    meta->builder = BVH_FILE_BUILDER_UNKNOWN;
    meta->n_bins = 0;
    bvh_cost_params_defaults(&meta->cost);
    meta->collapsed = false;
    meta->max_leaf_size = 1;
    meta->optimized = false;
}

uint32_t bvh_file_crc32(const void *data, size_t len) {
    /* Slicing by 8 (Intel's, as zlib's): eight table lookups per 8 bytes, about four
     * times the byte-wise loop. The tables are built per call (2048 steps, nothing next
     * to a tree file's bytes) rather than kept in a static cache: core holds no global
     * state. */
    uint32_t t[8][256];
    for (uint32_t i = 0; i < 256; ++i) {
        uint32_t c = i;
        for (int k = 0; k < 8; ++k) {
            c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        }
        t[0][i] = c;
    }
    for (uint32_t i = 0; i < 256; ++i) {
        for (int k = 1; k < 8; ++k) {
            t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFFu];
        }
    }
    const uint8_t *p = data;
    uint32_t crc = 0xFFFFFFFFu;
    for (; len >= 8; len -= 8, p += 8) {
        uint32_t lo = crc ^ bvh__get_u32(p), hi = bvh__get_u32(p + 4);
        crc = t[7][lo & 0xFFu] ^ t[6][(lo >> 8) & 0xFFu] ^ t[5][(lo >> 16) & 0xFFu] ^
              t[4][lo >> 24] ^ t[3][hi & 0xFFu] ^ t[2][(hi >> 8) & 0xFFu] ^
              t[1][(hi >> 16) & 0xFFu] ^ t[0][hi >> 24];
    }
    for (; len > 0; --len, ++p) {
        crc = t[0][(crc ^ *p) & 0xFFu] ^ (crc >> 8);
    }
    return crc ^ 0xFFFFFFFFu;
}

#define FNV64_OFFSET 0xcbf29ce484222325ull
#define FNV64_PRIME  0x100000001b3ull

/* FNV-1a of v's four little-endian bytes. */
static uint64_t fnv_u32(uint64_t h, uint32_t v) {
    for (int k = 0; k < 4; ++k) {
        h ^= (v >> (8 * k)) & 0xFFu;
        h *= FNV64_PRIME;
    }
    return h;
}

uint64_t bvh_file_mesh_hash(const mesh *m) {
    uint32_t nv = mesh_n_vertices(m), nt = mesh_n_triangles(m);
    const float *pos = mesh_positions(m);
    const uint32_t *idx = mesh_indices(m);
    uint64_t h = fnv_u32(fnv_u32(FNV64_OFFSET, nv), nt);
    for (size_t i = 0; i < 3 * (size_t)nv; ++i) {
        uint32_t u;
        memcpy(&u, &pos[i], sizeof u);
        h = fnv_u32(h, u);
    }
    for (size_t i = 0; i < 3 * (size_t)nt; ++i) {
        h = fnv_u32(h, idx[i]);
    }
    return h;
}

bo_status bvh__file_check_meta(const bvh_file_meta *meta, bo_status status, bo_error *err) {
    if (meta->builder > BVH_BUILDER_BINNED && meta->builder != BVH_FILE_BUILDER_UNKNOWN) {
        return bo_error_set(err, status,
                            "builder %u is none of 0 (median), 1 (sweep), "
                            "2 (binned) or 0xFFFFFFFF (unknown)",
                            meta->builder);
    }
    bool binned = meta->builder == BVH_BUILDER_BINNED;
    if (binned ? meta->n_bins < 2 || meta->n_bins > 256 : meta->n_bins != 0) {
        return bo_error_set(err, status,
                            "%u bins for builder %u (binned needs 2..256, the "
                            "others 0)",
                            meta->n_bins, meta->builder);
    }
    if (!(meta->cost.ct > 0.0) || !isfinite(meta->cost.ct) || !(meta->cost.ci > 0.0) ||
        !isfinite(meta->cost.ci)) {
        return bo_error_set(err, status,
                            "cost constants C_T = %g, C_I = %g are not both "
                            "finite and positive",
                            meta->cost.ct, meta->cost.ci);
    }
    if (meta->collapsed ? meta->max_leaf_size < 1 : meta->max_leaf_size != 1) {
        return bo_error_set(err, status, "leaf cap %u with%s collapse (1 without, >= 1 with)",
                            meta->max_leaf_size, meta->collapsed ? "" : "out");
    }
    return BO_OK;
}

bo_status bvh__file_check_depth(const bvh_tree *tree, bo_status status, bo_error *err) {
    /* A preorder walk of (node, depth) pairs. When a node at depth d is popped, the stack
     * holds at most one pending sibling per level above it, so with the walk stopping at
     * the first node past the cap it never holds more than BVH_FILE_MAX_DEPTH + 2 pairs:
     * a few hundred KB at most, whatever the tree's size. */
    size_t cap = (size_t)BVH_FILE_MAX_DEPTH + 3;
    if ((size_t)tree->n_nodes + 1 < cap) {
        cap = (size_t)tree->n_nodes + 1;
    }
    uint32_t *stack = malloc(sizeof(uint32_t) * 2 * cap);
    if (stack == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory measuring a tree of %u nodes",
                            tree->n_nodes);
    }
    bo_status st = BO_OK;
    size_t sp = 0;
    stack[sp++] = tree->root;
    stack[sp++] = 0;
    while (sp > 0) {
        uint32_t depth = stack[--sp];
        uint32_t id = stack[--sp];
        if (depth > BVH_FILE_MAX_DEPTH) {
            st = bo_error_set(err, status,
                              "tree too deep: node %u is %u levels below the root, a tree file "
                              "holds at most %u (BVH_FILE_MAX_DEPTH)",
                              id, depth, BVH_FILE_MAX_DEPTH);
            break;
        }
        const bvh_node *n = &tree->nodes[id];
        if (bvh__is_leaf(n)) {
            continue;
        }
        if (sp + 4 > 2 * cap) { /* cannot happen on a tree bvh_validate accepted */
            st = bo_error_set(err, BO_ERR_INTERNAL, "node %u: depth walk stack full", id);
            break;
        }
        for (int c = 0; c < 2; ++c) {
            stack[sp++] = n->child[c];
            stack[sp++] = depth + 1;
        }
    }
    free(stack);
    return st;
}

/* The leaf policy of meta on the tree's actual leaves. */
static bo_status check_leaves(const bvh_tree *tree, const bvh_file_meta *meta, bo_error *err) {
    for (uint32_t i = 0; i < tree->n_nodes; ++i) {
        uint32_t n = tree->nodes[i].n_prims;
        if (n > meta->max_leaf_size) {
            return bo_error_set(err, BO_ERR_INVALID_ARG,
                                "leaf %u holds %u triangles, more than the leaf policy's %u (%s)",
                                i, n, meta->max_leaf_size,
                                meta->collapsed ? "the collapse's cap" : "no collapse");
        }
    }
    return BO_OK;
}

static void put_header(uint8_t *p, const bvh_tree *tree, const mesh *m, const bvh_file_meta *meta,
                       uint64_t size) {
    memcpy(p + BVH__OFF_MAGIC, bvh__file_magic, sizeof bvh__file_magic);
    bvh__put_u32(p + BVH__OFF_BYTE_ORDER, BVH__FILE_BYTE_ORDER);
    bvh__put_u32(p + BVH__OFF_VERSION, BVH_FILE_VERSION);
    bvh__put_u64(p + BVH__OFF_FILE_SIZE, size);
    bvh__put_u32(p + BVH__OFF_HEADER_SIZE, BVH_FILE_HEADER_SIZE);
    uint32_t flags = (meta->collapsed ? BVH_FILE_FLAG_COLLAPSED : 0u) |
                     (meta->optimized ? BVH_FILE_FLAG_OPTIMIZED : 0u);
    bvh__put_u32(p + BVH__OFF_FLAGS, flags);
    bvh__put_u32(p + BVH__OFF_N_TRIANGLES, mesh_n_triangles(m));
    bvh__put_u32(p + BVH__OFF_N_VERTICES, mesh_n_vertices(m));
    bvh__put_u64(p + BVH__OFF_MESH_HASH, bvh_file_mesh_hash(m));
    bvh__put_u32(p + BVH__OFF_N_NODES, tree->n_nodes);
    bvh__put_u32(p + BVH__OFF_N_ENTRIES, tree->n_prims);
    bvh__put_u32(p + BVH__OFF_ROOT, tree->root);
    bvh__put_u32(p + BVH__OFF_BUILDER, meta->builder);
    bvh__put_u32(p + BVH__OFF_N_BINS, meta->n_bins);
    bvh__put_u32(p + BVH__OFF_MAX_LEAF, meta->max_leaf_size);
    bvh__put_f64(p + BVH__OFF_CT, meta->cost.ct);
    bvh__put_f64(p + BVH__OFF_CI, meta->cost.ci);
    bvh__put_f64(p + BVH__OFF_SAH_COST, bvh_cost_sah(tree, &meta->cost));
}

static void put_nodes(uint8_t *p, const bvh_tree *tree) {
    for (uint32_t i = 0; i < tree->n_nodes; ++i, p += BVH_FILE_NODE_SIZE) {
        const bvh_node *n = &tree->nodes[i];
        for (int k = 0; k < 3; ++k) {
            bvh__put_f32(p + BVH__NODE_BOX + 4 * k, n->box.min[k]);
            bvh__put_f32(p + BVH__NODE_BOX + 12 + 4 * k, n->box.max[k]);
        }
        bvh__put_u32(p + BVH__NODE_PARENT, n->parent);
        bvh__put_u32(p + BVH__NODE_N_PRIMS, n->n_prims);
        bvh__put_u32(p + BVH__NODE_A, n->child[0]);
        /* A leaf's second link is unused in memory: 0 in the file, so that equal trees
         * give equal bytes. */
        bvh__put_u32(p + BVH__NODE_B, bvh__is_leaf(n) ? 0u : n->child[1]);
    }
}

bo_status bvh_file_encode(const bvh_tree *tree, const mesh *m, const bvh_file_meta *meta,
                          void **buf, size_t *len, bo_error *err) {
    *buf = NULL;
    *len = 0;
    bvh_file_meta defaults;
    if (meta == NULL) {
        bvh_file_meta_defaults(&defaults);
        meta = &defaults;
    }
    if (tree == NULL || m == NULL) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "bvh_file_encode: no tree or no mesh");
    }
    if (tree->n_prims != mesh_n_triangles(m)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "the tree has %u primitives, the mesh %u triangles", tree->n_prims,
                            mesh_n_triangles(m));
    }
    bo_error local;
    bo_error_clear(&local);
    if (bvh_validate_mesh(tree, m, &local) != BO_OK) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "the tree is not valid for the mesh: %s",
                            local.message);
    }
    bo_status st = bvh__file_check_meta(meta, BO_ERR_INVALID_ARG, err);
    if (st == BO_OK) {
        st = check_leaves(tree, meta, err);
    }
    if (st == BO_OK) {
        st = bvh__file_check_depth(tree, BO_ERR_LIMIT, err); /* the decoder's own cap */
    }
    if (st != BO_OK) {
        return st;
    }
    uint64_t size = bvh__file_size_for(tree->n_nodes, tree->n_prims);
    uint8_t *p = size <= SIZE_MAX ? malloc((size_t)size) : NULL;
    if (p == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate %llu bytes for the tree file",
                            (unsigned long long)size);
    }
    put_header(p, tree, m, meta, size);
    uint8_t *q = p + BVH_FILE_HEADER_SIZE;
    put_nodes(q, tree);
    q += (size_t)BVH_FILE_NODE_SIZE * tree->n_nodes;
    for (uint32_t i = 0; i < tree->n_prims; ++i, q += 4) {
        bvh__put_u32(q, tree->prim_idx[i]);
    }
    bvh__put_u32(q, bvh_file_crc32(p, (size_t)size - BVH__FILE_CHECKSUM_SIZE));
    *buf = p;
    *len = (size_t)size;
    return BO_OK;
}
