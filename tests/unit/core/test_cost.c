/* SAH cost and leaf collapse against values computed by hand. */
#include "check.h"
#include "core/build.h"
#include "core/collapse.h"
#include "core/cost.h"
#include "soup.h"

/* Three unit cubes along x: A = [0,1], B = [1.5,2.5], C = [10,11] (y, z in [0,1]).
 * Every builder groups {A, B} under one inner node:
 *   SA(root) = 2(11 + 1 + 11) = 46, SA(AB) = 2(2.5 + 1 + 2.5) = 12, SA(leaf) = 6. */
static const aabb three_cubes[3] = {
    {{0, 0, 0}, {1, 1, 1}}, {{1.5f, 0, 0}, {2.5f, 1, 1}}, {{10, 0, 0}, {11, 1, 1}}};

static void test_hand_computed_cost(void) {
    for (int b = 0; b < 3; ++b) {
        bvh_build_config cfg;
        bvh_build_config_defaults(&cfg);
        cfg.builder = (bvh_builder)b;
        bvh_tree *t = NULL;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh_build(three_cubes, 3, &cfg, &t, &err), &err);
        if (!t) {
            continue;
        }
        CHECK_OK(bvh_validate(t, &err), &err);
        /* C = (3 * (46 + 12) + 2 * (6 + 6 + 6)) / 46 */
        CHECK_DBL_EQ(bvh_cost_sah(t, NULL), 210.0 / 46.0);
        bvh_cost_params p = {1.0, 1.0};
        CHECK_DBL_EQ(bvh_cost_sah(t, &p), (46.0 + 12.0 + 18.0) / 46.0);
        CHECK_DBL_EQ(bvh_cost_inner_area_ratio(t), 58.0 / 46.0);

        /* Collapse: AB as a leaf costs 2*12*2 = 48 < 3*12 + 12 + 12 = 60, so it goes;
         * the root as a leaf costs 2*46*3 = 276 > 3*46 + 48 + 12 = 198, so it stays.
         * C = (3 * 46 + 2 * (12 * 2 + 6)) / 46 = 198 / 46. */
        CHECK_OK(bvh_collapse(t, NULL, &err), &err);
        CHECK_OK(bvh_validate(t, &err), &err);
        bvh_stats s;
        bvh_stats_compute(t, &s);
        CHECK_EQ(s.n_nodes, 3);
        CHECK_EQ(s.n_leaves, 2);
        CHECK_EQ(s.max_leaf_size, 2);
        CHECK_DBL_EQ(bvh_cost_sah(t, NULL), 198.0 / 46.0);
        bvh_destroy(t);
    }
}

static void test_collapse_limits(void) {
    /* With C_I tiny relative to C_T, everything would become a leaf: the cap holds. */
    mesh *m = soup_random(2000, 3, 10.0, 1.0);
    bvh_tree *t = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_build_mesh(m, NULL, &t, &err), &err);
    double before = bvh_cost_sah(t, NULL);
    bvh_collapse_config cc;
    bvh_collapse_config_defaults(&cc);
    CHECK_EQ(cc.max_leaf_size, 8);
    CHECK_OK(bvh_collapse(t, &cc, &err), &err);
    CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
    bvh_stats s;
    bvh_stats_compute(t, &s);
    CHECK_LE(s.max_leaf_size, 8);
    CHECK_DBL_LE(bvh_cost_sah(t, NULL), before);

    bvh_destroy(t);
    CHECK_OK(bvh_build_mesh(m, NULL, &t, &err), &err);
    cc.cost.ct = 1000.0;
    cc.cost.ci = 0.001;
    cc.max_leaf_size = 3;
    CHECK_OK(bvh_collapse(t, &cc, &err), &err);
    CHECK_OK(bvh_validate(t, &err), &err);
    bvh_stats_compute(t, &s);
    CHECK_LE(s.max_leaf_size, 3);
    CHECK_GE(s.n_leaves, 2000 / 3);

    /* max leaf 1 keeps the tree as it is. */
    bvh_destroy(t);
    CHECK_OK(bvh_build_mesh(m, NULL, &t, &err), &err);
    double c0 = bvh_cost_sah(t, NULL);
    cc.max_leaf_size = 1;
    CHECK_OK(bvh_collapse(t, &cc, &err), &err);
    CHECK_DBL_EQ(bvh_cost_sah(t, NULL), c0);
    CHECK_EQ(bvh_n_nodes(t), 2 * 2000 - 1);
    cc.max_leaf_size = 0;
    CHECK_EQ(bvh_collapse(t, &cc, &err), BO_ERR_INVALID_ARG);
    bvh_destroy(t);
    mesh_destroy(m);
}

static void test_clone(void) {
    mesh *m = soup_random(300, 8, 10.0, 1.0);
    bvh_tree *t = NULL, *c = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_build_mesh(m, NULL, &t, &err), &err);
    CHECK_OK(bvh_clone(t, &c, &err), &err);
    CHECK_OK(bvh_collapse(t, NULL, &err), &err);
    CHECK_OK(bvh_validate(c, &err), &err);
    CHECK_EQ(bvh_n_nodes(c), 599);
    CHECK_LT(bvh_n_nodes(t), 599);
    bvh_destroy(t);
    bvh_destroy(c);
    mesh_destroy(m);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_hand_computed_cost),
                                         BO_TEST(test_collapse_limits), BO_TEST(test_clone)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
