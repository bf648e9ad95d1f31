/* #include: search order, library paths, confinement (absolute, "..", symlinks out),
 * cycles named as a chain, the depth cap, #local scoping. Works in a mkdtemp folder. */


#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include "parse_util.h"

static char root[256];

static void put_file(const char *rel, const char *text) {
    char path[512];
    snprintf(path, sizeof path, "%s/%s", root, rel);
    FILE *f = fopen(path, "wb");
    CHECK(f != NULL);
    if (f) {
        fputs(text, f);
        CHECK_EQ(fclose(f), 0);
    }
}

static void mk(const char *rel) {
    char path[512];
    snprintf(path, sizeof path, "%s/%s", root, rel);
    CHECK_EQ(mkdir(path, 0700), 0);
}

static void link_to(const char *target_abs_rel, const char *rel) {
    char t[512], l[512];
    snprintf(t, sizeof t, "%s/%s", root, target_abs_rel);
    snprintf(l, sizeof l, "%s/%s", root, rel);
    CHECK_EQ(symlink(t, l), 0);
}

static bo_status parse_scene(const char *scene_text, const scene_parse_options *opt,
                             bo_error *err) {
    put_file("s/scene.pov", scene_text);
    char path[512];
    snprintf(path, sizeof path, "%s/s/scene.pov", root);
    scene *s = NULL;
    bo_error_clear(err);
    bo_status st = scene_parse_file(path, opt, &s, NULL, err);
    scene_destroy(s);
    return st;
}

static void setup(void) {
    snprintf(root, sizeof root, "/tmp/bo_incl_XXXXXX");
    CHECK(mkdtemp(root) != NULL);
    mk("s");
    mk("s/sub");
    mk("lib");
    put_file("s/a.inc", "#declare A = 1;\n");
    put_file("lib/a.inc", "#declare A = 2;\n");
    put_file("lib/libonly.inc", "#declare L = 3;\n");
    put_file("s/sub/x.inc", "#declare X = 4;\n");
    put_file("secret.inc", "#declare S = 5;\n");
    link_to("secret.inc", "s/out.inc");
    link_to("s/a.inc", "s/in.inc");
    link_to("lib", "s/libdir");
}

static void test_search_order(void) {
    const char *libs[1];
    char lib[512];
    snprintf(lib, sizeof lib, "%s/lib", root);
    libs[0] = lib;
    scene_parse_options opt;
    scene_parse_options_defaults(&opt);
    opt.library_paths = libs;
    opt.n_library_paths = 1;
    bo_error err;
    /* the scene's folder comes first: A = 1, so the light sits at x = 1 */
    put_file("s/scene.pov", "#include \"a.inc\"\n#include \"libonly.inc\"\n"
                            "light_source { <A, L, 0> }\n");
    char path[512];
    snprintf(path, sizeof path, "%s/s/scene.pov", root);
    scene *s = NULL;
    bo_error_clear(&err);
    CHECK_OK(scene_parse_file(path, &opt, &s, NULL, &err), &err);
    if (s) {
        CHECK_DBL_EQ(s->lights[0].position[0], 1.0);
        CHECK_DBL_EQ(s->lights[0].position[1], 3.0);
    }
    scene_destroy(s);
    /* without the library path, libonly.inc is not found, at the #include position */
    CHECK_EQ(parse_scene("\n  #include \"libonly.inc\"\n", NULL, &err), BO_ERR_NOT_FOUND);
    CHECK_EQ(err.line, 2);
    CHECK_EQ(err.column, 12);
    CHECK_CONTAINS(err.message, "libonly.inc");
}

