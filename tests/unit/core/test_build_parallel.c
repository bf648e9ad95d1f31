/* The parallel build: for binned and sweep, the tree from 2, 3 and 8 threads is the
 * one-thread tree, node for node and bit for bit (nodes, leaf slots, primitive boxes),
 * and passes bvh_validate. White-box: through bvh__build_tuned the thresholds are also
 * set tiny, so that the team splits and the hand-offs to idle threads run on small
 * inputs and on every degenerate shape (a default build only splits nodes of 16k and
 * more primitives as a team). */
#include "build_internal.h"
#include "check.h"
#include "core/build.h"
#include "soup.h"

static const uint32_t thread_counts[] = {2, 3, 8};

/* The thresholds that put every node of two or more primitives through a team split. */
static const bvh__build_tuning all_team = {2, 2, 2};
/* Team splits near the root, hand-offs below. */
static const bvh__build_tuning mixed = {2, 64, 8};

static aabb *mesh_boxes(const mesh *m) {
    aabb *b = malloc(sizeof(aabb) * mesh_n_triangles(m));
    if (b) {
        mesh_triangle_boxes(m, b);
    }
    return b;
}

/* Whole-structure equality: every node's bytes (box bits, parent, children or leaf
 * slot, count), the slot order and the primitive boxes. */
static bool same_tree(const bvh_tree *a, const bvh_tree *b) {
    return a->n_nodes == b->n_nodes && a->root == b->root && a->n_prims == b->n_prims &&
           memcmp(a->nodes, b->nodes, sizeof(bvh_node) * a->n_nodes) == 0 &&
           memcmp(a->prim_idx, b->prim_idx, sizeof(uint32_t) * a->n_prims) == 0 &&
           memcmp(a->prim_boxes, b->prim_boxes, sizeof(aabb) * a->n_prims) == 0;
}

static bvh_tree *build(const aabb *boxes, uint32_t n, bvh_builder builder, uint32_t n_bins,
                       uint32_t n_threads, const bvh__build_tuning *tuning) {
    bvh_build_config cfg;
    bvh_build_config_defaults(&cfg);
    cfg.builder = builder;
    cfg.n_bins = n_bins;
    cfg.n_threads = n_threads;
    bvh_tree *t = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh__build_tuned(boxes, n, &cfg, tuning, &t, &err), &err);
    if (t) {
        bo_error_clear(&err);
        CHECK_OK(bvh_validate(t, &err), &err);
        CHECK_EQ(t->n_nodes, 2 * n - 1);
    }
    return t;
}

/* Builds boxes with every thread count (and, for small inputs, with the tiny tunings
 * and 3 bins too) and compares with one thread. */
static void check_input(const char *name, const aabb *boxes, uint32_t n, bool small) {
    static const bvh_builder builders[] = {BVH_BUILDER_BINNED, BVH_BUILDER_SWEEP};
    static const uint32_t bins[] = {32, 3};
    for (size_t b = 0; b < 2; ++b) {
        for (size_t k = 0; k < (builders[b] == BVH_BUILDER_BINNED && small ? 2u : 1u); ++k) {
            bvh_tree *ref = build(boxes, n, builders[b], bins[k], 1, NULL);
            if (!ref) {
                continue;
            }
            const bvh__build_tuning *tunings[] = {NULL, &all_team, &mixed};
            for (size_t u = 0; u < (small ? 3u : 1u); ++u) {
                for (size_t c = 0; c < sizeof thread_counts / sizeof thread_counts[0]; ++c) {
                    bvh_tree *t =
                        build(boxes, n, builders[b], bins[k], thread_counts[c], tunings[u]);
                    if (t && !same_tree(ref, t)) {
                        fprintf(stderr, "%s: %s, %u bins, %u threads, tuning %zu: trees differ\n",
                                name, bvh_builder_name(builders[b]), bins[k], thread_counts[c], u);
                        CHECK(same_tree(ref, t));
                    }
                    bvh_destroy(t);
                }
            }
            bvh_destroy(ref);
        }
    }
}

static void check_mesh(const char *name, mesh *m, bool small) {
    CHECK(m != NULL);
    if (!m) {
        return;
    }
    aabb *boxes = mesh_boxes(m);
    check_input(name, boxes, mesh_n_triangles(m), small);
    free(boxes);
    mesh_destroy(m);
}

static void test_random(void) {
    check_mesh("random", soup_random(3000, 1, 100.0, 2.0), true);
    check_mesh("overlap", soup_random(500, 2, 10.0, 8.0), true);
}

static void test_coincident_centroids(void) {
    check_mesh("identical", soup_identical(300), true);
    check_mesh("one_centroid", soup_one_centroid(300, 3), true);
    /* Half on one centroid, half spread: halvings and SAH splits in one tree. */
    uint32_t n = 2000;
    aabb *boxes = malloc(sizeof(aabb) * n);
    uint64_t s = 9;
    for (uint32_t i = 0; i < n; ++i) {
        /* Dyadic radii around integer centres: the centroids are exactly the centres. */
        float c[3], r = 0.125f * (float)(1 + bo_test_rand_u64(&s) % 8);
        for (int k = 0; k < 3; ++k) {
            c[k] = i % 2 ? (float)(10.0 * bo_test_rand01(&s)) : 5.0f;
        }
        for (int k = 0; k < 3; ++k) {
            boxes[i].min[k] = c[k] - r;
            boxes[i].max[k] = c[k] + r;
        }
    }
    check_input("half_coincident", boxes, n, true);
    /* Clusters of coincident centroids among spread boxes, on both sides of many
     * splits: a cluster is halved by slot, so the order a partition leaves on either
     * side shows in the tree. */
    for (uint32_t i = 0; i < n; ++i) {
        float c[3], r = 0.125f * (float)(1 + bo_test_rand_u64(&s) % 8);
        uint32_t cluster = (uint32_t)(bo_test_rand_u64(&s) % 24);
        for (int k = 0; k < 3; ++k) {
            c[k] = cluster < 16 ? (float)(cluster * (uint32_t)(k + 3) % 16)
                                : (float)(16.0 * bo_test_rand01(&s));
        }
        for (int k = 0; k < 3; ++k) {
            boxes[i].min[k] = c[k] - r;
            boxes[i].max[k] = c[k] + r;
        }
    }
    check_input("clusters", boxes, n, true);
    free(boxes);
}

