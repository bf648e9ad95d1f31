/* Mesh creation: copies, validation of coordinates and indices, bounds, degenerates. */
#include "check.h"
#include "core/mesh.h"

static void test_create_and_query(void) {
    float pos[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 2, 2};
    uint32_t idx[6] = {0, 1, 2, 1, 3, 2};
    mesh *m = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(mesh_create(pos, 4, idx, 2, &m, &err), &err);
    pos[0] = 99; /* the mesh holds its own copy */
    CHECK_EQ(mesh_n_vertices(m), 4);
    CHECK_EQ(mesh_n_triangles(m), 2);
    float a[3], b[3], c[3];
    mesh_triangle(m, 1, a, b, c);
    CHECK_DBL_EQ(a[0], 1.0);
    CHECK_DBL_EQ(b[2], 2.0);
    CHECK_DBL_EQ(c[1], 1.0);
    aabb bb = mesh_bounds(m);
    CHECK(aabb_equal(&bb, &(aabb){{0, 0, 0}, {2, 2, 2}}));
    aabb t0 = mesh_triangle_bounds(m, 0);
    CHECK(aabb_equal(&t0, &(aabb){{0, 0, 0}, {1, 1, 0}}));
    CHECK_EQ(mesh_count_degenerate(m), 0);
    mesh_destroy(m);
}

static void test_rejects_non_finite(void) {
    float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    uint32_t idx[3] = {0, 1, 2};
    mesh *m = (mesh *)&m;
    bo_error err;
    bo_error_clear(&err);
    pos[7] = NAN;
    CHECK_EQ(mesh_create(pos, 3, idx, 1, &m, &err), BO_ERR_INVALID_ARG);
    CHECK(m == NULL);
    CHECK_CONTAINS(err.message, "vertex 2");
    bo_error_clear(&err);
    pos[7] = 1;
    pos[3] = INFINITY;
    CHECK_EQ(mesh_create(pos, 3, idx, 1, &m, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "vertex 1");
}

static void test_rejects_bad_index(void) {
    float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    uint32_t idx[6] = {0, 1, 2, 0, 3, 1};
    mesh *m = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(mesh_create(pos, 3, idx, 2, &m, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "triangle 1");
}

static void test_degenerate_kept_and_counted(void) {
    float pos[12] = {0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0};
    uint32_t idx[9] = {0, 1, 2, 0, 1, 3, 3, 3, 3};
    mesh *m = NULL;
    CHECK_OK(mesh_create(pos, 4, idx, 3, &m, NULL), (bo_error *)NULL);
    CHECK_EQ(mesh_n_triangles(m), 3);
    CHECK_EQ(mesh_count_degenerate(m), 2); /* collinear, and a point */
    mesh_destroy(m);
}

static void test_first_error_wins(void) {
    bo_error err;
    bo_error_clear(&err);
    bo_error_set(&err, BO_ERR_IO, "first %d", 1);
    bo_error_set(&err, BO_ERR_PARSE, "second");
    CHECK_EQ(err.status, BO_ERR_IO);
    CHECK_STR_EQ(err.message, "first 1");
    bo_error_prefix(&err, "job %d: ", 42);
    CHECK_STR_EQ(err.message, "job 42: first 1");
    CHECK_STR_EQ(bo_status_name(BO_ERR_NOT_FOUND), "NOT_FOUND");
    CHECK_EQ(bo_error_set(NULL, BO_ERR_LIMIT, "x"), BO_ERR_LIMIT);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_create_and_query), BO_TEST(test_rejects_non_finite),
        BO_TEST(test_rejects_bad_index), BO_TEST(test_degenerate_kept_and_counted),
        BO_TEST(test_first_error_wins)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
