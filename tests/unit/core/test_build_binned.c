/* The binned SAH builder's trees, bit for bit: a hash of every node (box bits, links,
 * leaf slots) and of the primitive boxes is pinned per input and bin count, so a faster
 * builder cannot change a tree (the golden results and the optimizer's benchmarks depend
 * on them). The pinned values are those of the builder before it worked in place on the
 * tree's arrays (commit 20be4fa); a deliberate change of the trees updates them in its
 * own commit. Also: bvh_build over boxes and bvh_build_mesh give the same tree, with the
 * primitive boxes back in id order. */
#include "check.h"
#include "core/build.h"
#include "soup.h"

/* FNV-1a over bytes. */
static uint64_t mix(uint64_t h, const void *p, size_t n) {
    const unsigned char *c = p;
    for (size_t i = 0; i < n; ++i) {
        h ^= c[i];
        h *= 1099511628211ULL;
    }
    return h;
}

static uint64_t tree_hash(const bvh_tree *t) {
    uint64_t h = 1469598103934665603ULL;
    uint32_t n = bvh_n_nodes(t), root = bvh_root(t);
    h = mix(h, &n, sizeof n);
    h = mix(h, &root, sizeof root);
    for (uint32_t i = 0; i < n; ++i) {
        aabb b = bvh_node_box(t, i);
        uint32_t parent = bvh_node_parent(t, i);
        h = mix(h, &b, sizeof b);
        h = mix(h, &parent, sizeof parent);
        if (bvh_node_is_leaf(t, i)) {
            const uint32_t *prims;
            uint32_t np;
            bvh_node_prims(t, i, &prims, &np);
            h = mix(h, &np, sizeof np);
            h = mix(h, prims, sizeof *prims * np);
        } else {
            uint32_t c[2] = {bvh_node_child(t, i, 0), bvh_node_child(t, i, 1)};
            h = mix(h, c, sizeof c);
        }
    }
    return mix(h, bvh_prim_boxes(t), sizeof(aabb) * bvh_n_prims(t));
}

/* Triangles spread over +-3e38 on every axis: centroid extents beyond FLT_MAX, so the
 * builder bins in double. */
static mesh *soup_wide(uint32_t n, uint64_t seed) {
    mesh *base = soup_random(n, seed, 1.0, 0.05);
    const float *bp = mesh_positions(base);
    uint32_t nv = mesh_n_vertices(base);
    float *pos = malloc(sizeof(float) * 3 * nv);
    for (uint32_t i = 0; i < 3 * nv; ++i) {
        pos[i] = (float)(((double)bp[i] - 0.5) * 6e38);
    }
    mesh *m = NULL;
    mesh_create(pos, nv, mesh_indices(base), mesh_n_triangles(base), &m, NULL);
    free(pos);
    mesh_destroy(base);
    return m;
}

/* Nested triangles growing by 5% each, centroids drifting along x: the SAH peels off
 * one at a time until the depth cap forces object-median splits. */
static mesh *soup_nested(uint32_t n) {
    float *pos = malloc(sizeof(float) * 9 * n);
    uint32_t *idx = malloc(sizeof(uint32_t) * 3 * n);
    double r = 1.0;
    for (uint32_t t = 0; t < n; ++t, r *= 1.05) {
        float *p = pos + 9 * t;
        float x = (float)(1e-3 * t), fr = (float)r;
        p[0] = x - fr, p[1] = -fr, p[2] = 0;
        p[3] = x + fr, p[4] = -fr, p[5] = fr;
        p[6] = x, p[7] = fr, p[8] = -fr;
        idx[3 * t] = 3 * t, idx[3 * t + 1] = 3 * t + 1, idx[3 * t + 2] = 3 * t + 2;
    }
    mesh *m = NULL;
    mesh_create(pos, 3 * n, idx, n, &m, NULL);
    free(pos);
    free(idx);
    return m;
}

typedef struct pinned_case {
    const char *name;
    uint64_t hash[4]; /* for bins 2, 3, 32, 256 */
} pinned_case;

static const uint32_t bin_counts[4] = {2, 3, 32, 256};

static mesh *case_mesh(size_t i) {
    switch (i) {
        case 0:
            return soup_random(3000, 1, 100.0, 2.0);
        case 1:
            return soup_random(500, 2, 10.0, 8.0); /* heavy overlap */
        case 2:
            return soup_grid(40, 1.0, 0.0);
        case 3:
            return soup_identical(300);
        case 4:
            return soup_one_centroid(300, 3);
        case 5:
            return soup_scaled(1000, 4, 1e-30);
        case 6:
            return soup_scaled(1000, 5, 1e30);
        case 7:
            return soup_scaled(500, 6, 1e-40); /* subnormal: float bin scales overflow */
        case 8:
            return soup_stadium(2000, 7);
        case 9:
            return soup_wide(400, 8);
        default:
            return soup_nested(400);
    }
}

