/* Degenerate and extreme inputs: every builder terminates, validates, and gives a
 * finite cost. */
#include "check.h"
#include "core/build.h"
#include "core/collapse.h"
#include "core/cost.h"
#include "soup.h"

static void build_all_and_check(const char *what, mesh *m, uint32_t max_depth) {
    if (!m) {
        CHECK(m != NULL);
        return;
    }
    for (int b = 0; b < 3; ++b) {
        bvh_build_config cfg;
        bvh_build_config_defaults(&cfg);
        cfg.builder = (bvh_builder)b;
        bvh_tree *t = NULL;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh_build_mesh(m, &cfg, &t, &err), &err);
        if (!t) {
            continue;
        }
        CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
        bvh_stats s;
        bvh_stats_compute(t, &s);
        CHECK_EQ(s.n_leaves, mesh_n_triangles(m));
        if (s.depth > max_depth) {
            fprintf(stderr, "%s, %s: depth %u > %u\n", what, bvh_builder_name(cfg.builder),
                    s.depth, max_depth);
            CHECK_LE(s.depth, max_depth);
        }
        double c = bvh_cost_sah(t, NULL);
        CHECK(isfinite(c));
        CHECK_DBL_GE(c, 0.0);
        CHECK_OK(bvh_collapse(t, NULL, &err), &err);
        CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
        double cc = bvh_cost_sah(t, NULL);
        CHECK(isfinite(cc));
        CHECK_DBL_LE(cc, c * (1 + 1e-12));
        bvh_destroy(t);
    }
    mesh_destroy(m);
}

static void test_identical_triangles(void) {
    build_all_and_check("identical", soup_identical(5000), 20);
}

static void test_zero_area_triangles(void) {
    /* Collinear and point triangles mixed with normal ones. */
    uint32_t n = 3000;
    float *pos = malloc(sizeof(float) * 9 * n);
    uint32_t *idx = malloc(sizeof(uint32_t) * 3 * n);
    uint64_t s = 11;
    for (uint32_t t = 0; t < n; ++t) {
        float x = (float)(bo_test_rand01(&s) * 10), y = (float)(bo_test_rand01(&s) * 10);
        float *p = pos + 9 * t;
        int kind = (int)(t % 3);
        p[0] = x, p[1] = y, p[2] = 0;
        p[3] = kind == 2 ? x : x + 1, p[4] = y, p[5] = 0;                  /* 2: a point */
        p[6] = kind == 2 ? x : x + (kind == 1 ? 2.0f : 0.0f), p[7] = kind == 0 ? y + 1 : y;
        p[8] = 0; /* 1: collinear */
        for (uint32_t k = 0; k < 3; ++k) {
            idx[3 * t + k] = 3 * t + k;
        }
    }
    mesh *m = NULL;
    CHECK_OK(mesh_create(pos, 3 * n, idx, n, &m, NULL), (bo_error *)NULL);
    CHECK_EQ(mesh_count_degenerate(m), 2000);
    free(pos);
    free(idx);
    build_all_and_check("zero-area", m, 64);
}

static void test_all_points_same(void) {
    /* Every triangle is the same single point: zero root area. */
    float pos[3] = {1, 2, 3};
    uint32_t idx[3 * 100];
    memset(idx, 0, sizeof idx);
    mesh *m = NULL;
    CHECK_OK(mesh_create(pos, 1, idx, 100, &m, NULL), (bo_error *)NULL);
    build_all_and_check("one point", m, 10);
}

static void test_flat_scene(void) {
    mesh *m = soup_random(4000, 21, 10.0, 0.5);
    /* Project every vertex to z = 0. */
    float *pos = malloc(sizeof(float) * 3 * mesh_n_vertices(m));
    memcpy(pos, mesh_positions(m), sizeof(float) * 3 * mesh_n_vertices(m));
    for (uint32_t v = 0; v < mesh_n_vertices(m); ++v) {
        pos[3 * v + 2] = 0;
    }
    mesh *flat = NULL;
    CHECK_OK(mesh_create(pos, mesh_n_vertices(m), mesh_indices(m), mesh_n_triangles(m), &flat,
                         NULL),
             (bo_error *)NULL);
    free(pos);
    mesh_destroy(m);
    build_all_and_check("flat", flat, 64);
    build_all_and_check("flat grid", soup_grid(40, 0.25, -3.0), 32);
}

static void test_tiny_coordinates(void) {
    build_all_and_check("1e-30", soup_scaled(3000, 31, 1e-30), 64);
    build_all_and_check("grid 1e-30", soup_grid(20, 1e-30, 1e-30), 32);
}

static void test_huge_coordinates(void) {
    build_all_and_check("1e30", soup_scaled(3000, 41, 1e30), 64);
    build_all_and_check("grid 1e30", soup_grid(20, 1e30, -1e31), 32);
    /* Spanning nearly the whole float range. */
    build_all_and_check("3e38", soup_scaled(500, 43, 3e38), 64);
}

static void test_one_centroid_100k(void) {
    build_all_and_check("one centroid", soup_one_centroid(100000, 51), 40);
}

static void test_nested_boxes(void) {
    /* Nested boxes with distinct centroids: the SAH would peel one per level; the depth
     * cap keeps the build O(n log n). */
    uint32_t n = 20000;
    float *pos = malloc(sizeof(float) * 9 * n);
    uint32_t *idx = malloc(sizeof(uint32_t) * 3 * n);
    for (uint32_t t = 0; t < n; ++t) {
        float r = (float)(1.0 + t), off = (float)t * 1e-3f;
        float *p = pos + 9 * t;
        p[0] = -r + off, p[1] = -r, p[2] = -r;
        p[3] = r + off, p[4] = -r, p[5] = r;
        p[6] = off, p[7] = r, p[8] = 0;
        idx[3 * t] = 3 * t, idx[3 * t + 1] = 3 * t + 1, idx[3 * t + 2] = 3 * t + 2;
    }
    mesh *m = NULL;
    CHECK_OK(mesh_create(pos, 3 * n, idx, n, &m, NULL), (bo_error *)NULL);
    free(pos);
    free(idx);
    build_all_and_check("nested", m, 160);
}

static void test_stadium(void) {
    build_all_and_check("stadium", soup_stadium(5000, 61), 64);
}

static void test_empty_mesh_is_an_error(void) {
    mesh *m = NULL;
    CHECK_OK(mesh_create(NULL, 0, NULL, 0, &m, NULL), (bo_error *)NULL);
    bvh_tree *t = (bvh_tree *)&m;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(bvh_build_mesh(m, NULL, &t, &err), BO_ERR_INVALID_ARG);
    CHECK(t == NULL);
    CHECK_CONTAINS(err.message, "empty mesh");
    mesh_destroy(m);
    bo_error_clear(&err);
    CHECK_EQ(bvh_build(NULL, 0, NULL, &t, &err), BO_ERR_INVALID_ARG);
    aabb nanbox = {{0, 0, 0}, {NAN, 1, 1}};
    bo_error_clear(&err);
    CHECK_EQ(bvh_build(&nanbox, 1, NULL, &t, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "primitive 0");
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_identical_triangles), BO_TEST(test_zero_area_triangles),
        BO_TEST(test_all_points_same),     BO_TEST(test_flat_scene),
        BO_TEST(test_tiny_coordinates),    BO_TEST(test_huge_coordinates),
        BO_TEST(test_one_centroid_100k),   BO_TEST(test_nested_boxes),
        BO_TEST(test_stadium),             BO_TEST(test_empty_mesh_is_an_error)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