static void test_confined(void) {
    scene_parse_options opt;
    scene_parse_options_defaults(&opt);
    opt.confined = true;
    bo_error err;
    CHECK_EQ(parse_scene("#include \"a.inc\" #include \"sub/x.inc\" #include \"in.inc\"\n", &opt,
                         &err),
             BO_OK);
    CHECK_EQ(parse_scene("#include \"/etc/hostname\"\n", &opt, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "absolute paths are not allowed");
    CHECK_EQ(err.column, 10);
    CHECK_EQ(parse_scene("#include \"sub/../../secret.inc\"\n", &opt, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "'..' is not allowed");
    CHECK_EQ(parse_scene("#include \"out.inc\"\n", &opt, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "outside the scene folder");
    CHECK_EQ(parse_scene("#include \"libdir/a.inc\"\n", &opt, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "outside the scene folder");
    /* not confined, the same symlink is followed */
    CHECK_EQ(parse_scene("#include \"out.inc\"\n", NULL, &err), BO_OK);
}

static void test_cycle_and_depth(void) {
    put_file("s/c1.inc", "#include \"c2.inc\"\n");
    put_file("s/c2.inc", "\n#include \"c1.inc\"\n");
    bo_error err;
    CHECK_EQ(parse_scene("#include \"c1.inc\"\n", NULL, &err), BO_ERR_PARSE);
    CHECK_CONTAINS(err.message, "include cycle: ");
    CHECK_CONTAINS(err.message, "scene.pov -> ");
    CHECK_CONTAINS(err.message, "c1.inc -> ");
    CHECK_CONTAINS(err.message, "c2.inc -> ");
    CHECK_EQ(err.line, 2); /* in c2.inc, where the cycle closes */
    CHECK_CONTAINS(err.file, "c2.inc");
    for (int i = 0; i < 20; ++i) {
        char name[64], text[64];
        snprintf(name, sizeof name, "s/d%d.inc", i);
        snprintf(text, sizeof text, "#include \"d%d.inc\"\n", i + 1);
        put_file(name, text);
    }
    put_file("s/d20.inc", "");
    CHECK_EQ(parse_scene("#include \"d0.inc\"\n", NULL, &err), BO_ERR_LIMIT);
    CHECK_CONTAINS(err.message, "nested deeper than 16");
}

static void test_local_scope(void) {
    put_file("s/loc.inc", "#local Lo = 1;\n#declare Gl = 2;\n");
    bo_error err;
    CHECK_EQ(parse_scene("#include \"loc.inc\"\nlight_source { <Gl, 0, 0> }\n", NULL, &err), BO_OK);
    CHECK_EQ(parse_scene("#include \"loc.inc\"\nlight_source { <Lo, 0, 0> }\n", NULL, &err),
             BO_ERR_PARSE);
    CHECK_CONTAINS(err.message, "undeclared identifier 'Lo'");
}

static void test_string_without_folder(void) {
    CHECK_PARSE_ERROR("#include \"a.inc\"", BO_ERR_NOT_FOUND, 1, 10, "no folder");
    scene *s = parse_ok("#include \"colors.inc\" light_source { 0 color Orange }", NULL, NULL);
    if (s) {
        CHECK_DBL_EQ(s->lights[0].colour[1], 0.5);
    }
    scene_destroy(s);
}

/* An #include in the middle of a mesh2 list (as POV-Ray allows): entries from the file
 * between the plain ones, a list that ends in the file, errors placed in the file. */
static void test_include_inside_list(void) {
    put_file("s/mid.inc", ", <7, 8, 9>,\n  <10, 11, 12>\n");
    put_file("s/bad.inc", "\n  <1, 2 3>\n");
    char path[512];
    snprintf(path, sizeof path, "%s/s/scene.pov", root);
    put_file("s/scene.pov", "mesh2 { vertex_vectors { 4,\n  <1, 2, 3>\n#include \"mid.inc\"\n"
                            "  , <4, 5, 6> }\n face_indices { 1, <0, 1, 3> } }\n");
    scene *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_parse_file(path, NULL, &s, NULL, &err), &err);
    if (s) {
        static const float want[12] = {1, 2, 3, 7, 8, 9, 10, 11, 12, 4, 5, 6};
        CHECK(memcmp(s->meshes[0].positions, want, sizeof want) == 0);
    }
    scene_destroy(s);
    CHECK_EQ(parse_scene("mesh2 { vertex_vectors { 3,\n  <1, 2, 3>,\n#include \"bad.inc\"\n"
                         "  <4, 5, 6> }\n face_indices { 1, <0, 1, 2> } }\n",
                         NULL, &err),
             BO_ERR_PARSE);
    CHECK_CONTAINS(err.file, "bad.inc");
    CHECK_EQ(err.line, 2);
    CHECK_EQ(err.column, 9);
    CHECK_CONTAINS(err.message, "to close the vector opened at 2:3, found number '3'");
}

/* Reading the scene file: a large one (read in one piece, into huge pages where Linux
 * has them) parses as a small one does, and max_file_bytes still cuts it off. */
static void test_large_file_and_limit(void) {
    enum { N_VERT = 200000 };
    char path[512];
    snprintf(path, sizeof path, "%s/s/big.pov", root);
    FILE *f = fopen(path, "wb");
    CHECK(f != NULL);
    if (!f) {
        return;
    }
    fprintf(f, "mesh2 { vertex_vectors { %d,\n", N_VERT);
    for (int i = 0; i < N_VERT; ++i) {
        fprintf(f, "    <%d.125, -%d.5, %de-3>,\n", i, i % 977, i % 31);
    }
    fprintf(f, "  }\n  face_indices { 1, <0, 1, %d> }\n}\n", N_VERT - 1);
    long size = ftell(f);
    CHECK_EQ(fclose(f), 0);
    CHECK_GT(size, 4 << 20);
    scene *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_parse_file(path, NULL, &s, NULL, &err), &err);
    if (s) {
        const float *pos = s->meshes[0].positions;
        int i = N_VERT - 1;
        CHECK_EQ(s->meshes[0].n_vertices, N_VERT);
        CHECK_DBL_EQ(pos[3 * i], (float)(i + 0.125));
        CHECK_DBL_EQ(pos[3 * i + 1], (float)-(i % 977 + 0.5));
        CHECK_DBL_EQ(pos[3 * i + 2], (float)((i % 31) * 1e-3));
    }
    scene_destroy(s);
    scene_parse_options opt;
    scene_parse_options_defaults(&opt);
    opt.max_file_bytes = (uint64_t)size - 1;
    bo_error_clear(&err);
    CHECK_EQ(scene_parse_file(path, &opt, &s, NULL, &err), BO_ERR_LIMIT);
    CHECK(s == NULL);
    char want[64];
    snprintf(want, sizeof want, "big.pov: larger than %ld bytes", size - 1);
    CHECK_CONTAINS(err.message, want);
    opt.max_file_bytes = (uint64_t)size;
    bo_error_clear(&err);
    CHECK_OK(scene_parse_file(path, &opt, &s, NULL, &err), &err);
    scene_destroy(s);
    opt.max_file_bytes = 100;
    bo_error_clear(&err);
    CHECK_EQ(scene_parse_file(path, &opt, &s, NULL, &err), BO_ERR_LIMIT);
    CHECK_CONTAINS(err.message, "big.pov: larger than 100 bytes");
}

int main(int argc, char **argv) {
    setup();
    static const bo_test_case cases[] = {
        BO_TEST(test_search_order), BO_TEST(test_confined),          BO_TEST(test_cycle_and_depth),
        BO_TEST(test_local_scope),  BO_TEST(test_string_without_folder),
        BO_TEST(test_include_inside_list), BO_TEST(test_large_file_and_limit),
    };
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", root);
    if (system(cmd) != 0) {
        fprintf(stderr, "could not remove %s\n", root);
    }
    return rc;
}
