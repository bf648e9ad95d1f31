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

int main(int argc, char **argv) {
    setup();
    static const bo_test_case cases[] = {
        BO_TEST(test_search_order), BO_TEST(test_confined),          BO_TEST(test_cycle_and_depth),
        BO_TEST(test_local_scope),  BO_TEST(test_string_without_folder),
    };
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", root);
    if (system(cmd) != 0) {
        fprintf(stderr, "could not remove %s\n", root);
    }
    return rc;
}
