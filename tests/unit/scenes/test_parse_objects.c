/* Objects (issue 11): degenerate standalone triangles are dropped with POV-Ray's warning;
 * unions and object { } nest thousands deep without recursion (each deep parse runs on a
 * 256 KiB thread stack), up to a cap that fails at its position; camera and end-of-file
 * positions; POV-Ray's "No objects in scene." warning. */
#include <pthread.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include "parse_util.h"

#define HEAD "#version 3.7;\nglobal_settings { assumed_gamma 1 }\n"
#define HEAD_LINES 2

static scene *parse_w(const char *src, const scene_parse_options *opt, scene_warnings **w) {
    *w = NULL;
    CHECK_OK(scene_warnings_create(w, NULL), NULL);
    return parse_ok(src, opt, *w);
}

/* Warning i is `msg` at t.pov:line:col. */
static void check_warning(const scene_warnings *w, size_t i, uint32_t line, uint32_t col,
                          const char *msg) {
    CHECK_GT(scene_warnings_count(w), i);
    if (scene_warnings_count(w) <= i) {
        return;
    }
    const scene_warning *x = scene_warnings_get(w, i);
    CHECK_STR_EQ(x->file, "t.pov");
    CHECK_EQ(x->line, line);
    CHECK_EQ(x->column, col);
    CHECK_STR_EQ(x->message, msg);
}

/* ---- (a) degenerate standalone triangles -------------------------------------------- */

#define DEGEN_MSG "Degenerate triangle. Please remove."
#define NO_OBJECTS_MSG "No objects in scene."

/* The reproducer: normals on both sides of the plane. Dropped, warned at its
 * keyword. No "No objects in scene.": POV-Ray still has the (never hit) object. */
/* A standalone smooth_triangle's normals through transforms, as POV-Ray does them: a
 * scale renormalizes, rotate and matrix do not (a shear leaves them non-unit). */
static void test_smooth_triangle_normal_transforms(void) {
    static const char *const mods[] = {"scale <1, 2, 3>", "rotate <10, 20, 30>",
                                       "matrix <1,0,0, 2,1,0, 0,0,1, 0,0,0>"};
    for (int k = 0; k < 3; ++k) {
        char src[512];
        snprintf(src, sizeof src,
                 "#version 3.7;\nsmooth_triangle { <0,0,0>, <0.3,0.2,-1>, <1,0,0>, "
                 "<0,0.4,-1>, <0,1,0>, <0.1,0,-1> %s }\n",
                 mods[k]);
        scene *s = parse_ok(src, NULL, NULL);
        if (!s) {
            continue;
        }
        const double *n = s->meshes[0].normals_f64;
        CHECK(n != NULL);
        int n_not_unit = 0;
        for (int c = 0; n != NULL && c < 3; ++c) {
            double len = sqrt(n[3 * c] * n[3 * c] + n[3 * c + 1] * n[3 * c + 1] +
                              n[3 * c + 2] * n[3 * c + 2]);
            if (k < 2) {
                CHECK_NEAR(len, 1.0, 1e-12);
            }
            n_not_unit += fabs(len - 1.0) > 1e-3;
        }
        /* The shear (x' = x + 2y) changes the length of the two normals with an x part. */
        CHECK_EQ(n_not_unit, k == 2 ? 2 : 0);
        scene_destroy(s);
    }
}

static void test_straddling_smooth_triangle_dropped(void) {
    const char *src = HEAD "camera { location <0, 0, -3> look_at <0, 0, 0> }\n"
                           "  smooth_triangle { <-1,0,2>,<0,0,-1>, <1,0,2>,<0,0,1>, "
                           "<0,1.5,2>,<0,0,-1> texture{pigment{color rgb 1}} }\n";
    scene_warnings *w;
    scene *s = parse_w(src, NULL, &w);
    if (s) {
        CHECK_EQ(s->n_objects, 0);
        CHECK_EQ(s->n_instances, 0);
        CHECK_EQ(s->n_meshes, 0);
        CHECK_EQ(scene_warnings_total(w), 1);
        check_warning(w, 0, HEAD_LINES + 2, 3, DEGEN_MSG);
    }
    scene_destroy(s);
    scene_warnings_destroy(w);
}

