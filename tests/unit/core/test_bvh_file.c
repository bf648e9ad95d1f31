/* The tree as a file (core/bvh_file.h): trees of every builder, collapsed or not, and an
 * optimized one round-trip node for node with the same SAH cost; truncation at every
 * length, every flipped byte, a wrong version or byte order, another mesh and crafted
 * files with a valid checksum each fail with their own message and never crash. */
#include "caterpillar.h"
#include "check.h"
#include "core/build.h"
#include "core/bvh_file.h"
#include "core/collapse.h"
#include "core/optimize.h"
#include "soup.h"
#include "test_tree.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static void put_u32(uint8_t *p, uint32_t v) {
    for (int k = 0; k < 4; ++k) {
        p[k] = (uint8_t)(v >> (8 * k));
    }
}

static uint32_t get_u32(const uint8_t *p) {
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

/* Recomputes the trailing checksum after an edit, so that the checks behind it run. */
static void reseal(uint8_t *p, size_t len) {
    put_u32(p + len - 4, bvh_file_crc32(p, len - 4));
}

/* Node for node: ids, kinds, bounds bit for bit, links, leaf entries, primitive boxes. */
static void check_same_tree(const bvh_tree *a, const bvh_tree *b) {
    CHECK_EQ(bvh_n_nodes(a), bvh_n_nodes(b));
    CHECK_EQ(bvh_n_prims(a), bvh_n_prims(b));
    CHECK_EQ(bvh_root(a), bvh_root(b));
    if (bvh_n_nodes(a) != bvh_n_nodes(b) || bvh_n_prims(a) != bvh_n_prims(b)) {
        return;
    }
    uint32_t bad = 0;
    for (uint32_t i = 0; i < bvh_n_nodes(a); ++i) {
        aabb ba = bvh_node_box(a, i), bb = bvh_node_box(b, i);
        bool same = bvh_node_is_leaf(a, i) == bvh_node_is_leaf(b, i) &&
                    memcmp(&ba, &bb, sizeof ba) == 0 &&
                    bvh_node_parent(a, i) == bvh_node_parent(b, i) &&
                    bvh_node_child(a, i, 0) == bvh_node_child(b, i, 0) &&
                    bvh_node_child(a, i, 1) == bvh_node_child(b, i, 1);
        const uint32_t *pa = NULL, *pb = NULL;
        uint32_t na = 0, nb = 0;
        bvh_node_prims(a, i, &pa, &na);
        bvh_node_prims(b, i, &pb, &nb);
        same = same && na == nb && (na == 0 || memcmp(pa, pb, sizeof(uint32_t) * na) == 0);
        bad += !same;
    }
    CHECK_EQ(bad, 0);
    CHECK_EQ(memcmp(bvh_prim_boxes(a), bvh_prim_boxes(b), sizeof(aabb) * bvh_n_prims(a)), 0);
}

/* Encodes, decodes, compares; returns the decoded tree's status. */
static void round_trip(const bvh_tree *t, const mesh *m, const bvh_file_meta *meta) {
    bo_error err;
    bo_error_clear(&err);
    void *buf = NULL;
    size_t len = 0;
    CHECK_OK(bvh_file_encode(t, m, meta, &buf, &len, &err), &err);
    CHECK_EQ(len, BVH_FILE_HEADER_SIZE + BVH_FILE_NODE_SIZE * (size_t)bvh_n_nodes(t) +
                      4 * (size_t)bvh_n_prims(t) + 4);
    bvh_tree *back = NULL;
    bvh_file_info info;
    CHECK_OK(bvh_file_decode(buf, len, m, &back, &info, &err), &err);
    CHECK(back != NULL);
    if (back != NULL) {
        check_same_tree(t, back);
        CHECK_DBL_EQ(bvh_cost_sah(back, &meta->cost), bvh_cost_sah(t, &meta->cost));
        CHECK_DBL_EQ(info.sah_cost, bvh_cost_sah(t, &meta->cost));
        CHECK_OK(bvh_validate_mesh(back, m, &err), &err);
        /* The same tree encodes to the same bytes. */
        void *again = NULL;
        size_t len2 = 0;
        CHECK_OK(bvh_file_encode(back, m, meta, &again, &len2, &err), &err);
        CHECK(len2 == len && again != NULL && memcmp(buf, again, len) == 0);
        free(again);
    }
    CHECK_EQ(info.meta.builder, meta->builder);
    CHECK_EQ(info.meta.n_bins, meta->n_bins);
    CHECK_EQ(info.meta.collapsed, meta->collapsed);
    CHECK_EQ(info.meta.max_leaf_size, meta->max_leaf_size);
    CHECK_EQ(info.meta.optimized, meta->optimized);
    CHECK_DBL_EQ(info.meta.cost.ct, meta->cost.ct);
    CHECK_DBL_EQ(info.meta.cost.ci, meta->cost.ci);
    CHECK_EQ(info.n_triangles, mesh_n_triangles(m));
    CHECK_EQ(info.n_vertices, mesh_n_vertices(m));
    CHECK_EQ(info.mesh_hash, bvh_file_mesh_hash(m));
    bvh_destroy(back);
    free(buf);
}

static bvh_file_meta meta_for(bvh_builder b, bool collapsed, uint32_t max_leaf) {
    bvh_file_meta meta;
    bvh_file_meta_defaults(&meta);
    meta.builder = b;
    meta.n_bins = b == BVH_BUILDER_BINNED ? 32 : 0;
    meta.collapsed = collapsed;
    meta.max_leaf_size = collapsed ? max_leaf : 1;
    return meta;
}

static void test_round_trip_builders(void) {
    mesh *m = soup_random(700, 11, 20.0, 1.5);
    const bvh_builder builders[] = {BVH_BUILDER_MEDIAN, BVH_BUILDER_SWEEP, BVH_BUILDER_BINNED};
    for (int b = 0; b < 3; ++b) {
        for (int c = 0; c < 2; ++c) {
            bvh_tree *t = test_build_tree(m, builders[b]);
            bvh_file_meta meta = meta_for(builders[b], c == 1, 8);
            meta.cost.ct = 1.5; /* non-default constants travel with the file */
            meta.cost.ci = 1.0;
            if (c == 1) {
                bvh_collapse_config cc;
                bvh_collapse_config_defaults(&cc);
                cc.cost = meta.cost;
                bo_error err;
                bo_error_clear(&err);
                CHECK_OK(bvh_collapse(t, &cc, &err), &err);
                bvh_stats st;
                bvh_stats_compute(t, &st);
                CHECK_GT(st.max_leaf_size, 1); /* multi-triangle leaves are what is tested */
            }
            round_trip(t, m, &meta);
            bvh_destroy(t);
        }
    }
    mesh_destroy(m);
}

/* After reinsertion a subtree's triangles are no longer one slot range: the leaf entries
 * must travel as they are. */
static void test_round_trip_optimized(void) {
    mesh *m = soup_random(600, 5, 10.0, 2.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_SWEEP);
    bvh_optimize_config cfg;
    bvh_optimize_config_defaults(&cfg);
    cfg.max_batches = 30;
    cfg.converge_batches = 0;
    bvh_optimize_result res;
    bo_error err;
    bo_error_clear(&err);
    double before = bvh_cost_sah(t, NULL);
    CHECK_OK(bvh_optimize(t, &cfg, &res, NULL, &err), &err);
    CHECK_DBL_LT(bvh_cost_sah(t, NULL), before);
    bvh_file_meta meta = meta_for(BVH_BUILDER_SWEEP, false, 1);
    meta.optimized = true;
    round_trip(t, m, &meta);
    CHECK_OK(bvh_collapse(t, NULL, &err), &err);
    meta.collapsed = true;
    meta.max_leaf_size = 8;
    round_trip(t, m, &meta);
    bvh_destroy(t);
    mesh_destroy(m);
}

/* One triangle (the root is a leaf), a flat grid, identical triangles, a zero-area root. */
static void test_round_trip_degenerate(void) {
    float tri[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    uint32_t idx[3] = {0, 1, 2};
    mesh *one = NULL;
    CHECK_OK(mesh_create(tri, 3, idx, 1, &one, NULL), NULL);
    float line[9] = {0, 0, 0, 1, 0, 0, 2, 0, 0}; /* every box on the x axis */
    mesh *flat_line = NULL;
    CHECK_OK(mesh_create(line, 3, idx, 1, &flat_line, NULL), NULL);
    mesh *meshes[] = {one, flat_line, soup_grid(12, 1.0, 0.0), soup_identical(40),
                      soup_one_centroid(50, 3)};
    for (size_t i = 0; i < sizeof meshes / sizeof meshes[0]; ++i) {
        for (int b = 0; b < 3; ++b) {
            bvh_tree *t = test_build_tree(meshes[i], (bvh_builder)b);
            bvh_file_meta meta = meta_for((bvh_builder)b, false, 1);
            round_trip(t, meshes[i], &meta);
            bvh_destroy(t);
        }
        mesh_destroy(meshes[i]);
    }
}

/* A small tree's file, for the corruption cases. */
static uint8_t *small_file(mesh **m_out, size_t *len) {
    mesh *m = soup_random(40, 9, 5.0, 1.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_SWEEP);
    bvh_file_meta meta = meta_for(BVH_BUILDER_SWEEP, false, 1);
    void *buf = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_file_encode(t, m, &meta, &buf, len, &err), &err);
    bvh_destroy(t);
    *m_out = m;
    return buf;
}

/* Decoding must fail with status want and a message containing needle. */
static void expect_decode_error(const uint8_t *buf, size_t len, const mesh *m, bo_status want,
                                const char *needle, const char *what) {
    bvh_tree *t = (bvh_tree *)&t; /* must come back NULL */
    bo_error err;
    bo_error_clear(&err);
    bo_status st = bvh_file_decode(buf, len, m, &t, NULL, &err);
    int before = bo_test_failures;
    CHECK_EQ(st, want);
    CHECK(t == NULL);
    CHECK_CONTAINS(err.message, needle);
    if (bo_test_failures != before) {
        fprintf(stderr, "  (case: %s; message: %s)\n", what, err.message);
    }
    if (st == BO_OK) {
        bvh_destroy(t);
    }
}

static void test_truncated(void) {
    mesh *m = NULL;
    size_t len = 0;
    uint8_t *buf = small_file(&m, &len);
    for (size_t n = 0; n < len; ++n) {
        /* A copy of exactly n bytes, so that a read past the end is a sanitizer error. */
        uint8_t *cut = malloc(n ? n : 1);
        memcpy(cut, buf, n);
        char what[64];
        snprintf(what, sizeof what, "cut to %zu of %zu bytes", n, len);
        expect_decode_error(n ? cut : NULL, n, m, BO_ERR_PARSE, "truncated", what);
        free(cut);
    }
    /* One byte more than the header says. */
    uint8_t *longer = malloc(len + 1);
    memcpy(longer, buf, len);
    longer[len] = 0;
    expect_decode_error(longer, len + 1, m, BO_ERR_PARSE, "after the end", "one byte more");
    free(longer);
    free(buf);
    mesh_destroy(m);
}

/* What a flipped byte at offset i breaks first. */
static const char *flip_needle(size_t i) {
    if (i < 8) {
        return "bad magic";
    }
    if (i < 12) {
        return "byte-order mark";
    }
    if (i < 16) {
        return "unsupported version";
    }
    if (i < 24) {
        return "bytes"; /* the size: "truncated: N of M bytes" or "N bytes where ..." */
    }
    return "checksum mismatch";
}

static void test_flipped_bytes(void) {
    mesh *m = NULL;
    size_t len = 0;
    uint8_t *buf = small_file(&m, &len);
    for (size_t i = 0; i < len; ++i) {
        for (int bit = 0; bit < 8; bit += 7) { /* the lowest and the highest bit */
            buf[i] ^= (uint8_t)(1u << bit);
            char what[64];
            snprintf(what, sizeof what, "byte %zu bit %d flipped", i, bit);
            expect_decode_error(buf, len, m, BO_ERR_PARSE, flip_needle(i), what);
            buf[i] ^= (uint8_t)(1u << bit);
        }
    }
    bvh_tree *t = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_file_decode(buf, len, m, &t, NULL, &err), &err); /* restored: reads again */
    bvh_destroy(t);
    free(buf);
    mesh_destroy(m);
}

