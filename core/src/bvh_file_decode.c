/* bvh_file: the decoder. Input is untrusted: every count is checked against the buffer
 * before it is used, every link before it is followed, and the node graph is walked with
 * an explicit stack, so a crafted file gives an error and never a crash. */
#include "build_internal.h"
#include "bvh_file_internal.h"
#include "bvh_internal.h"

#include <math.h>

/* The first checks: magic, byte order, version, then the header's own size. */
static bo_status check_prefix(const uint8_t *p, size_t len, bo_error *err) {
    size_t n_magic = sizeof bvh__file_magic;
    if (memcmp(p, bvh__file_magic, len < n_magic ? len : n_magic) != 0) {
        return bo_error_set(err, BO_ERR_PARSE,
                            "not a bvhopt tree file: bad magic (the first bytes are %02x %02x "
                            "%02x %02x, expected 89 42 56 48)",
                            p[0], len > 1 ? p[1] : 0u, len > 2 ? p[2] : 0u, len > 3 ? p[3] : 0u);
    }
    if (len < BVH__OFF_VERSION + 4) {
        return bo_error_set(err, BO_ERR_PARSE,
                            "truncated: %zu bytes, shorter than the %u-byte "
                            "header",
                            len, BVH_FILE_HEADER_SIZE);
    }
    uint32_t order = bvh__get_u32(p + BVH__OFF_BYTE_ORDER);
    if (order == BVH__FILE_BYTE_SWAPPED) {
        return bo_error_set(err, BO_ERR_PARSE,
                            "wrong byte order: the file was written "
                            "big-endian; tree files are little-endian");
    }
    if (order != BVH__FILE_BYTE_ORDER) {
        return bo_error_set(err, BO_ERR_PARSE, "bad byte-order mark 0x%08x (expected 0x%08x)",
                            order, BVH__FILE_BYTE_ORDER);
    }
    uint32_t version = bvh__get_u32(p + BVH__OFF_VERSION);
    if (version != BVH_FILE_VERSION) {
        return bo_error_set(err, BO_ERR_PARSE,
                            "unsupported version %u (this build reads "
                            "version %u)",
                            version, BVH_FILE_VERSION);
    }
    if (len < BVH_FILE_HEADER_SIZE) {
        return bo_error_set(err, BO_ERR_PARSE,
                            "truncated: %zu bytes, shorter than the %u-byte "
                            "header",
                            len, BVH_FILE_HEADER_SIZE);
    }
    return BO_OK;
}

/* The size in the header against the buffer, then the checksum. */
static bo_status check_size_and_checksum(const uint8_t *p, size_t len, bo_error *err) {
    uint64_t size = bvh__get_u64(p + BVH__OFF_FILE_SIZE);
    const uint64_t least = BVH_FILE_HEADER_SIZE + BVH__FILE_CHECKSUM_SIZE;
    if (size < least) {
        return bo_error_set(err, BO_ERR_PARSE,
                            "bad file size %llu in the header (at least "
                            "%llu)",
                            (unsigned long long)size, (unsigned long long)least);
    }
    if ((uint64_t)len < size) {
        return bo_error_set(err, BO_ERR_PARSE, "truncated: %zu of %llu bytes", len,
                            (unsigned long long)size);
    }
    if ((uint64_t)len > size) {
        return bo_error_set(err, BO_ERR_PARSE,
                            "%zu bytes where the header says %llu (data "
                            "after the end)",
                            len, (unsigned long long)size);
    }
    uint32_t stored = bvh__get_u32(p + len - BVH__FILE_CHECKSUM_SIZE);
    uint32_t computed = bvh_file_crc32(p, len - BVH__FILE_CHECKSUM_SIZE);
    if (stored != computed) {
        return bo_error_set(err, BO_ERR_PARSE,
                            "checksum mismatch: stored 0x%08x, computed "
                            "0x%08x (the file is corrupted)",
                            stored, computed);
    }
    return BO_OK;
}

static void get_info(const uint8_t *p, bvh_file_info *info) {
    memset(info, 0, sizeof *info);
    uint32_t flags = bvh__get_u32(p + BVH__OFF_FLAGS);
    info->version = bvh__get_u32(p + BVH__OFF_VERSION);
    info->file_size = bvh__get_u64(p + BVH__OFF_FILE_SIZE);
    info->n_triangles = bvh__get_u32(p + BVH__OFF_N_TRIANGLES);
    info->n_vertices = bvh__get_u32(p + BVH__OFF_N_VERTICES);
    info->mesh_hash = bvh__get_u64(p + BVH__OFF_MESH_HASH);
    info->n_nodes = bvh__get_u32(p + BVH__OFF_N_NODES);
    info->n_entries = bvh__get_u32(p + BVH__OFF_N_ENTRIES);
    info->root = bvh__get_u32(p + BVH__OFF_ROOT);
    info->sah_cost = bvh__get_f64(p + BVH__OFF_SAH_COST);
    bvh_file_meta *m = &info->meta;
    m->builder = bvh__get_u32(p + BVH__OFF_BUILDER);
    m->n_bins = bvh__get_u32(p + BVH__OFF_N_BINS);
    m->max_leaf_size = bvh__get_u32(p + BVH__OFF_MAX_LEAF);
    m->cost.ct = bvh__get_f64(p + BVH__OFF_CT);
    m->cost.ci = bvh__get_f64(p + BVH__OFF_CI);
    m->collapsed = (flags & BVH_FILE_FLAG_COLLAPSED) != 0;
    m->optimized = (flags & BVH_FILE_FLAG_OPTIMIZED) != 0;
}