/* A zero normal, a zero-area smooth_triangle and a zero-area triangle (with modifiers,
 * which are still read) are dropped too; the good triangles between them stay, flagged
 * as they were, and keep their order. */
static void test_degenerates_dropped_good_kept(void) {
    const char *src = HEAD
        "smooth_triangle { <0,0,0>, <0,0,0>, <1,0,0>, <0,0,1>, <0,1,0>, <0,0,1> }\n"
        "triangle { <0,0,0>, <1,0,0>, <0,1,0> }\n"
        "triangle { <0,0,0>, <1,1,1>, <2,2,2> texture { pigment { rgb 1 } } translate x }\n"
        "smooth_triangle { <0,0,0>, <0,0,1>, <1,0,0>, <0,0,1>, <0,1,0>, <0,0,2> }\n"
        "smooth_triangle { <0,0,0>, <0,0,1>, <1,0,0>, <0,0,1>, <2,0,0>, <0,0,1> }\n";
    scene_warnings *w;
    scene *s = parse_w(src, NULL, &w);
    if (s) {
        CHECK_EQ(s->n_objects, 2);
        CHECK_EQ(s->n_instances, 2);
        CHECK_EQ(s->n_meshes, 2);
        if (s->n_meshes == 2) {
            CHECK_EQ(s->meshes[0].kind, SCENE_MESH_TRIANGLE);
            CHECK_EQ(s->meshes[0].tri_flags[0], SCENE_TRI_FLAT);
            CHECK_EQ(s->meshes[1].kind, SCENE_MESH_SMOOTH_TRIANGLE);
            CHECK_EQ(s->meshes[1].tri_flags[0], 0);
            CHECK_DBL_EQ(s->meshes[1].normals_f64[8], 1.0); /* <0,0,2> normalized */
        }
        CHECK_EQ(scene_warnings_total(w), 3);
        check_warning(w, 0, HEAD_LINES + 1, 1, DEGEN_MSG);
        check_warning(w, 1, HEAD_LINES + 3, 1, DEGEN_MSG);
        check_warning(w, 2, HEAD_LINES + 5, 1, DEGEN_MSG);
    }
    scene_destroy(s);
    scene_warnings_destroy(w);
}

/* In a union a dropped triangle still counts as a child (no "at least 2 objects"
 * warning), as in POV-Ray's CSG parser; the union keeps its good child. Declared, it
 * warns once, where it is written, and instancing it places nothing. */
static void test_degenerate_in_union_and_declare(void) {
    const char *src = HEAD "#declare D = triangle { <0,0,0>, <1,0,0>, <1,0,0> }\n"
                           "union {\n"
                           "  triangle { <0,0,0>, <1,0,0>, <0,1,0> }\n"
                           "    triangle { <0,0,0>, <0,0,0>, <0,1,0> }\n"
                           "  object { D }\n"
                           "  translate <0, 0, 5>\n"
                           "}\n"
                           "object { D scale 2 }\n";
    scene_warnings *w;
    scene *s = parse_w(src, NULL, &w);
    if (s) {
        CHECK_EQ(s->n_objects, 1);
        CHECK_EQ(s->n_instances, 1);
        if (s->n_meshes == 1) {
            CHECK_DBL_EQ(s->meshes[0].positions_f64[2], 5.0);
        }
        CHECK_EQ(scene_warnings_total(w), 2);
        check_warning(w, 0, HEAD_LINES + 1, 14, DEGEN_MSG);
        check_warning(w, 1, HEAD_LINES + 4, 5, DEGEN_MSG);
    }
    scene_destroy(s);
    scene_warnings_destroy(w);
}

/* Judged as written: a triangle that only its transform makes degenerate (far out, two
 * corners round to one point) is kept and flagged, as POV-Ray keeps it and never hits
 * it. */
static void test_transform_made_degenerate_kept(void) {
    const char *src = HEAD "triangle { <0,0,0>, <1,0,0>, <0,1,0> translate <1e17, 0, 0> }\n";
    scene_warnings *w;
    scene *s = parse_w(src, NULL, &w);
    if (s) {
        CHECK_EQ(s->n_instances, 1);
        if (s->n_meshes == 1) {
            CHECK_EQ(s->meshes[0].tri_flags[0], SCENE_TRI_FLAT | SCENE_TRI_DEGENERATE);
        }
        CHECK_EQ(scene_warnings_total(w), 0);
    }
    scene_destroy(s);
    scene_warnings_destroy(w);
}