static void test_version_and_byte_order(void) {
    mesh *m = NULL;
    size_t len = 0;
    uint8_t *buf = small_file(&m, &len);
    put_u32(buf + 12, 2);
    reseal(buf, len);
    expect_decode_error(buf, len, m, BO_ERR_PARSE,
                        "unsupported version 2 (this build reads "
                        "version 1)",
                        "version 2");
    put_u32(buf + 12, 1);
    /* A big-endian writer's mark. */
    buf[8] = 0x0A, buf[9] = 0x0B, buf[10] = 0x0C, buf[11] = 0x0D;
    reseal(buf, len);
    expect_decode_error(buf, len, m, BO_ERR_PARSE, "big-endian", "byte-swapped mark");
    free(buf);
    mesh_destroy(m);
}

static void test_mesh_mismatch(void) {
    mesh *m = NULL;
    size_t len = 0;
    uint8_t *buf = small_file(&m, &len);
    mesh *same_count = soup_random(40, 10, 5.0, 1.0);
    mesh *other_count = soup_random(41, 9, 5.0, 1.0);
    expect_decode_error(buf, len, same_count, BO_ERR_CONFLICT, "the tree is for another mesh",
                        "same counts, other vertices");
    expect_decode_error(buf, len, other_count, BO_ERR_CONFLICT, "built over 40 triangles",
                        "other triangle count");
    /* bvh_file_read_info needs no mesh and accepts the file. */
    bvh_file_info info;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_file_read_info(buf, len, &info, &err), &err);
    CHECK_EQ(info.n_triangles, 40);
    CHECK_EQ(info.n_nodes, 79);
    mesh_destroy(other_count);
    mesh_destroy(same_count);
    free(buf);
    mesh_destroy(m);
}

