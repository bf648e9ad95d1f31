/* AABB math: union, emptiness, areas in double at extreme scales, centroids. */
#include "check.h"
#include "core/aabb.h"

static aabb box(float x0, float y0, float z0, float x1, float y1, float z1) {
    aabb b = {{x0, y0, z0}, {x1, y1, z1}};
    return b;
}

static void test_union_and_empty(void) {
    aabb e = aabb_empty();
    CHECK(aabb_is_empty(&e));
    CHECK_DBL_EQ(aabb_area(&e), 0.0);
    aabb a = box(0, 0, 0, 1, 2, 3), b = box(-1, 1, 1, 0.5f, 4, 2);
    aabb u = aabb_union(a, b);
    CHECK(aabb_equal(&u, &(aabb){{-1, 0, 0}, {1, 4, 3}}));
    aabb ue = aabb_union(e, a);
    CHECK(aabb_equal(&ue, &a));
    CHECK(aabb_contains(&u, &a));
    CHECK(aabb_contains(&u, &b));
    CHECK(!aabb_contains(&a, &u));
    float p[3] = {5, -5, 0};
    aabb_grow_point(&a, p);
    CHECK(aabb_equal(&a, &(aabb){{0, -5, 0}, {5, 2, 3}}));
}

static void test_area(void) {
    aabb a = box(0, 0, 0, 1, 2, 3);
    CHECK_DBL_EQ(aabb_area(&a), 2.0 * (1 * 2 + 2 * 3 + 3 * 1));
    CHECK_DBL_EQ(aabb_half_area(&a), 11.0);
    aabb flat = box(0, 0, 0, 2, 3, 0);
    CHECK_DBL_EQ(aabb_area(&flat), 12.0);
    aabb point = box(1, 1, 1, 1, 1, 1);
    CHECK_DBL_EQ(aabb_area(&point), 0.0);
    aabb a2 = box(0, 0, 0, 1, 1, 1), b2 = box(2, 0, 0, 3, 1, 1);
    CHECK_DBL_EQ(aabb_union_area(&a2, &b2), 2.0 * (3 + 1 + 3));
}

static void test_area_extremes(void) {
    /* 1e30-sized boxes: a float area would overflow; double must not. */
    aabb huge = box(-1e30f, -1e30f, -1e30f, 1e30f, 1e30f, 1e30f);
    double a = aabb_area(&huge);
    CHECK(isfinite(a));
    CHECK_NEAR(a, 24e60, 1e-6);
    /* 1e-30-sized boxes: a float area would flush to zero. */
    aabb tiny = box(0, 0, 0, 1e-30f, 1e-30f, 1e-30f);
    double t = aabb_area(&tiny);
    CHECK_DBL_GE(t, 5.9e-60);
    CHECK_DBL_LE(t, 6.1e-60);
    /* Near FLT_MAX the centroid must not overflow. */
    aabb edge = box(-FLT_MAX, 0, 0, FLT_MAX, 1, 1);
    float c[3];
    aabb_centroid(&edge, c);
    CHECK(isfinite(c[0]));
    CHECK_DBL_EQ(c[0], 0.0);
    CHECK(isfinite(aabb_area(&edge)));
}

static void test_axis_and_finite(void) {
    aabb a = box(0, 0, 0, 1, 3, 2);
    CHECK_EQ(aabb_longest_axis(&a), 1);
    aabb cube = box(0, 0, 0, 1, 1, 1);
    CHECK_EQ(aabb_longest_axis(&cube), 0);
    aabb z = box(0, 0, 0, 1, 1, 5);
    CHECK_EQ(aabb_longest_axis(&z), 2);
    CHECK(aabb_is_finite(&a));
    aabb bad = box(0, 0, 0, 1, NAN, 1);
    CHECK(!aabb_is_finite(&bad));
    aabb inf = box(-INFINITY, 0, 0, 1, 1, 1);
    CHECK(!aabb_is_finite(&inf));
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_union_and_empty), BO_TEST(test_area),
                                         BO_TEST(test_area_extremes),
                                         BO_TEST(test_axis_and_finite)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
