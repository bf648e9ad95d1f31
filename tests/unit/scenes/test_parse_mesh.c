/* mesh2 and mesh rules (reference section 4): float storage, normal normalization,
 * zero normals, the equal-normals flat rule at its threshold, degenerate faces. */
#include <float.h>
#include <math.h>
#include <stdbool.h>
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

/* POV-Ray's zero-normal rule sets only x = 1, keeping the other two (tiny) components,
 * and warns once per mesh, naming mesh or mesh2. */
static void test_zero_normals_once_per_mesh(void) {
    scene_warnings *w = NULL;
    CHECK_OK(scene_warnings_create(&w, NULL), NULL);
    scene *s = mesh2_with_normals("<0, 5e-11, 0>, <0, 0, 0>, <1, 1, 1>", w);
    if (s) {
        const float *n = s->meshes[0].normals;
        CHECK_DBL_EQ(n[0], 1.0f);
        CHECK_DBL_EQ(n[1], (float)5e-11);
        CHECK_DBL_EQ(n[2], 0.0f);
        CHECK_EQ(scene_warnings_count(w), 1);
        CHECK_CONTAINS(scene_warnings_get(w, 0)->message,
                       "Normal vector in mesh2 cannot be zero - changing it to <1,0,0>.");
    }
    scene_destroy(s);
    scene_warnings_destroy(w);
    CHECK_OK(scene_warnings_create(&w, NULL), NULL);
    s = parse_ok("#version 3.7;\nglobal_settings { assumed_gamma 1 }\nmesh { smooth_triangle { <0,0,0>, <0,0,0>, <1,0,0>, <0,0,1>, "
                 "<0,1,0>, <0,0,0> } smooth_triangle { <0,0,0>, <0,0,0>, <1,0,0>, <0,0,1>, "
                 "<0,1,0>, <0,1,1> } }\n",
                 NULL, w);
    if (s) {
        CHECK_EQ(scene_warnings_count(w), 1);
        CHECK_CONTAINS(scene_warnings_get(w, 0)->message,
                       "Normal vector in mesh cannot be zero - changing it to <1,0,0>.");
    }
    scene_destroy(s);
    scene_warnings_destroy(w);
}

/* Components whose squares overflow a double still give a unit normal, not a parse that
 * fails with an internal "normal not unit" error. */