/* Offsets into small_file's bytes. */
#define NODE(i)  (BVH_FILE_HEADER_SIZE + BVH_FILE_NODE_SIZE * (size_t)(i))
#define ENTRY(i) (NODE(79) + 4 * (size_t)(i))

typedef struct crafted {
    const char *what;
    size_t offset;
    uint32_t value;
    bo_status want;
    const char *needle;
} crafted;

/* Edits with a valid checksum: the checks behind the checksum. */
static void test_crafted(void) {
    mesh *m = NULL;
    size_t len = 0;
    uint8_t *orig = small_file(&m, &len);
    uint8_t *buf = malloc(len);
    uint32_t root = get_u32(orig + 56);
    uint32_t c0 = get_u32(orig + NODE(root) + 32), c1 = get_u32(orig + NODE(root) + 36);
    uint32_t leaf = 0;
    while (get_u32(orig + NODE(leaf) + 28) == 0) {
        ++leaf;
    }
    uint32_t leaf_parent = get_u32(orig + NODE(leaf) + 24);
    const crafted cases[] = {
        {"unknown flag", 28, 4, BO_ERR_PARSE, "unknown flags 0x4"},
        {"zero triangles", 32, 0, BO_ERR_PARSE, "a tree over 0 triangles"},
        {"too many nodes", 48, 80, BO_ERR_PARSE, "node count 80 out of range 1..79"},
        {"root out of range", 56, 79, BO_ERR_PARSE, "root 79 out of range"},
        {"unknown builder", 60, 7, BO_ERR_PARSE, "builder 7"},
        {"bins without binned", 64, 16, BO_ERR_PARSE, "16 bins"},
        {"leaf cap without collapse", 68, 8, BO_ERR_PARSE, "leaf cap 8 without collapse"},
        {"child out of range", NODE(root) + 32, 1000, BO_ERR_PARSE, "child 1000 out of range"},
        {"child is itself", NODE(root) + 32, root, BO_ERR_PARSE, "out of range"},
        /* bvh_validate's walk meets the root's box (c0's alone) before c0's second visit. */
        {"same child twice", NODE(root) + 36, c0, BO_ERR_PARSE, "is not the union"},
        {"parent link mismatch", NODE(c1) + 24, c0, BO_ERR_PARSE, "but is a child of"},
        {"second root", NODE(c0) + 24, UINT32_MAX, BO_ERR_PARSE, "parent 4294967295"},
        {"root with a parent", NODE(root) + 24, c0, BO_ERR_PARSE, "root"},
        {"leaf entries out of range", NODE(leaf) + 32, 40, BO_ERR_PARSE, "entries 40+1"},
        {"leaf second link", NODE(leaf) + 36, 3, BO_ERR_PARSE, "second link 3"},
        {"two triangles in a one-per-leaf tree", NODE(leaf) + 28, 2, BO_ERR_PARSE,
         "leaf policy allows 1"},
        {"entry names no triangle", ENTRY(0), 40, BO_ERR_PARSE, "names triangle 40"},
        {"triangle twice", ENTRY(0), get_u32(orig + ENTRY(1)), BO_ERR_PARSE, "in two leaves"},
        {"box moved", NODE(leaf) + 0, 0x3f800001u, BO_ERR_PARSE, "stored tree does not fit"},
        {"parent box moved", NODE(leaf_parent) + 12, 0x7f000000u, BO_ERR_PARSE,
         "stored tree does not fit"},
        {"cost doubled", 92, get_u32(orig + 92) + 0x00100000u, BO_ERR_PARSE, "stored SAH cost"},
        {"C_T zero", 76, 0, BO_ERR_PARSE, "C_T = 0"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        memcpy(buf, orig, len);
        put_u32(buf + cases[i].offset, cases[i].value);
        if (cases[i].offset == 76) {
            put_u32(buf + 72, 0); /* both halves of C_T: 0.0 */
        }
        reseal(buf, len);
        expect_decode_error(buf, len, m, cases[i].want, cases[i].needle, cases[i].what);
    }
    free(buf);
    free(orig);
    mesh_destroy(m);
}

/* Random edits past the header with a valid checksum: each decode fails with a parse
 * error, or succeeds with a tree that validates (an edit that changed nothing that
 * matters, such as a box bit the union recomputes the same). */
static void test_random_edits_resealed(void) {
    mesh *m = NULL;
    size_t len = 0;
    uint8_t *orig = small_file(&m, &len);
    uint8_t *buf = malloc(len);
    uint64_t rng = 77;
    uint32_t n_failed = 0;
    for (int k = 0; k < 3000; ++k) {
        memcpy(buf, orig, len);
        int n_edits = 1 + (int)(bo_test_rand_u64(&rng) % 3);
        for (int e = 0; e < n_edits; ++e) {
            size_t at = BVH_FILE_HEADER_SIZE +
                        (size_t)(bo_test_rand_u64(&rng) % (len - 4 - BVH_FILE_HEADER_SIZE));
            uint64_t r = bo_test_rand_u64(&rng);
            if (r % 4 == 0) {
                put_u32(buf + (at & ~(size_t)3), (uint32_t)(r >> 32) % 90); /* a small id */
            } else {
                buf[at] ^= (uint8_t)(1u << (r >> 8) % 8);
            }
        }
        reseal(buf, len);
        bvh_tree *t = NULL;
        bo_error err;
        bo_error_clear(&err);
        bo_status st = bvh_file_decode(buf, len, m, &t, NULL, &err);
        if (st == BO_OK) {
            CHECK(t != NULL);
            CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
            bvh_destroy(t);
        } else {
            CHECK_EQ(st, BO_ERR_PARSE);
            CHECK(t == NULL);
            ++n_failed;
        }
    }
    CHECK_GT(n_failed, 2000); /* nearly every edit is caught */
    free(buf);
    free(orig);
    mesh_destroy(m);
}

static void test_encode_refuses(void) {
    mesh *m = soup_random(60, 2, 5.0, 1.0);
    mesh *other = soup_random(61, 2, 5.0, 1.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_BINNED);
    void *buf = (void *)&buf;
    size_t len = 1;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(bvh_file_encode(t, other, NULL, &buf, &len, &err), BO_ERR_INVALID_ARG);
    CHECK(buf == NULL && len == 0);
    CHECK_CONTAINS(err.message, "60 primitives, the mesh 61 triangles");
    CHECK_OK(bvh_collapse(t, NULL, NULL), NULL);
    bvh_file_meta meta = meta_for(BVH_BUILDER_BINNED, false, 1);
    bo_error_clear(&err);
    CHECK_EQ(bvh_file_encode(t, m, &meta, &buf, &len, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "more than the leaf policy's 1");
    meta.n_bins = 0;
    meta.collapsed = true;
    meta.max_leaf_size = 8;
    bo_error_clear(&err);
    CHECK_EQ(bvh_file_encode(t, m, &meta, &buf, &len, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "0 bins for builder 2");
    bvh_destroy(t);
    mesh_destroy(other);
    mesh_destroy(m);
}

/* The file bytes of t over m (default meta), written field by field without
 * bvh_file_encode and its checks: a hand-made file. */
static uint8_t *raw_file(const bvh_tree *t, const mesh *m, size_t *len) {
    *len =
        BVH_FILE_HEADER_SIZE + BVH_FILE_NODE_SIZE * (size_t)t->n_nodes + 4 * (size_t)t->n_prims + 4;
    uint8_t *p = calloc(*len, 1);
    static const uint8_t magic[8] = {0x89, 0x42, 0x56, 0x48, 0x0D, 0x0A, 0x1A, 0x0A};
    memcpy(p, magic, 8);
    put_u32(p + 8, 0x0A0B0C0Du);
    put_u32(p + 12, BVH_FILE_VERSION);
    put_u32(p + 16, (uint32_t)*len); /* u64: the high half stays 0 */
    put_u32(p + 24, BVH_FILE_HEADER_SIZE);
    put_u32(p + 32, mesh_n_triangles(m));
    put_u32(p + 36, mesh_n_vertices(m));
    uint64_t hash = bvh_file_mesh_hash(m);
    put_u32(p + 40, (uint32_t)hash);
    put_u32(p + 44, (uint32_t)(hash >> 32));
    put_u32(p + 48, t->n_nodes);
    put_u32(p + 52, t->n_prims);
    put_u32(p + 56, t->root);
    put_u32(p + 60, BVH_FILE_BUILDER_UNKNOWN);
    put_u32(p + 68, 1);
    bvh_cost_params cost;
    bvh_cost_params_defaults(&cost);
    double d[3] = {cost.ct, cost.ci, bvh_cost_sah(t, &cost)};
    memcpy(p + 72, d, sizeof d); /* little-endian host (x86-64, as the CI) */
    for (uint32_t i = 0; i < t->n_nodes; ++i) {
        uint8_t *q = p + NODE(i);
        const bvh_node *n = &t->nodes[i];
        memcpy(q, n->box.min, 12);
        memcpy(q + 12, n->box.max, 12);
        put_u32(q + 24, n->parent);
        put_u32(q + 28, n->n_prims);
        put_u32(q + 32, n->child[0]);
        put_u32(q + 36, n->n_prims ? 0 : n->child[1]);
    }
    for (uint32_t i = 0; i < t->n_prims; ++i) {
        put_u32(p + BVH_FILE_HEADER_SIZE + BVH_FILE_NODE_SIZE * (size_t)t->n_nodes + 4 * i,
                t->prim_idx[i]);
    }
    reseal(p, *len);
    return p;
}

/* A caterpillar (the deepest shape a tree over n triangles has: n - 1 levels) exactly
 * BVH_FILE_MAX_DEPTH deep round-trips, and its hand-made bytes are the encoder's; one
 * level deeper, the encoder refuses it and the decoder refuses its hand-made file. */
static void test_depth_cap(void) {
    bvh_file_meta meta;
    bvh_file_meta_defaults(&meta);
    for (uint32_t extra = 0; extra < 2; ++extra) {
        mesh *m = soup_random(BVH_FILE_MAX_DEPTH + 1 + extra, 5, 50.0, 1.0);
        bvh_tree *t = caterpillar(m);
        bvh_stats stats;
        bvh_stats_compute(t, &stats);
        CHECK_EQ(stats.depth, BVH_FILE_MAX_DEPTH + extra);
        size_t raw_len = 0;
        uint8_t *raw = raw_file(t, m, &raw_len);
        void *buf = (void *)&buf;
        size_t len = 1;
        bo_error err;
        bo_error_clear(&err);
        bo_status st = bvh_file_encode(t, m, &meta, &buf, &len, &err);
        if (extra == 0) {
            CHECK_OK(st, &err);
            CHECK(len == raw_len && buf != NULL && memcmp(buf, raw, len) == 0);
            free(buf);
            round_trip(t, m, &meta);
        } else {
            CHECK_EQ(st, BO_ERR_LIMIT);
            CHECK(buf == NULL && len == 0);
            CHECK_CONTAINS(err.message, "tree too deep: node ");
            CHECK_CONTAINS(err.message, "16385 levels below the root");
            expect_decode_error(raw, raw_len, m, BO_ERR_PARSE,
                                "16385 levels below the root, a tree file holds at most "
                                "16384 (BVH_FILE_MAX_DEPTH)",
                                "caterpillar one level too deep");
        }
        free(raw);
        bvh_destroy(t);
        mesh_destroy(m);
    }
}

static void test_checksum_and_hash(void) {
    CHECK_EQ(bvh_file_crc32("123456789", 9), 0xCBF43926u); /* the CRC-32 check value */
    CHECK_EQ(bvh_file_crc32("", 0), 0u);
    mesh *a = soup_random(30, 1, 5.0, 1.0), *b = soup_random(30, 1, 5.0, 1.0);
    mesh *c = soup_random(30, 2, 5.0, 1.0);
    CHECK_EQ(bvh_file_mesh_hash(a), bvh_file_mesh_hash(b));
    CHECK_NE(bvh_file_mesh_hash(a), bvh_file_mesh_hash(c));
    mesh_destroy(c);
    mesh_destroy(b);
    mesh_destroy(a);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_round_trip_builders),
                                         BO_TEST(test_round_trip_optimized),
                                         BO_TEST(test_round_trip_degenerate),
                                         BO_TEST(test_truncated),
                                         BO_TEST(test_flipped_bytes),
                                         BO_TEST(test_version_and_byte_order),
                                         BO_TEST(test_mesh_mismatch),
                                         BO_TEST(test_crafted),
                                         BO_TEST(test_random_edits_resealed),
                                         BO_TEST(test_encode_refuses),
                                         BO_TEST(test_depth_cap),
                                         BO_TEST(test_checksum_and_hash)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