/* The header's fields against each other. */
static bo_status check_header(const uint8_t *p, const bvh_file_info *in, bo_error *err) {
    uint32_t header_size = bvh__get_u32(p + BVH__OFF_HEADER_SIZE);
    if (header_size != BVH_FILE_HEADER_SIZE) {
        return bo_error_set(err, BO_ERR_PARSE, "header size %u (version 1 has %u)", header_size,
                            BVH_FILE_HEADER_SIZE);
    }
    uint32_t flags = bvh__get_u32(p + BVH__OFF_FLAGS);
    if (flags & ~BVH__FILE_KNOWN_FLAGS) {
        return bo_error_set(err, BO_ERR_PARSE, "unknown flags 0x%x", flags);
    }
    if (in->n_triangles == 0) {
        return bo_error_set(err, BO_ERR_PARSE, "a tree over 0 triangles");
    }
    if (in->n_entries != in->n_triangles) {
        return bo_error_set(err, BO_ERR_PARSE, "%u leaf-index entries for %u triangles",
                            in->n_entries, in->n_triangles);
    }
    uint64_t max_nodes = 2 * (uint64_t)in->n_triangles - 1;
    if (in->n_nodes == 0 || in->n_nodes > max_nodes) {
        return bo_error_set(err, BO_ERR_PARSE,
                            "node count %u out of range 1..%llu for %u "
                            "triangles",
                            in->n_nodes, (unsigned long long)max_nodes, in->n_triangles);
    }
    if (in->root >= in->n_nodes) {
        return bo_error_set(err, BO_ERR_PARSE, "root %u out of range (%u nodes)", in->root,
                            in->n_nodes);
    }
    uint64_t want = bvh__file_size_for(in->n_nodes, in->n_entries);
    if (in->file_size != want) {
        return bo_error_set(err, BO_ERR_PARSE,
                            "file size %llu does not fit the counts (%u "
                            "nodes, %u entries: %llu bytes)",
                            (unsigned long long)in->file_size, in->n_nodes, in->n_entries,
                            (unsigned long long)want);
    }
    return bvh__file_check_meta(&in->meta, BO_ERR_PARSE, err);
}

bo_status bvh_file_read_info(const void *buf, size_t len, bvh_file_info *info, bo_error *err) {
    memset(info, 0, sizeof *info);
    if (buf == NULL || len == 0) {
        return bo_error_set(err, BO_ERR_PARSE, "truncated: empty (0 bytes)");
    }
    const uint8_t *p = buf;
    bo_status st = check_prefix(p, len, err);
    if (st == BO_OK) {
        st = check_size_and_checksum(p, len, err);
    }
    if (st != BO_OK) {
        return st;
    }
    bvh_file_info in;
    get_info(p, &in);
    st = check_header(p, &in, err);
    if (st == BO_OK) {
        *info = in;
    }
    return st;
}

static bo_status check_mesh(const bvh_file_info *in, const mesh *m, bo_error *err) {
    uint64_t hash = bvh_file_mesh_hash(m);
    if (in->n_triangles != mesh_n_triangles(m) || in->n_vertices != mesh_n_vertices(m) ||
        in->mesh_hash != hash) {
        return bo_error_set(err, BO_ERR_CONFLICT,
                            "the tree is for another mesh: it was built over %u triangles and "
                            "%u vertices (mesh hash %016llx), this mesh has %u and %u (%016llx)",
                            in->n_triangles, in->n_vertices, (unsigned long long)in->mesh_hash,
                            mesh_n_triangles(m), mesh_n_vertices(m), (unsigned long long)hash);
    }
    return BO_OK;
}