static void test_normals_huge_components(void) {
    scene *s = mesh2_with_normals("<1e200, 0, 0>, <0, -3e300, 4e300>, <1e308, 1e308, 0>", NULL);
    if (s) {
        const float *n = s->meshes[0].normals;
        CHECK_DBL_EQ(n[0], 1.0f);
        CHECK_DBL_EQ(n[1], 0.0f);
        CHECK_DBL_EQ(n[3], 0.0f);
        CHECK_DBL_EQ(n[4], -0.6f);
        CHECK_DBL_EQ(n[5], 0.8f);
        CHECK_DBL_EQ(n[6], (float)(1.0 / sqrt(2.0)));
        CHECK_DBL_EQ(n[7], (float)(1.0 / sqrt(2.0)));
    }
    scene_destroy(s);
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

/* ---- the fast path for vector lists ------------------------------------------------- */

/* The same numbers, once as plain literals (the lexer's fast path) and once each in
 * parentheses (token by token through the expression parser), give the same floats bit
 * for bit, and those are strtod's doubles cast to float. */
static void test_list_fast_path_matches_general(void) {
    static const char *const nums[] = {
        "0",     "-0",    "1",          "-2.5",        "3e2",         "-4E-3",   ".5",
        "6.",    "- -7",  "+8",         "-\n 9.75",    "0.1",         "1e-30",   "2.5e+30",
        "12345678", "123456789", "1234567890123456789", "12345678901234567890",
        "0.000000000000000000000000123", "3.4028234663852886e38", "1.00000005960464477539062501",
        "47.6183014", "141436", "9007199254740993", "1e-400", "-1e-400",
    };
    size_t n = sizeof nums / sizeof nums[0];
    char plain[4096], paren[4096];
    size_t a = 0, b = 0;
    a += (size_t)snprintf(plain + a, sizeof plain - a, "mesh2 { vertex_vectors { %zu,\n", n);
    b += (size_t)snprintf(paren + b, sizeof paren - b, "mesh2 { vertex_vectors { %zu,\n", n);
    for (size_t i = 0; i < n; ++i) {
        const char *x = nums[i], *y = nums[(i + 1) % n], *z = nums[(i + 7) % n];
        a += (size_t)snprintf(plain + a, sizeof plain - a, "  <%s, %s, %s>%s\n", x, y, z,
                              i % 2 ? "," : "");
        b += (size_t)snprintf(paren + b, sizeof paren - b, "  <(%s), (%s), (%s)>%s\n", x, y, z,
                              i % 2 ? "," : "");
    }
    snprintf(plain + a, sizeof plain - a, "}\n face_indices { 1, <0, 1, 2> } }");
    snprintf(paren + b, sizeof paren - b, "}\n face_indices { 1, <0, 1, 2> } }");
    scene *s1 = parse_ok(plain, NULL, NULL), *s2 = parse_ok(paren, NULL, NULL);
    if (s1 && s2) {
        CHECK_EQ(s1->meshes[0].n_vertices, n);
        CHECK(memcmp(s1->meshes[0].positions, s2->meshes[0].positions,
                     sizeof(float) * 3 * n) == 0);
        for (size_t i = 0; i < n; ++i) {
            /* "- -7", "-\n 9.75": the signs are separate tokens */
            const char *x = nums[i];
            bool neg = false;
            while (*x == '-' || *x == '+' || *x == ' ' || *x == '\n') {
                neg ^= *x == '-';
                ++x;
            }
            double d = strtod(x, NULL);
            float want = (float)(neg ? -d : d);
            CHECK(memcmp(&s1->meshes[0].positions[3 * i], &want, sizeof want) == 0);
        }
    }
    scene_destroy(s1);
    scene_destroy(s2);
}

/* Entries that are not plain literals take the general path, in the middle of a list of
 * plain ones: identifiers, operators on a literal, .x, functions, #declare between
 * entries, comments inside and between them. */
static void test_list_expressions_and_identifiers(void) {
    const char *src = "#declare V = <1, 2, 3>;\n#declare A = 0.5;\n"
                      "mesh2 { vertex_vectors { 9,\n"
                      "  V, V*2, <1,2,3>+V,\n"
                      "  <A, -A, - -A>, <V.x, pi, 1e-2*3>,\n"
                      "  #declare B = 2;\n"
                      "  <B, B, B> /* c */ , // c\n"
                      "  <1, /* in */ 2, 3>, <1,2,3>.y, <sqrt(4), -(1), 3>\n"
                      " }\n"
                      " face_indices { 3, <0, 1, 2> <3,4,5>, <6, 7, B*4> } }";
    scene *s = parse_ok(src, NULL, NULL);
    if (s) {
        const float *p = s->meshes[0].positions;
        static const double want[27] = {1, 2, 3,  2,   4,   6,   2,   4,    6,
                                        0.5, -0.5, 0.5, 1, 3.1415926535897932384626, 0.03,
                                        2, 2, 2,  1,   2,   3,   2,   2,    2,
                                        2,   -1,  3};
        for (int k = 0; k < 27; ++k) {
            CHECK_DBL_EQ(p[k], (float)want[k]);
        }
        CHECK_EQ(s->meshes[0].indices[8], 8);
    }
    scene_destroy(s);
    /* the same in a mesh's triangles and smooth_triangles */
    s = parse_ok("#declare V = <0, 1, 0>;\nmesh { triangle { <0,0,0>, <1,0,0> V }\n"
                 " smooth_triangle { <0,0,0>, <0,0,1>, <1,0,0>,<0,0,1> <0,1,0>, V*0+z } }",
                 NULL, NULL);
    if (s) {
        CHECK_EQ(s->meshes[0].n_triangles, 2);
        CHECK_DBL_EQ(s->meshes[0].positions[7], 1.0f);
        CHECK_DBL_EQ(s->meshes[0].positions[16], 1.0f);
    }
    scene_destroy(s);
}

/* Errors inside a list, at the same place and with the same message whichever path the
 * entries take (the positions are those of the token-by-token parser). */
static void test_list_errors_positions(void) {
#define VV(third) "mesh2 { vertex_vectors { 3,\n  <0, 0, 0>,\n  <1, 0, 0>,\n  " third \
                  " }\n face_indices { 1, <0, 1, 2> } }"
    CHECK_PARSE_ERROR(VV("<0, 1e400, 0>"), BO_ERR_PARSE, 4, 7, "number out of range");
    CHECK_PARSE_ERROR(VV("<0, 1e, 0>"), BO_ERR_PARSE, 4, 7, "exponent has no digits");
    CHECK_PARSE_ERROR(VV("<0, W, 0>"), BO_ERR_PARSE, 4, 7, "undeclared identifier 'W'");
    CHECK_PARSE_ERROR(VV("<1, 0 0>"), BO_ERR_PARSE, 4, 9,
                      "expected ',' or '>' to close the vector opened at 4:3, found number '0'");
    CHECK_PARSE_ERROR(VV("  <1, 0>"), BO_ERR_PARSE, 4, 5, "expected a 3-component vector");
    CHECK_PARSE_ERROR(VV("<1, 0, 0, 0, 0, 0>"), BO_ERR_PARSE, 4, 19, "at most 5 components");
    CHECK_PARSE_ERROR(VV("<1, @, 0>"), BO_ERR_PARSE, 4, 7, "unexpected character '@'");
    CHECK_PARSE_ERROR(VV("<1.2.3, 0, 0>"), BO_ERR_PARSE, 4, 7, "found number '.3'");
    CHECK_PARSE_ERROR(VV("<0x10, 0, 0>"), BO_ERR_PARSE, 4, 5, "identifier 'x10'");
    CHECK_PARSE_ERROR(VV("<0, 1e39, 0>"), BO_ERR_PARSE, 4, 3, "vertex 2 is beyond float range");
    CHECK_PARSE_ERROR(VV("<0, 1, 0>,\n   <0, 0, 1>"), BO_ERR_PARSE, 5, 4,
                      "says 3, but more entries follow (expected '}', found '<')");
    CHECK_PARSE_ERROR(VV("<0, 1, 0>,,"), BO_ERR_PARSE, 4, 13, "found ','");
    CHECK_PARSE_ERROR(VV("#macro M() 1 #end"), BO_ERR_PARSE, 4, 3, "unsupported directive");
    CHECK_PARSE_ERROR("mesh2 { vertex_vectors { 3,\n  <0, 0, 0>,\n  <1, 0, 0>,\n  <0, 1, 0",
                      BO_ERR_PARSE, 4, 11, "found end of file");
    CHECK_PARSE_ERROR("mesh2 { vertex_vectors { 4,\n  <0, 0, 0>,\n  <1, 0, 0>,\n  <0, 1, 0>\n"
                      "   }\n face_indices { 1, <0, 1, 2> } }",
                      BO_ERR_PARSE, 5, 4, "the count at 1:26 says 4, found 3 entries");
    CHECK_PARSE_ERROR("mesh2 { vertex_vectors { 3,\n  <0, 0, 0>,\n  <1, 0, 0>,\n  <0, 1, 0> }\n"
                      " face_indices { 3,\n  <0, 1, 2>,\n     <0, 3, 2>,\n  <0, 1, 2> } }",
                      BO_ERR_PARSE, 7, 6, "index out of range: 3 (the mesh2 has 3 vertices)");
    CHECK_PARSE_ERROR("mesh2 { vertex_vectors { 3, <0, 0, 0>, <1, 0, 0>, <0, 1, 0> }\n"
                      " face_indices { 2, <0, 1, 2>, <0, -1, 2> } }",
                      BO_ERR_PARSE, 2, 31, "index out of range: -1");
    /* after a mesh triangle's last vertex only '}' (or a texture) may follow */
    CHECK_PARSE_ERROR("mesh { triangle { <0, 0, 0>, <1, 0, 0>, <0, 1, 0>, <1, 1, 1> } }",
                      BO_ERR_PARSE, 1, 50, "expected '}' to close triangle opened at 1:8, "
                      "found ','");
#undef VV
}

/* The nesting cap counts a fast-path '<' as the token-by-token parser does. */
static void test_list_nesting_cap(void) {
    scene_parse_options opt;
    scene_parse_options_defaults(&opt);
    opt.max_nesting = 2; /* mesh2 { and vertex_vectors { */
    const char *src = "mesh2 { vertex_vectors { 3,\n  <0, 0, 0>, <1, 0, 0>, <0, 1, 0> }"
                      " face_indices { 1, <0, 1, 2> } }";
    scene *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(scene_parse_string(src, strlen(src), "t.pov", &opt, &s, NULL, &err), BO_ERR_LIMIT);
    CHECK(s == NULL);
    CHECK_EQ(err.line, 2);
    CHECK_EQ(err.column, 3);
    CHECK_CONTAINS(err.message, "nesting deeper than 2 levels");
    opt.max_nesting = 3;
    bo_error_clear(&err);
    CHECK_OK(scene_parse_string(src, strlen(src), "t.pov", &opt, &s, NULL, &err), &err);
    scene_destroy(s);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_normals_normalized_and_zero), BO_TEST(test_zero_normals_once_per_mesh),  BO_TEST(test_flat_threshold),
        BO_TEST(test_float_storage_double_rounding), BO_TEST(test_degenerate_faces),
        BO_TEST(test_smooth_triangles_in_mesh),     BO_TEST(test_count_and_index_errors),
        BO_TEST(test_huge_count_no_big_alloc),      BO_TEST(test_list_fast_path_matches_general),
        BO_TEST(test_list_expressions_and_identifiers), BO_TEST(test_list_errors_positions),
        BO_TEST(test_list_nesting_cap),             BO_TEST(test_normals_huge_components),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