/* ---- "No objects in scene." --------------------------------------------------------- */

/* POV-Ray warns when its object list, which holds the lights too, is empty. */
static void test_no_objects_warning(void) {
    scene_warnings *w;
    /* nothing at all: the warning (at 1:1), then the #version one, POV-Ray's order */
    scene *s = parse_w("", NULL, &w);
    if (s) {
        CHECK_EQ(scene_warnings_total(w), 2);
        check_warning(w, 0, 1, 1, NO_OBJECTS_MSG);
        CHECK_CONTAINS(scene_warnings_get(w, 1)->message, "no #version");
    }
    scene_destroy(s);
    scene_warnings_destroy(w);
    /* a camera and a declared object that is never placed: at the end of the last line */
    s = parse_w(HEAD "camera { location <0, 0, -5> }\n"
                     "#declare T = triangle { <0,0,0>, <1,0,0>, <0,1,0> }\n\n",
                NULL, &w);
    if (s) {
        CHECK_EQ(scene_warnings_total(w), 1);
        check_warning(w, 0, HEAD_LINES + 3, 1, NO_OBJECTS_MSG);
    }
    scene_destroy(s);
    scene_warnings_destroy(w);
    /* a light alone, an object alone, an object with nothing left in it: no warning */
    static const char *const quiet[] = {
        HEAD "light_source { <0, 5, 0> color rgb 1 }",
        HEAD "triangle { <0,0,0>, <1,0,0>, <0,1,0> }",
        HEAD "union { triangle { <0,0,0>, <1,0,0>, <1,0,0> } }",
    };
    for (size_t i = 0; i < sizeof quiet / sizeof quiet[0]; ++i) {
        s = parse_w(quiet[i], NULL, &w);
        if (s) {
            for (size_t k = 0; k < scene_warnings_count(w); ++k) {
                CHECK(strcmp(scene_warnings_get(w, k)->message, NO_OBJECTS_MSG) != 0);
            }
        }
        scene_destroy(s);
        scene_warnings_destroy(w);
    }
}

/* ---- (b) deep nesting ------------------------------------------------------------------ */

typedef struct text {
    char *s;
    size_t n, cap;
} text;

static void put(text *t, const char *s) {
    size_t k = strlen(s);
    if (t->n + k + 1 > t->cap) {
        size_t cap = (t->n + k + 1) * 2;
        char *ns = realloc(t->s, cap);
        CHECK(ns != NULL);
        if (!ns) {
            exit(1);
        }
        t->s = ns;
        t->cap = cap;
    }
    memcpy(t->s + t->n, s, k + 1);
    t->n += k;
}

/* depth unions in one another around one triangle, each translating by x; the innermost
 * and the outermost have a pigment. All on line HEAD_LINES + 1. */
static char *deep_union(uint32_t depth, bool closed) {
    text t = {0};
    put(&t, HEAD);
    for (uint32_t i = 0; i < depth; ++i) {
        put(&t, "union { ");
    }
    put(&t, "triangle { <0, 0, 3>, <1, 0, 3>, <0, 1, 3> } ");
    if (closed) {
        for (uint32_t i = 0; i < depth; ++i) {
            put(&t, i == 0           ? "translate x pigment { rgb <0.25, 0.5, 1> } } "
                    : i + 1 == depth ? "translate x pigment { rgb <0.75, 0.5, 1> } } "
                                     : "translate x } ");
        }
    }
    return t.s;
}

/* The parse runs on a thread of its own with a 256 KiB stack: recursion one frame per
 * level would overflow it at these depths (far sooner under ASan), a heap stack does not. */
typedef struct parse_job {
    const char *src;
    const scene_parse_options *opt;
    scene *s;
    scene_warnings *w;
    bo_error err;
    bo_status st;
} parse_job;

static void *parse_thread(void *arg) {
    parse_job *j = arg;
    j->st = scene_parse_string(j->src, strlen(j->src), "t.pov", j->opt, &j->s, j->w, &j->err);
    return NULL;
}