static const pinned_case pinned[] = {
    {"random",
     {0x9dab73ae8b784eabULL, 0x909bddef557dbb67ULL, 0xc993a65d62c8dabcULL, 0x695e554276cbbef3ULL}},
    {"overlap",
     {0xb1e15e0f7f59eb20ULL, 0x339c971efef734a8ULL, 0x042c89b60761a645ULL, 0xb34bf0edb834430aULL}},
    {"grid",
     {0xa102b99bb070e769ULL, 0x78f1235c2f673a22ULL, 0xa102b99bb070e769ULL, 0xa102b99bb070e769ULL}},
    {"identical",
     {0xd4955585c0a6e5efULL, 0xd4955585c0a6e5efULL, 0xd4955585c0a6e5efULL, 0xd4955585c0a6e5efULL}},
    {"one_centroid",
     {0x3b54b402eb14b3d7ULL, 0x3b54b402eb14b3d7ULL, 0x3b54b402eb14b3d7ULL, 0x3b54b402eb14b3d7ULL}},
    {"tiny",
     {0x9faaa9e541a444b8ULL, 0xcb2d7bdd46a34adaULL, 0x1b1e32ce6f083864ULL, 0x8c01e7e972330268ULL}},
    {"huge",
     {0xfa1a2a5fccdb00a2ULL, 0x75a84283895c47a5ULL, 0xb4224765f6603883ULL, 0xcdb54716326096f3ULL}},
    {"subnormal",
     {0xc9668ae37107aa67ULL, 0xc9668ae37107aa67ULL, 0xc9668ae37107aa67ULL, 0xc9668ae37107aa67ULL}},
    {"stadium",
     {0x274a4d747225ad7bULL, 0xab1835a9612f64d6ULL, 0x3efe6249a5b92809ULL, 0xa4e1cbd63b48ab79ULL}},
    {"wide",
     {0xcfdd1c5617b4cdf0ULL, 0x4b822bc47f86a498ULL, 0xc06442ce25cf25d8ULL, 0xb8239643d146c7c3ULL}},
    {"nested",
     {0xc1eceeb3c83c9afbULL, 0x8178fb52dbef7201ULL, 0x692388ade5d69148ULL, 0x4f88d1bbaeac149dULL}},
};

static void test_pinned_trees(void) {
    for (size_t i = 0; i < sizeof pinned / sizeof pinned[0]; ++i) {
        mesh *m = case_mesh(i);
        CHECK(m != NULL);
        if (!m) {
            continue;
        }
        for (size_t b = 0; b < 4; ++b) {
            bvh_build_config cfg;
            bvh_build_config_defaults(&cfg);
            cfg.builder = BVH_BUILDER_BINNED;
            cfg.n_bins = bin_counts[b];
            bvh_tree *t = NULL;
            bo_error err;
            bo_error_clear(&err);
            CHECK_OK(bvh_build_mesh(m, &cfg, &t, &err), &err);
            if (!t) {
                continue;
            }
            bo_error_clear(&err);
            CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
            uint64_t h = tree_hash(t);
            if (h != pinned[i].hash[b]) {
                fprintf(stderr,
                        "%s, %u bins: tree hash 0x%016" PRIx64 ", pinned 0x%016" PRIx64 "\n",
                        pinned[i].name, bin_counts[b], h, pinned[i].hash[b]);
                CHECK(h == pinned[i].hash[b]);
            }
            bvh_destroy(t);
        }
        mesh_destroy(m);
    }
}

/* The array entry point and the mesh one fill the tree's boxes differently (a copy
 * against the triangles); both must give the same tree, boxes by id. */
static void test_boxes_and_mesh_agree(void) {
    mesh *m = soup_stadium(1500, 11);
    uint32_t n = mesh_n_triangles(m);
    aabb *boxes = malloc(sizeof(aabb) * n);
    mesh_triangle_boxes(m, boxes);
    bvh_build_config cfg;
    bvh_build_config_defaults(&cfg);
    cfg.builder = BVH_BUILDER_BINNED;
    bvh_tree *a = NULL, *b = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_build(boxes, n, &cfg, &a, &err), &err);
    CHECK_OK(bvh_build_mesh(m, &cfg, &b, &err), &err);
    if (a && b) {
        CHECK(tree_hash(a) == tree_hash(b));
        CHECK(memcmp(bvh_prim_boxes(a), boxes, sizeof(aabb) * n) == 0);
        CHECK(memcmp(bvh_prim_boxes(b), boxes, sizeof(aabb) * n) == 0);
        CHECK_OK(bvh_validate(a, &err), &err);
    }
    bvh_destroy(a);
    bvh_destroy(b);
    free(boxes);
    mesh_destroy(m);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_pinned_trees),
                                         BO_TEST(test_boxes_and_mesh_agree)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