/* Node records into t->nodes and entries into t->prim_idx, each record checked alone. */
static bo_status read_nodes(const uint8_t *p, const bvh_file_info *in, bvh_tree *t, bo_error *err) {
    const uint8_t *q = p + BVH_FILE_HEADER_SIZE;
    for (uint32_t i = 0; i < in->n_nodes; ++i, q += BVH_FILE_NODE_SIZE) {
        bvh_node *n = &t->nodes[i];
        for (int k = 0; k < 3; ++k) {
            n->box.min[k] = bvh__get_f32(q + BVH__NODE_BOX + 4 * k);
            n->box.max[k] = bvh__get_f32(q + BVH__NODE_BOX + 12 + 4 * k);
        }
        n->parent = bvh__get_u32(q + BVH__NODE_PARENT);
        n->n_prims = bvh__get_u32(q + BVH__NODE_N_PRIMS);
        n->child[0] = bvh__get_u32(q + BVH__NODE_A);
        n->child[1] = bvh__get_u32(q + BVH__NODE_B);
        if (n->parent == BVH_NONE ? i != in->root : n->parent >= in->n_nodes) {
            return bo_error_set(err, BO_ERR_PARSE,
                                "node %u: parent %u out of range (%u nodes, "
                                "root %u)",
                                i, n->parent, in->n_nodes, in->root);
        }
        if (n->n_prims == 0) {
            for (int c = 0; c < 2; ++c) {
                if (n->child[c] >= in->n_nodes || n->child[c] == i) {
                    return bo_error_set(err, BO_ERR_PARSE,
                                        "node %u: child %u out of range "
                                        "(%u nodes)",
                                        i, n->child[c], in->n_nodes);
                }
            }
            continue;
        }
        if ((uint64_t)n->child[0] + n->n_prims > in->n_entries || n->child[1] != 0) {
            return bo_error_set(err, BO_ERR_PARSE,
                                "leaf %u: entries %u+%u out of range (%u "
                                "entries) or second link %u not 0",
                                i, n->child[0], n->n_prims, in->n_entries, n->child[1]);
        }
        if (n->n_prims > in->meta.max_leaf_size) {
            return bo_error_set(err, BO_ERR_PARSE,
                                "leaf %u holds %u triangles; the leaf policy "
                                "allows %u",
                                i, n->n_prims, in->meta.max_leaf_size);
        }
    }
    if (t->nodes[in->root].parent != BVH_NONE) {
        return bo_error_set(err, BO_ERR_PARSE, "root %u has parent %u", in->root,
                            t->nodes[in->root].parent);
    }
    for (uint32_t i = 0; i < in->n_entries; ++i, q += 4) {
        t->prim_idx[i] = bvh__get_u32(q);
        if (t->prim_idx[i] >= in->n_triangles) {
            return bo_error_set(err, BO_ERR_PARSE,
                                "leaf-index entry %u names triangle %u (%u "
                                "triangles)",
                                i, t->prim_idx[i], in->n_triangles);
        }
    }
    return BO_OK;
}

/* The tree as a whole, on records each in range by now: bvh_validate_mesh's one walk
 * checks the shape (every node reached once from the root with matching parent links,
 * each triangle in exactly one leaf; it stops at the first node reached twice, so cycles
 * end) and the boxes against m's triangles. Then the depth (only once the shape is a
 * tree), then the stored cost. */
static bo_status check_tree(const bvh_tree *t, const mesh *m, const bvh_file_info *in,
                            bo_error *err) {
    bo_error local;
    bo_error_clear(&local);
    if (bvh_validate_mesh(t, m, &local) != BO_OK) {
        return bo_error_set(err, BO_ERR_PARSE, "the stored tree does not fit the mesh: %s",
                            local.message);
    }
    bo_status st = bvh__file_check_depth(t, BO_ERR_PARSE, err);
    if (st != BO_OK) {
        return st;
    }
    double cost = bvh_cost_sah(t, &in->meta.cost);
    double tol = 1e-9 * fmax(fabs(cost), fabs(in->sah_cost));
    if (!(fabs(cost - in->sah_cost) <= tol)) {
        return bo_error_set(err, BO_ERR_PARSE,
                            "stored SAH cost %.17g, the tree's is %.17g "
                            "(C_T = %g, C_I = %g)",
                            in->sah_cost, cost, in->meta.cost.ct, in->meta.cost.ci);
    }
    return BO_OK;
}

bo_status bvh_file_decode(const void *buf, size_t len, const mesh *m, bvh_tree **out,
                          bvh_file_info *info, bo_error *err) {
    *out = NULL;
    bvh_file_info in;
    bo_status st = bvh_file_read_info(buf, len, &in, err);
    if (st != BO_OK) {
        return st;
    }
    if (info != NULL) {
        *info = in;
    }
    st = check_mesh(&in, m, err);
    if (st != BO_OK) {
        return st;
    }
    bvh_tree *t = NULL;
    st = bvh__alloc_unfilled(in.n_triangles, in.n_nodes, &t, err);
    if (st != BO_OK) {
        return st;
    }
    mesh_triangle_boxes(m, t->prim_boxes);
    t->n_nodes = in.n_nodes;
    t->root = in.root;
    st = read_nodes(buf, &in, t, err);
    if (st == BO_OK) {
        st = check_tree(t, m, &in, err);
    }
    if (st != BO_OK) {
        bvh_destroy(t);
        return st;
    }
    *out = t;
    return BO_OK;
}