static void test_flat(void) {
    check_mesh("grid", soup_grid(40, 1.0, 0.0), true);
    /* Centroids on a line: two flat axes. */
    uint32_t n = 1000;
    aabb *boxes = malloc(sizeof(aabb) * n);
    for (uint32_t i = 0; i < n; ++i) {
        float x = (float)(i * 7 % n);
        boxes[i] = (aabb){{x, -1.0f, 0.0f}, {x + 3.0f, 1.0f, 0.0f}};
    }
    check_input("line", boxes, n, true);
    free(boxes);
}

static void test_tiny(void) {
    for (uint32_t n = 1; n <= 5; ++n) {
        mesh *m = soup_random(n, 20 + n, 10.0, 1.0);
        char name[32];
        snprintf(name, sizeof name, "tiny_%u", n);
        check_mesh(name, m, true);
    }
}

static void test_extreme_scales(void) {
    check_mesh("subnormal", soup_scaled(500, 6, 1e-40), true);
    check_mesh("huge", soup_scaled(1000, 5, 1e30), true);
    /* Centroid extents beyond FLT_MAX: the binned builder bins in double. */
    uint32_t n = 600;
    aabb *boxes = malloc(sizeof(aabb) * n);
    uint64_t s = 8;
    for (uint32_t i = 0; i < n; ++i) {
        for (int k = 0; k < 3; ++k) {
            float c = (float)((bo_test_rand01(&s) - 0.5) * 6e38);
            boxes[i].min[k] = c;
            boxes[i].max[k] = c;
        }
    }
    check_input("wide", boxes, n, true);
    free(boxes);
}

/* Nested boxes: the SAH peels one off at a time, so the depth cap and the
 * object-median fallback run inside team splits. */
static void test_nested(void) {
    uint32_t n = 400;
    aabb *boxes = malloc(sizeof(aabb) * n);
    double r = 1.0;
    for (uint32_t i = 0; i < n; ++i, r *= 1.05) {
        float x = (float)(1e-3 * i), fr = (float)r;
        boxes[i] = (aabb){{x - fr, -fr, -fr}, {x + fr, fr, fr}};
    }
    check_input("nested", boxes, n, true);
    free(boxes);
}

/* Large enough for the default thresholds to split the top as a team and hand
 * subtrees out. */
static void test_large(void) {
    check_mesh("random_200k", soup_random(200000, 4, 1000.0, 3.0), false);
}

/* The public entry points with threads, the mesh one included (its triangle boxes are
 * computed by slices), and the thread-count limit. */
static void test_public_api(void) {
    mesh *m = soup_stadium(20000, 12);
    CHECK(m != NULL);
    if (!m) {
        return;
    }
    for (int b = 0; b < 2; ++b) {
        bvh_build_config cfg;
        bvh_build_config_defaults(&cfg);
        CHECK_EQ(cfg.n_threads, 1);
        cfg.builder = b ? BVH_BUILDER_SWEEP : BVH_BUILDER_BINNED;
        bvh_tree *ref = NULL, *t0 = NULL, *t2 = NULL;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh_build_mesh(m, &cfg, &ref, &err), &err);
        cfg.n_threads = 0;
        CHECK_OK(bvh_build_mesh(m, &cfg, &t0, &err), &err);
        cfg.n_threads = 2;
        CHECK_OK(bvh_build_mesh(m, &cfg, &t2, &err), &err);
        if (ref && t0 && t2) {
            CHECK(same_tree(ref, t0));
            CHECK(same_tree(ref, t2));
            CHECK_OK(bvh_validate_mesh(t2, m, &err), &err);
        }
        bvh_destroy(ref);
        bvh_destroy(t0);
        bvh_destroy(t2);
        bvh_tree *none = NULL;
        cfg.n_threads = 65;
        CHECK_EQ(bvh_build_mesh(m, &cfg, &none, &err), BO_ERR_LIMIT);
        CHECK(none == NULL);
        CHECK_CONTAINS(err.message, "65 threads");
    }
    /* A bad box is reported as on one thread: the first one. */
    aabb *boxes = mesh_boxes(m);
    uint32_t n = mesh_n_triangles(m);
    boxes[n - 10].min[0] = NAN;
    boxes[n / 2].max[1] = boxes[n / 2].min[1] - 1.0f;
    bvh_build_config cfg;
    bvh_build_config_defaults(&cfg);
    cfg.n_threads = 8;
    bvh_tree *t = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(bvh_build(boxes, n, &cfg, &t, &err), BO_ERR_INVALID_ARG);
    char want[64];
    snprintf(want, sizeof want, "primitive %u has", n / 2);
    CHECK_CONTAINS(err.message, want);
    free(boxes);
    mesh_destroy(m);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_random), BO_TEST(test_coincident_centroids), BO_TEST(test_flat),
        BO_TEST(test_tiny),   BO_TEST(test_extreme_scales),       BO_TEST(test_nested),
        BO_TEST(test_large),  BO_TEST(test_public_api),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