static bo_status parse_small_stack(parse_job *j) {
    bo_error_clear(&j->err);
    j->s = NULL;
    j->st = BO_ERR_INTERNAL;
    pthread_attr_t attr;
    pthread_t th;
    CHECK_EQ(pthread_attr_init(&attr), 0);
    CHECK_EQ(pthread_attr_setstacksize(&attr, 256 * 1024), 0);
    CHECK_EQ(pthread_create(&th, &attr, parse_thread, j), 0);
    CHECK_EQ(pthread_join(th, NULL), 0);
    CHECK_EQ(pthread_attr_destroy(&attr), 0);
    return j->st;
}

static void check_deep_union(uint32_t depth) {
    char *src = deep_union(depth, true);
    parse_job j = {.src = src};
    CHECK_OK(scene_warnings_create(&j.w, NULL), NULL);
    CHECK_OK(parse_small_stack(&j), &j.err);
    if (j.s) {
        CHECK_EQ(j.s->n_objects, 1);
        CHECK_EQ(j.s->n_instances, 1);
        if (j.s->n_meshes == 1 && j.s->n_instances == 1) {
            /* every level's translate applied, once */
            CHECK_DBL_EQ(j.s->meshes[0].positions_f64[0], (double)depth);
            CHECK_DBL_EQ(j.s->meshes[0].positions_f64[2], 3.0);
            /* the innermost union's texture wins */
            const scene_material *m = &j.s->materials[j.s->instances[0].material_idx];
            CHECK_DBL_EQ(m->pigment[0], 0.25);
        }
        /* each union has one child: POV-Ray's csg warning per level, no version ones */
        CHECK_EQ(scene_warnings_total(j.w), depth);
        const scene_warning *x = scene_warnings_get(j.w, 0);
        CHECK_EQ(x->line, HEAD_LINES + 1);
        CHECK_EQ(x->column, 1 + 8 * (depth - 1)); /* the innermost union closes first */
        CHECK_CONTAINS(x->message, "at least 2 objects");
    }
    scene_destroy(j.s);
    scene_warnings_destroy(j.w);
    free(src);
}

static void test_union_1000_deep(void) {
    check_deep_union(1000);
}

static void test_union_5000_deep(void) {
    check_deep_union(5000);
}

/* object { } and union alternate, with a mesh2 innermost: its blocks count in
 * max_nesting (64) from zero, as they do at top level, whatever the object depth; a
 * declared union placed deep inside, and a #declare met between children, work. */
static void test_mixed_nesting_with_mesh2(void) {
    const uint32_t depth = 3000;
    text t = {0};
    put(&t, HEAD "#declare U = union { triangle { <0,0,0>, <1,0,0>, <0,1,0> }\n"
                 "  triangle { <0,0,1>, <1,0,1>, <0,1,1> } }\n");
    for (uint32_t i = 0; i < depth; ++i) {
        put(&t, i % 2 ? "object { " : "union { object { U } ");
    }
    put(&t, "mesh2 { vertex_vectors { 3, <0,0,0>, <1,0,0>, <0,1,0> } "
            "face_indices { 1, <0, 1, 2> } }\n");
    for (uint32_t i = 0; i < depth; ++i) {
        put(&t, i == depth / 2 ? "#declare Z = 1; } " : "} ");
    }
    parse_job j = {.src = t.s};
    CHECK_OK(parse_small_stack(&j), &j.err);
    if (j.s) {
        CHECK_EQ(j.s->n_objects, 1);
        /* a mesh2 placement plus two triangles per union level */
        CHECK_EQ(j.s->n_instances, 1 + 2 * (depth / 2));
    }
    scene_destroy(j.s);
    free(t.s);
}

/* The cap: max_object_nesting levels parse, one more fails at that level's '{' with
 * BO_ERR_LIMIT; unions and object { } count alike. Default 100000. */
