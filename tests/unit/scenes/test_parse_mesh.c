/* mesh2 and mesh rules (reference section 4): float storage, normal normalization,
 * zero normals, the equal-normals flat rule at its threshold, degenerate faces. */
#include <float.h>
#include <math.h>
#include <stdlib.h>

#include "parse_util.h"

static scene *mesh2_with_normals(const char *normals, scene_warnings *w) {
    char src[2048];
    snprintf(src, sizeof src,
             "#version 3.7;\nglobal_settings { assumed_gamma 1 }\nmesh2 {\n"
             "  vertex_vectors { 3, <0, 0, 0>, <1, 0, 0>, <0, 1, 0> }\n"
             "  normal_vectors { 3, %s }\n"
             "  face_indices { 1, <0, 1, 2> }\n}\n",
             normals);
    return parse_ok(src, NULL, w);
}

static void test_normals_normalized_and_zero(void) {
    scene_warnings *w = NULL;
    CHECK_OK(scene_warnings_create(&w, NULL), NULL);
    scene *s = mesh2_with_normals("<0, 0, 5>, <3, 4, 0>,\n  <1e-11, 0, 0>", w);
    if (s) {
        const float *n = s->meshes[0].normals;
        CHECK_DBL_EQ(n[2], 1.0f);
        CHECK_DBL_EQ(n[3], 0.6f);
        CHECK_DBL_EQ(n[4], 0.8f);
        /* every component below 1e-10: zero, so <1,0,0> with a warning at the vector */
        CHECK_DBL_EQ(n[6], 1.0f);
        CHECK_DBL_EQ(n[7], 0.0f);
        CHECK_EQ(scene_warnings_count(w), 1);
        const scene_warning *x = scene_warnings_get(w, 0);
        CHECK_EQ(x->line, 6);
        CHECK_EQ(x->column, 3);
        CHECK_CONTAINS(x->message, "changing it to <1,0,0>");
        CHECK_EQ(s->meshes[0].tri_flags[0], 0); /* three different normals: smooth */
    }
    scene_destroy(s);
    scene_warnings_destroy(w);
}

/* Flat when both squared differences are <= 1e-10: normals 1e-5 apart sit on the edge. */
static void test_flat_threshold(void) {
    const double ds[2] = {0.99e-5, 1.01e-5};
    for (int i = 0; i < 2; ++i) {
        char normals[256];
        snprintf(normals, sizeof normals, "<0, 0, 1>, <0, %.17g, 1>, <0, 0, 1>", ds[i]);
        scene *s = mesh2_with_normals(normals, NULL);
        if (s) {
            CHECK_EQ(s->meshes[0].tri_flags[0], i == 0 ? SCENE_TRI_FLAT : 0);
        }
        scene_destroy(s);
    }
}

/* Coordinates go double -> float, POV-Ray's path (strtod, then a float cast): this
 * decimal (just above 1 + 2^-24) becomes exactly 1 + 2^-24 in double, a tie that rounds
 * to 1 in float; converted to float directly it rounds up to 1 + 2^-23. */
static void test_float_storage_double_rounding(void) {
    const char *src = "mesh2 { vertex_vectors { 3, <1.00000005960464477539062501, 0.1, 0>, "
                      "<1, 0, 0>, <0, 1, 0> } face_indices { 1, <0, 1, 2> } }";
    scene *s = parse_ok(src, NULL, NULL);
    if (s) {
        CHECK_DBL_EQ(s->meshes[0].positions[0], 1.0f);
        CHECK_DBL_EQ(s->meshes[0].positions[1], 0.1f);
        CHECK_EQ(s->meshes[0].tri_flags[0], SCENE_TRI_FLAT); /* no normals: flat */
    }
    scene_destroy(s);
    CHECK(strtof("1.00000005960464477539062501", NULL) != 1.0f);
}

