/* The three builders: structure, validity, and relative SAH quality. */
#include "check.h"
#include "core/build.h"
#include "core/cost.h"
#include "soup.h"

static const bvh_builder all_builders[] = {BVH_BUILDER_MEDIAN, BVH_BUILDER_SWEEP,
                                           BVH_BUILDER_BINNED};

static bvh_tree *build_checked(const mesh *m, bvh_builder b) {
    bvh_build_config cfg;
    bvh_build_config_defaults(&cfg);
    cfg.builder = b;
    bvh_tree *t = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_build_mesh(m, &cfg, &t, &err), &err);
    if (!t) {
        return NULL;
    }
    bo_error_clear(&err);
    CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
    bvh_stats s;
    bvh_stats_compute(t, &s);
    CHECK_EQ(s.n_nodes, 2 * mesh_n_triangles(m) - 1);
    CHECK_EQ(s.n_leaves, mesh_n_triangles(m));
    CHECK_EQ(s.max_leaf_size, 1);
    return t;
}

static void test_tiny_inputs(void) {
    for (uint32_t n = 1; n <= 3; ++n) {
        mesh *m = soup_random(n, 7 + n, 10.0, 1.0);
        for (size_t b = 0; b < 3; ++b) {
            bvh_tree *t = build_checked(m, all_builders[b]);
            if (!t) {
                continue;
            }
            bvh_stats s;
            bvh_stats_compute(t, &s);
            CHECK_EQ(s.depth, n == 1 ? 0 : (n == 2 ? 1 : 2));
            CHECK_EQ(bvh_node_is_leaf(t, bvh_root(t)), n == 1);
            aabb rb = bvh_node_box(t, bvh_root(t));
            aabb mb = mesh_bounds(m);
            CHECK(aabb_equal(&rb, &mb));
            bvh_destroy(t);
        }
        mesh_destroy(m);
    }
}

static void test_grid(void) {
    mesh *m = soup_grid(32, 1.0, 0.0);
    for (size_t b = 0; b < 3; ++b) {
        bvh_tree *t = build_checked(m, all_builders[b]);
        if (!t) {
            continue;
        }
        bvh_stats s;
        bvh_stats_compute(t, &s);
        /* 2048 triangles on a regular grid: every builder should be near-balanced. */
        CHECK_LE(s.depth, 16);
        bvh_destroy(t);
    }
    mesh_destroy(m);
}

static void test_random_soups_quality(void) {
    /* Averaged over many soups: full sweep <= binned <= spatial median. */
    double sum[3] = {0, 0, 0};
    const int n_soups = 40;
    for (int i = 0; i < n_soups; ++i) {
        mesh *m = soup_random(500 + 37 * (uint32_t)i, 1000 + (uint64_t)i, 100.0, 4.0);
        for (size_t b = 0; b < 3; ++b) {
            bvh_tree *t = build_checked(m, all_builders[b]);
            if (t) {
                sum[b] += bvh_cost_sah(t, NULL);
                bvh_destroy(t);
            }
        }
        mesh_destroy(m);
    }
    double median = sum[0] / n_soups, sweep = sum[1] / n_soups, binned = sum[2] / n_soups;
    fprintf(stderr, "mean SAH cost: sweep %.4f, binned %.4f, median %.4f\n", sweep, binned,
            median);
    CHECK_DBL_LE(sweep, binned);
    CHECK_DBL_LE(binned, median);
    CHECK_DBL_LT(sweep, median);
}

static void test_deterministic(void) {
    mesh *m = soup_random(3000, 99, 50.0, 2.0);
    for (size_t b = 0; b < 3; ++b) {
        bvh_tree *t1 = build_checked(m, all_builders[b]);
        bvh_tree *t2 = build_checked(m, all_builders[b]);
        if (t1 && t2) {
            CHECK_DBL_EQ(bvh_cost_sah(t1, NULL), bvh_cost_sah(t2, NULL));
            int same = 1;
            for (uint32_t i = 0; i < bvh_n_nodes(t1); ++i) {
                aabb a = bvh_node_box(t1, i), c = bvh_node_box(t2, i);
                same &= aabb_equal(&a, &c);
            }
            CHECK(same);
        }
        bvh_destroy(t1);
        bvh_destroy(t2);
    }
    mesh_destroy(m);
}

static void test_bad_config(void) {
    mesh *m = soup_random(10, 1, 1.0, 0.1);
    bvh_build_config cfg;
    bvh_build_config_defaults(&cfg);
    cfg.builder = BVH_BUILDER_BINNED;
    cfg.n_bins = 1;
    bvh_tree *t = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(bvh_build_mesh(m, &cfg, &t, &err), BO_ERR_INVALID_ARG);
    CHECK(t == NULL);
    CHECK_CONTAINS(err.message, "bin count");
    bvh_builder parsed;
    CHECK(bvh_builder_parse("binned", &parsed) && parsed == BVH_BUILDER_BINNED);
    CHECK(!bvh_builder_parse("octree", &parsed));
    CHECK_STR_EQ(bvh_builder_name(BVH_BUILDER_MEDIAN), "median");
    mesh_destroy(m);
}

static void test_binned_bin_counts(void) {
    mesh *m = soup_random(4000, 5, 100.0, 3.0);
    double prev = 1e300;
    uint32_t bins[] = {4, 16, 64, 256};
    for (size_t i = 0; i < 4; ++i) {
        bvh_build_config cfg;
        bvh_build_config_defaults(&cfg);
        cfg.builder = BVH_BUILDER_BINNED;
        cfg.n_bins = bins[i];
        bvh_tree *t = NULL;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh_build_mesh(m, &cfg, &t, &err), &err);
        if (!t) {
            continue;
        }
        CHECK_OK(bvh_validate(t, &err), &err);
        double c = bvh_cost_sah(t, NULL);
        /* More bins should not be much worse (small noise allowed). */
        CHECK_DBL_LE(c, prev * 1.02);
        prev = c;
        bvh_destroy(t);
    }
    mesh_destroy(m);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_tiny_inputs),   BO_TEST(test_grid),       BO_TEST(test_random_soups_quality),
        BO_TEST(test_deterministic), BO_TEST(test_bad_config), BO_TEST(test_binned_bin_counts)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