static void test_object_nesting_cap(void) {
    scene_parse_options opt;
    scene_parse_options_defaults(&opt);
    CHECK_EQ(opt.max_object_nesting, 100000);
    opt.max_object_nesting = 10;
    const char *ten = "union { object { union { object { union { object { union { object {\n"
                      "  union { object { triangle { <0,0,0>, <1,0,0>, <0,1,0> } } } } } } }\n"
                      "} } } }\n";
    scene *s = parse_ok(ten, &opt, NULL);
    CHECK(s != NULL);
    scene_destroy(s);
    const char *eleven = "union { object { union { object { union { object { union { object {\n"
                         "  union { object { union { triangle { <0,0,0>, <1,0,0>, <0,1,0> } "
                         "} } } } } } } }\n} } } }\n";
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(scene_parse_string(eleven, strlen(eleven), "t.pov", &opt, &s, NULL, &err),
             BO_ERR_LIMIT);
    CHECK(s == NULL);
    CHECK_STR_EQ(err.file, "t.pov");
    CHECK_EQ(err.line, 2);
    CHECK_EQ(err.column, 26);
    CHECK_STR_EQ(err.message, "objects nested deeper than 10 levels (union and object blocks)");

    /* the default: 100000 levels parse (on the small stack), 100001 do not */
    char *src = deep_union(100000, true);
    parse_job j = {.src = src};
    CHECK_OK(parse_small_stack(&j), &j.err);
    if (j.s && j.s->n_meshes == 1) {
        CHECK_DBL_EQ(j.s->meshes[0].positions_f64[0], 100000.0);
    }
    scene_destroy(j.s);
    free(src);
    src = deep_union(100001, false);
    j = (parse_job){.src = src};
    CHECK_EQ(parse_small_stack(&j), BO_ERR_LIMIT);
    CHECK(j.s == NULL);
    CHECK_EQ(j.err.line, HEAD_LINES + 1);
    CHECK_EQ(j.err.column, 8 * 100000 + 7); /* the '{' of union number 100001 */
    CHECK_CONTAINS(j.err.message, "nested deeper than 100000 levels");
    free(src);
}

/* Deep and unclosed: the error names the innermost union, at the end of the file. */
static void test_deep_union_unclosed(void) {
    char *src = deep_union(2000, false);
    parse_job j = {.src = src};
    CHECK_EQ(parse_small_stack(&j), BO_ERR_PARSE);
    CHECK_EQ(j.err.line, HEAD_LINES + 1);
    CHECK_EQ(j.err.column, (uint32_t)(strlen(src) - strlen(HEAD)) + 1);
    char want[96];
    snprintf(want, sizeof want, "'}' to close union opened at %d:%u, found end of file",
             HEAD_LINES + 1, 1 + 8 * 1999);
    CHECK_CONTAINS(j.err.message, want);
    free(src);
}

/* The expression and block cap (max_nesting) still holds inside deep objects, and an
 * #include inside them is entered and left as anywhere else (its depth cap untouched). */
static void test_caps_inside_deep_objects(void) {
    text t = {0};
    for (int i = 0; i < 500; ++i) {
        put(&t, "union { ");
    }
    put(&t, "triangle { <0,0,0>, <1,0,0>, <0,");
    for (int i = 0; i < 64; ++i) {
        put(&t, "(");
    }
    put(&t, "1");
    for (int i = 0; i < 64; ++i) {
        put(&t, ")");
    }
    put(&t, ", 0> }");
    parse_job j = {.src = t.s};
    CHECK_EQ(parse_small_stack(&j), BO_ERR_LIMIT);
    /* the triangle block and the '<' are 2 levels: the 63rd '(' is one too many */
    CHECK_EQ(j.err.column, 8 * 500 + 33 + 62);
    CHECK_CONTAINS(j.err.message, "nesting deeper than 64 levels");
    free(t.s);

    char dir[] = "/tmp/bo_objs_XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    char path[64];
    snprintf(path, sizeof path, "%s/t.inc", dir);
    FILE *f = fopen(path, "wb");
    CHECK(f != NULL);
    if (!f) {
        return;
    }
    fputs("triangle { <0,0,0>, <1,0,0>, <0,1,0> }\n", f);
    CHECK_EQ(fclose(f), 0);
    text u = {0};
    for (int i = 0; i < 1000; ++i) {
        put(&u, "union { #include \"t.inc\"\n");
    }
    for (int i = 0; i < 1000; ++i) {
        put(&u, "} ");
    }
    scene_parse_options opt;
    scene_parse_options_defaults(&opt);
    opt.base_dir = dir;
    j = (parse_job){.src = u.s, .opt = &opt};
    CHECK_OK(parse_small_stack(&j), &j.err);
    if (j.s) {
        CHECK_EQ(j.s->n_objects, 1);
        CHECK_EQ(j.s->n_instances, 1000);
    }
    scene_destroy(j.s);
    free(u.s);
    CHECK_EQ(unlink(path), 0);
    CHECK_EQ(rmdir(dir), 0);
}