static void test_degenerate_faces(void) {
    /* mesh2 keeps an exactly degenerate face (never hit); mesh drops it */
    scene_warnings *w = NULL;
    CHECK_OK(scene_warnings_create(&w, NULL), NULL);
    scene *s = parse_ok("mesh2 { vertex_vectors { 4, <0,0,0>, <1,0,0>, <0,1,0>, <2,0,0> }"
                        " face_indices { 2, <0, 1, 2>, <0, 1, 3> } }\n"
                        "mesh { triangle { <0,0,0>, <1,0,0>, <3,0,0> }"
                        " triangle { <0,0,0>, <1,0,0>, <0,1e-30,0> } }",
                        NULL, w);
    if (s) {
        CHECK_EQ(s->meshes[0].n_triangles, 2);
        CHECK_EQ(s->meshes[0].tri_flags[1], SCENE_TRI_FLAT | SCENE_TRI_DEGENERATE);
        CHECK_EQ(s->meshes[1].n_triangles, 1); /* the 1e-30 one is tiny, not degenerate */
        CHECK_EQ(scene_warnings_count(w), 3); /* the two above, and "no #version" */
    }
    scene_destroy(s);
    scene_warnings_destroy(w);
}

static void test_smooth_triangles_in_mesh(void) {
    scene *s = parse_ok("mesh { smooth_triangle { <0,0,0>, <0,0,-1>, <1,0,0>, <0,0,-1>, "
                        "<0,1,0>, <0,0,-3> } smooth_triangle { <0,0,0>, <0,0,-1>, <1,0,0>, "
                        "<0,0,1>, <0,1,0>, <0,0,-1> } }",
                        NULL, NULL);
    if (s) {
        const scene_mesh *m = &s->meshes[0];
        CHECK_EQ(m->n_triangles, 2);
        CHECK_EQ(m->tri_flags[0], SCENE_TRI_FLAT); /* equal after normalization */
        /* in a mesh, normals on both sides are fine (only standalone ones are dropped) */
        CHECK_EQ(m->tri_flags[1], 0);
        CHECK_DBL_EQ(m->normals[3 * m->normal_indices[2] + 2], -1.0f);
    }
    scene_destroy(s);
}

static void test_count_and_index_errors(void) {
    CHECK_PARSE_ERROR("mesh2 { vertex_vectors { 2, <0,0,0> } face_indices { 1, <0,0,0> } }",
                      BO_ERR_PARSE, 1, 37, "says 2, found 1 entry");
    CHECK_PARSE_ERROR("mesh2 { vertex_vectors { 3, <0,0,0>, <1,0,0>, <0,1,0> }\n"
                      " face_indices { 1, <0, 1, 2.5e9> } }",
                      BO_ERR_PARSE, 2, 20, "index out of range");
    CHECK_PARSE_ERROR("mesh2 { vertex_vectors { 3, <0,0,0>, <1,0,0>, <0,1,0> }\n"
                      " face_indices { 0 } }",
                      BO_ERR_PARSE, 2, 2, "No triangles");
    CHECK_PARSE_ERROR("mesh2 { vertex_vectors { 1, <0,0,0> } face_indices { 1, <0,0,0> }\n"
                      " normal_indices { 1, <0,0,0> } }",
                      BO_ERR_PARSE, 2, 2, "without normal_vectors");
    CHECK_PARSE_ERROR("mesh2 { vertex_vectors { -1 } }", BO_ERR_PARSE, 1, 26,
                      "non-negative integer");
}

/* A huge claimed count with little data fails on the data, without a huge allocation. */
static void test_huge_count_no_big_alloc(void) {
    CHECK_PARSE_ERROR("mesh2 { vertex_vectors { 4000000000, <0,0,0> } }", BO_ERR_PARSE, 1, 46,
                      "says 4000000000, found 1 entry");
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_normals_normalized_and_zero),  BO_TEST(test_flat_threshold),
        BO_TEST(test_float_storage_double_rounding), BO_TEST(test_degenerate_faces),
        BO_TEST(test_smooth_triangles_in_mesh),     BO_TEST(test_count_and_index_errors),
        BO_TEST(test_huge_count_no_big_alloc),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