/* ---- (c) camera and end-of-file positions ---------------------------------------------- */

static void test_look_at_positions_and_tolerance(void) {
    /* equal: at the look_at keyword, not the camera's */
    CHECK_PARSE_ERROR("camera {\n  location <1,2,3>\n  look_at <1,2,3>\n}\n", BO_ERR_PARSE, 3,
                      3, "look_at must be at least 1e-5 away from the location");
    /* the last look_at counts, against the final location */
    CHECK_PARSE_ERROR("camera { look_at <0,0,1> location <0,0,2> look_at <0,0,2.000000009> }",
                      BO_ERR_PARSE, 1, 43, "found a distance of 9");
    CHECK_PARSE_ERROR("camera { look_at <1,1,1> location <1,1,1> }", BO_ERR_PARSE, 1, 10,
                      "Camera location and look_at point must be different.");
    /* POV-Ray's tolerance: a squared distance below 1e-10 is refused */
    CHECK_PARSE_ERROR("camera { location <0,0,0> look_at <0,0.99e-5,0> }", BO_ERR_PARSE, 1,
                      27, "look_at");
    scene *s = parse_ok("camera { location <0,0,0> look_at <0,1.01e-5,0> }", NULL, NULL);
    CHECK(s != NULL);
    if (s) {
        CHECK(s->camera.has_look_at);
    }
    scene_destroy(s);
}

static void test_angle_rules(void) {
    /* angle 0 is ignored, an earlier angle with it (only the last one counts) */
    scene *s = parse_ok("camera { angle 60 angle 0 }", NULL, NULL);
    if (s) {
        CHECK(!s->camera.has_angle);
        CHECK_DBL_EQ(s->camera.angle, 0.0);
    }
    scene_destroy(s);
    s = parse_ok("camera { angle 0 angle 60 }", NULL, NULL);
    if (s) {
        CHECK(s->camera.has_angle);
        CHECK_DBL_EQ(s->camera.angle, 60.0);
    }
    scene_destroy(s);
    /* negative and 180 or more: at the value */
    CHECK_PARSE_ERROR("camera {\n angle -1e-9 }", BO_ERR_PARSE, 2, 8,
                      "at least 0 and less than 180 degrees, found -1e-09");
    CHECK_PARSE_ERROR("camera { angle 90 * 2 }", BO_ERR_PARSE, 1, 16, "found 180");
}

/* End of file inside a block: at the end of the last line, LF or CRLF, not one past. */
static void test_eof_inside_block(void) {
    CHECK_PARSE_ERROR(HEAD "mesh2 {\n  vertex_vectors { 3, <0,0,0>, <1,0,0>, <0,1,0> }\n",
                      BO_ERR_PARSE, HEAD_LINES + 2, 50, "found end of file");
    CHECK_PARSE_ERROR("union {\r\n  triangle { <0,0,0>, <1,0,0>, <0,1,0> }\r\n", BO_ERR_PARSE,
                      2, 41, "'}' to close union opened at 1:1, found end of file");
    CHECK_PARSE_ERROR("camera { location <0,0,-1>", BO_ERR_PARSE, 1, 27, "found end of file");
    CHECK_PARSE_ERROR("light_source { <0,0,0>\n\n", BO_ERR_PARSE, 2, 1, "found end of file");
    CHECK_PARSE_ERROR("union { /* a comment\n that ends */\n", BO_ERR_PARSE, 2, 14,
                      "found end of file");
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_smooth_triangle_normal_transforms), BO_TEST(test_straddling_smooth_triangle_dropped),
        BO_TEST(test_degenerates_dropped_good_kept),
        BO_TEST(test_degenerate_in_union_and_declare),
        BO_TEST(test_transform_made_degenerate_kept),
        BO_TEST(test_no_objects_warning),
        BO_TEST(test_union_1000_deep),
        BO_TEST(test_union_5000_deep),
        BO_TEST(test_mixed_nesting_with_mesh2),
        BO_TEST(test_object_nesting_cap),
        BO_TEST(test_deep_union_unclosed),
        BO_TEST(test_caps_inside_deep_objects),
        BO_TEST(test_look_at_positions_and_tolerance),
        BO_TEST(test_angle_rules),
        BO_TEST(test_eof_inside_block),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
