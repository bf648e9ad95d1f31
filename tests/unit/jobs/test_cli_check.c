/* `bvhopt check`, and .pov scenes read by build, optimize and main: the summary (text and
 * JSON) of the bundled scenes, the camera as resolved, warnings with positions, errors
 * as exactly one "bvhopt: file:line:column: message" line with exit status 1, and -L
 * include folders. */
#include "check.h"
#include "cli_run.h"

#include <sys/stat.h>

static const char *const scene_a = BO_SOURCE_DIR "/scenes/files/a_flat_mesh2_shadows.pov";
static const char *const scene_c = BO_SOURCE_DIR "/scenes/files/c_two_lights_transforms.pov";

/* A small valid scene: two triangles in a mesh2 and one plain triangle. */
static const char *const small_scene =
    "#version 3.7;\nglobal_settings { assumed_gamma 1.0 }\n"
    "camera { location <0, 1, -4> look_at <0, 0, 0> }\n"
    "light_source { <2, 4, -3> color rgb 1 }\n"
    "mesh2 { vertex_vectors { 4, <-1,0,-1>, <1,0,-1>, <1,0,1>, <-1,0,1> }\n"
    "  face_indices { 2, <0,1,2>, <0,2,3> } }\n"
    "triangle { <0,0,0>, <1,1,0>, <0,1,1> }\n";

/* Runs args, expecting exit 1, nothing on stdout and one stderr line that starts with
 * "bvhopt: <file>:<line>:<col>: " and contains needle. */
static void expect_located(const char *const *args, const char *file, int line, int col,
                           const char *needle) {
    char prefix[1024];
    snprintf(prefix, sizeof prefix, "bvhopt: %s:%d:%d: ", file, line, col);
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 1);
    if (r.out && r.err) {
        CHECK_STR_EQ(r.out, "");
        CHECK_EQ(count_lines(r.err), 1);
        if (strncmp(r.err, prefix, strlen(prefix)) != 0) {
            fprintf(stderr, "%s:%d: stderr \"%s\" does not start with \"%s\"\n", __FILE__, __LINE__,
                    r.err, prefix);
            ++bo_test_failures;
        }
        CHECK_CONTAINS(r.err, needle);
    }
    run_free(&r);
}

static void get_vec(const json_t *j, const char *key, double v[3]) {
    const json_t *a = json_object_get(j, key);
    CHECK(json_is_array(a) && json_array_size(a) == 3);
    for (size_t k = 0; k < 3; ++k) {
        v[k] = json_number_value(json_array_get(a, k));
    }
}

static double dot3(const double a[3], const double b[3]) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void test_check_json_scene_a(void) {
    const char *args[] = {"check", scene_a, "--json", NULL};
    json_t *j = run_json(args);
    if (!j) {
        return;
    }
    CHECK_DBL_EQ(get_num(j, "version"), 3.7);
    CHECK_DBL_EQ(get_num(j, "assumed_gamma"), 1.0);
    CHECK_EQ(get_int(j, "objects"), 4);
    CHECK_EQ(get_int(j, "instances"), 4);
    CHECK_EQ(get_int(j, "meshes"), 4);
    CHECK_EQ(get_int(j, "mesh2_meshes"), 3);
    CHECK_EQ(get_int(j, "triangle_meshes"), 1);
    /* ground 2 + box 13 (one degenerate) + pyramid 4 + one plain triangle */
    CHECK_EQ(get_int(j, "triangles"), 20);
    CHECK_EQ(get_int(j, "degenerate_triangles"), 1);
    CHECK_EQ(get_int(j, "lights"), 1);
    CHECK_EQ(get_int(j, "materials"), 4);
    double bg[3];
    get_vec(j, "background", bg);
    CHECK_DBL_EQ(bg[0], 0.1);
    CHECK_DBL_EQ(bg[2], 0.3);

    /* location <3, 4, -6> look_at <0, 0.5, 0> right x*4/3 angle 50, resolved. */
    const json_t *cam = json_object_get(j, "camera");
    CHECK(json_is_true(json_object_get(cam, "given")));
    CHECK_DBL_EQ(get_num(cam, "angle"), 50.0);
    double loc[3], dir[3], up[3], right[3];
    get_vec(cam, "location", loc);
    get_vec(cam, "direction", dir);
    get_vec(cam, "up", up);
    get_vec(cam, "right", right);
    CHECK_DBL_EQ(loc[0], 3.0);
    CHECK_DBL_EQ(loc[2], -6.0);
    const double want[3] = {0.0 - 3.0, 0.5 - 4.0, 0.0 + 6.0};
    double cosine = dot3(dir, want) / sqrt(dot3(dir, dir) * dot3(want, want));
    CHECK_NEAR(cosine, 1.0, 1e-12);
    CHECK_NEAR(sqrt(dot3(right, right)), 4.0 / 3.0, 1e-12);
    CHECK_NEAR(sqrt(dot3(dir, dir)),
               (4.0 / 3.0) / (2.0 * tan(25.0 * 3.14159265358979323846 / 180.0)), 1e-12);
    CHECK_NEAR(dot3(up, dir), 0.0, 1e-12);
    CHECK_NEAR(dot3(right, dir), 0.0, 1e-12);

    CHECK_EQ(get_int(j, "warnings_total"), 1);
    const json_t *w = json_array_get(json_object_get(j, "warnings"), 0);
    CHECK_CONTAINS(get_str(w, "file"), "a_flat_mesh2_shadows.pov");
    CHECK_EQ(get_int(w, "line"), 15);
    CHECK_EQ(get_int(w, "column"), 1);
    CHECK_CONTAINS(get_str(w, "message"), "degenerate");
    json_decref(j);
}

static void test_check_json_default_camera(void) {
    const char *args[] = {"check", scene_c, "--json", NULL};
    json_t *j = run_json(args);
    if (!j) {
        return;
    }
    CHECK_EQ(get_int(j, "objects"), 4);
    CHECK_EQ(get_int(j, "instances"), 5);
    CHECK_EQ(get_int(j, "triangles"), 236);
    CHECK_EQ(get_int(j, "lights"), 2);
    CHECK_EQ(get_int(j, "warnings_total"), 0);
    CHECK_EQ(json_array_size(json_object_get(j, "warnings")), 0);
    const json_t *cam = json_object_get(j, "camera");
    CHECK(json_is_false(json_object_get(cam, "given")));
    CHECK(json_is_null(json_object_get(cam, "look_at")));
    double loc[3], dir[3], right[3];
    get_vec(cam, "location", loc);
    get_vec(cam, "direction", dir);
    get_vec(cam, "right", right);
    CHECK_DBL_EQ(dot3(loc, loc), 0.0);
    CHECK_DBL_EQ(dir[2], 1.0);
    CHECK_DBL_EQ(right[0], 1.33); /* POV-Ray's 1.33, not 4/3 */
    json_decref(j);
}

static void test_check_text(void) {
    const char *args[] = {"check", scene_a, NULL};
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    CHECK_STR_EQ(r.err, "");
    CHECK_CONTAINS(r.out, "version:    3.7, assumed_gamma 1\n");
    CHECK_CONTAINS(r.out, "objects:    4 (4 instances)\n");
    CHECK_CONTAINS(r.out, "meshes:     4 (3 mesh2, 0 mesh, 1 triangle, 0 smooth_triangle)\n");
    CHECK_CONTAINS(r.out, "triangles:  20 (1 degenerate)");
    CHECK_CONTAINS(r.out, "lights:     1 (0 shadowless)\n");
    CHECK_CONTAINS(r.out, "materials:  4\n");
    CHECK_CONTAINS(r.out, "camera:     as resolved, location <3, 4, -6>, direction <");
    CHECK_CONTAINS(r.out, "background: rgb <0.1, 0.2, 0.3>\n");
    CHECK_CONTAINS(r.out, "warnings:   1\n");
    CHECK_CONTAINS(r.out, "a_flat_mesh2_shadows.pov:15:1: mesh2: 1 degenerate face");
    run_free(&r);
}

/* The demo scenes of scenes/files: triangle counts as their comments state, no
 * warnings, a camera, and instances sharing declared meshes where they say so. */
static void test_check_demo_scenes(void) {
    static const struct {
        const char *file;
        long long triangles, stored, lights;
    } demos[] = {
        {"demo_spiral_stairs.pov", 166, 34, 2},
        {"demo_gem_trio.pov", 28, 12, 2},
        {"demo_smooth_torus.pov", 514, 514, 1},
    };
    for (size_t i = 0; i < sizeof demos / sizeof demos[0]; ++i) {
        char path[600];
        snprintf(path, sizeof path, "%s/scenes/files/%s", BO_SOURCE_DIR, demos[i].file);
        const char *args[] = {"check", path, "--json", NULL};
        json_t *j = run_json(args);
        if (!j) {
            continue;
        }
        CHECK_EQ(get_int(j, "triangles"), demos[i].triangles);
        CHECK_EQ(get_int(j, "stored_triangles"), demos[i].stored);
        CHECK_EQ(get_int(j, "lights"), demos[i].lights);
        CHECK_EQ(get_int(j, "warnings_total"), 0);
        CHECK_DBL_EQ(get_num(j, "assumed_gamma"), 1.0);
        CHECK(json_is_true(json_object_get(json_object_get(j, "camera"), "given")));
        json_decref(j);
    }
}

static void test_check_errors(void) {
    char bad[600], counts[600], huge[600], missing[600];
    write_tmp("bad.pov", "#version 3.7;\ncamera { location <0,0,-5> }\n  sphere { 0, 1 }\n", bad,
              sizeof bad);
    const char *bad_args[] = {"check", bad, NULL};
    expect_located(bad_args, bad, 3, 3, "'sphere'");
    const char *bad_json[] = {"check", bad, "--json", NULL};
    expect_located(bad_json, bad, 3, 3, "'sphere'");

    write_tmp("counts.pov",
              "#version 3.7;\nmesh2 {\n  vertex_vectors { 5, <0,0,0>, <1,0,0>, <0,1,0>, <1,1,0> }\n"
              "  face_indices { 1, <0,1,2> }\n}\n",
              counts, sizeof counts);
    const char *count_args[] = {"check", counts, NULL};
    run_result r = run_bvhopt(count_args);
    CHECK_EQ(r.status, 1);
    CHECK_EQ(count_lines(r.err), 1);
    CHECK_CONTAINS(r.err, "says 5");
    char where[700];
    snprintf(where, sizeof where, "bvhopt: %s:3:", counts);
    CHECK_EQ(strncmp(r.err, where, strlen(where)), 0);
    run_free(&r);

    write_tmp("huge.pov", "#version 3.7;\n#declare X = 1e400;\n", huge, sizeof huge);
    const char *huge_args[] = {"check", huge, NULL};
    expect_located(huge_args, huge, 2, 14, "out of range");

    /* No position for a file that cannot be opened: the path and the reason. */
    snprintf(missing, sizeof missing, "%s/none.pov", tmp_dir);
    const char *miss[] = {"check", missing, NULL};
    expect_failure(miss, 1, missing);
    expect_failure(miss, 1, strerror(ENOENT));
    remove(bad);
    remove(counts);
    remove(huge);
}

/* main.pov includes part.inc, found only in the folder given with -L. */
static void test_check_library_paths(void) {
    char lib[600], other[600], part[700], main_pov[600], broken[700];
    snprintf(lib, sizeof lib, "%s/lib", tmp_dir);
    snprintf(other, sizeof other, "%s/other", tmp_dir);
    CHECK_EQ(mkdir(lib, 0700), 0);
    CHECK_EQ(mkdir(other, 0700), 0);
    snprintf(part, sizeof part, "%s/part.inc", lib);
    FILE *f = fopen(part, "wb");
    CHECK(f != NULL);
    if (f) {
        fputs("triangle { <0,0,0>, <1,0,0>, <0,1,0> }\ntriangle { <0,0,1>, <1,0,1>, <0,1,1> }\n",
              f);
        CHECK_EQ(fclose(f), 0);
    }
    write_tmp("main.pov", "#version 3.7;\n#include \"part.inc\"\n", main_pov, sizeof main_pov);

    const char *none[] = {"check", main_pov, NULL};
    expect_located(none, main_pov, 2, 10, "not found");
    const char *args[] = {"check", "-L", other, "-L", lib, main_pov, "--json", NULL};
    json_t *j = run_json(args);
    CHECK_EQ(j ? get_int(j, "triangles") : -1, 2);
    json_decref(j);
    char joined[700];
    snprintf(joined, sizeof joined, "-L%s", lib);
    const char *joined_args[] = {"check", main_pov, joined, "--json", NULL};
    j = run_json(joined_args);
    CHECK_EQ(j ? get_int(j, "triangles") : -1, 2);
    json_decref(j);
    /* build and optimize read the same scene the same way. */
    const char *build_args[] = {"build", main_pov, "-L", lib, "--json", NULL};
    j = run_json(build_args);
    CHECK_EQ(j ? get_int(j, "triangles") : -1, 2);
    json_decref(j);

    /* An error inside the included file is reported at its own position. */
    snprintf(broken, sizeof broken, "%s/part.inc", other);
    f = fopen(broken, "wb");
    CHECK(f != NULL);
    if (f) {
        fputs("// broken\ntriangle { <0,0,0>, <1,0,0> }\n", f);
        CHECK_EQ(fclose(f), 0);
    }
    const char *first[] = {"check", "-L", other, "-L", lib, main_pov, NULL};
    run_result r = run_bvhopt(first);
    CHECK_EQ(r.status, 1);
    CHECK_EQ(count_lines(r.err), 1);
    CHECK_CONTAINS(r.err, "part.inc:2:");
    CHECK_CONTAINS(r.err, other);
    run_free(&r);
    remove(broken);
    remove(part);
    remove(main_pov);
    CHECK_EQ(rmdir(lib), 0);
    CHECK_EQ(rmdir(other), 0);
}

/* --confine: includes must stay inside the scene's folder (after symlinks), as in the
 * service; without it an absolute include is read, as POV-Ray reads it. */
static void test_check_confine(void) {
    char sub[600], part[700], outside[700], link[700], main_pov[700];
    snprintf(sub, sizeof sub, "%s/confined", tmp_dir);
    CHECK_EQ(mkdir(sub, 0700), 0);
    snprintf(part, sizeof part, "%s/part.inc", sub);
    snprintf(outside, sizeof outside, "%s/outside.inc", tmp_dir);
    const char *tri = "triangle { <0,0,0>, <1,0,0>, <0,1,0> }\n";
    const char *files[] = {part, outside};
    for (int i = 0; i < 2; ++i) {
        FILE *f = fopen(files[i], "wb");
        CHECK(f != NULL);
        if (f) {
            fputs(tri, f);
            CHECK_EQ(fclose(f), 0);
        }
    }
    snprintf(link, sizeof link, "%s/up", sub);
    CHECK_EQ(symlink(tmp_dir, link), 0);
    snprintf(main_pov, sizeof main_pov, "%s/main.pov", sub);
    struct {
        const char *include; /* line 2 of main.pov */
        const char *needle;  /* in the confined error; NULL = accepted */
    } cases[] = {
        {"part.inc", NULL},
        {"./part.inc", NULL},
        {outside, "absolute paths are not allowed"},
        {"../outside.inc", "'..' is not allowed"},
        {"up/outside.inc", "through a symlink"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        FILE *f = fopen(main_pov, "wb");
        CHECK(f != NULL);
        if (f) {
            fprintf(f, "#version 3.7;\n#include \"%s\"\n", cases[i].include);
            CHECK_EQ(fclose(f), 0);
        }
        const char *confined[] = {"check", "--confine", main_pov, "--json", NULL};
        const char *plain[] = {"check", main_pov, "--json", NULL};
        if (cases[i].needle == NULL) {
            json_t *j = run_json(confined);
            CHECK_EQ(j ? get_int(j, "triangles") : -1, 1);
            json_decref(j);
        } else {
            const char *text[] = {"check", "--confine", main_pov, NULL};
            expect_located(text, main_pov, 2, 10, cases[i].needle);
        }
        json_t *j = run_json(plain); /* POV-Ray's own rule reads every one of them */
        CHECK_EQ(j ? get_int(j, "triangles") : -1, 1);
        json_decref(j);
    }
    const char *with_lib[] = {"check", "--confine", "-L", tmp_dir, main_pov, NULL};
    expect_failure(with_lib, 2, "--confine");
    remove(main_pov);
    remove(link);
    remove(part);
    remove(outside);
    CHECK_EQ(rmdir(sub), 0);
}

static void test_check_usage(void) {
    enum { U = 2 };
    const char *none[] = {"check", NULL};
    expect_failure(none, U, "missing SCENE");
    const char *no_dir[] = {"check", scene_a, "-L", NULL};
    expect_failure(no_dir, U, "-L needs a folder");
    const char *empty_dir[] = {"check", scene_a, "-L", "", NULL};
    expect_failure(empty_dir, U, "-L needs a folder");
    const char *two[] = {"check", scene_a, scene_c, NULL};
    expect_failure(two, U, "more than one FILE");
    const char *opt[] = {"check", scene_a, "--fast", NULL};
    expect_failure(opt, U, "unknown option '--fast'");
    const char *mesh_lib[] = {"build", bunny, "-L", "/tmp", NULL};
    expect_failure(mesh_lib, U, "-L applies only to a .pov scene");
    const char *main_lib[] = {"main", "-L", "/tmp", NULL};
    expect_failure(main_lib, U, "-L applies only to a .pov scene");
}

/* build, optimize and main take a .pov scene wherever they take a mesh. */
static void test_pov_in_build_optimize_main(void) {
    const char *build_args[] = {"build", scene_c, "--json", NULL};
    json_t *j = run_json(build_args);
    if (j) {
        CHECK_EQ(get_int(j, "triangles"), 236);
        CHECK_EQ(get_int(j, "nodes"), 2 * 236 - 1);
        CHECK_EQ(get_int(j, "degenerate_triangles"), 0);
    }
    json_decref(j);
    char upper[600];
    write_tmp("SMALL.POV", small_scene, upper, sizeof upper);
    const char *upper_args[] = {"build", upper, "--builder", "binned", "--json", NULL};
    j = run_json(upper_args);
    CHECK_EQ(j ? get_int(j, "triangles") : -1, 3);
    json_decref(j);
    const char *opt_args[] = {"optimize", scene_a, "--collapse", "--json", NULL};
    j = run_json(opt_args);
    if (j) {
        CHECK_EQ(get_int(j, "triangles"), 20);
        CHECK_EQ(get_int(j, "degenerate_triangles"), 1);
        CHECK_DBL_LE(get_num(j, "sah_cost_after"), get_num(j, "sah_cost_before"));
    }
    json_decref(j);
    char main_out[700];
    snprintf(main_out, sizeof main_out, "%s/main_small", tmp_dir);
    const char *main_args[] = {"main", "--scene", upper, "--out", main_out, "--reference", "none",
                               NULL};
    run_result r = run_bvhopt(main_args);
    CHECK_EQ(r.status, 0);
    CHECK_STR_EQ(r.err, "");
    CHECK_CONTAINS(r.out, "SMALL.POV (3 triangles)");
    CHECK_CONTAINS(r.out, "SAH collapse, max 8");
    run_free(&r);

    /* A parse error reads the same from every command, "main job" context or not. */
    char bad[600];
    write_tmp("bad_build.pov", "#version 3.7;\n\nmesh2 { vertex_vectors { 1, <0,0,0> }\n}\n", bad,
              sizeof bad);
    const char *bad_build[] = {"build", bad, NULL};
    const char *bad_opt[] = {"optimize", bad, "--json", NULL};
    const char *bad_main[] = {"main", "--scene", bad, "--out", main_out, NULL};
    const char *bad_check[] = {"check", bad, NULL};
    run_result ref = run_bvhopt(bad_check);
    CHECK_EQ(ref.status, 1);
    char prefix[700];
    snprintf(prefix, sizeof prefix, "bvhopt: %s:4:1: ", bad);
    CHECK_EQ(strncmp(ref.err, prefix, strlen(prefix)), 0);
    if (ref.err && ref.err[0]) {
        ref.err[strlen(ref.err) - 1] = '\0';
        expect_error_line(bad_build, 1, ref.err);
        expect_error_line(bad_opt, 1, ref.err);
        expect_error_line(bad_main, 1, ref.err);
    }
    run_free(&ref);
    remove(bad);
    remove(upper);
    remove_flat_dir(main_out);
}

int main(int argc, char **argv) {
    if (!cli_run_setup()) {
        return 1;
    }
    static const bo_test_case cases[] = {
        BO_TEST(test_check_json_scene_a), BO_TEST(test_check_json_default_camera),
        BO_TEST(test_check_text),         BO_TEST(test_check_demo_scenes),
        BO_TEST(test_check_errors),       BO_TEST(test_check_library_paths),
        BO_TEST(test_check_confine),
        BO_TEST(test_check_usage),        BO_TEST(test_pov_in_build_optimize_main),
    };
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    cli_run_teardown();
    return rc || bo_test_failures ? 1 : 0;
}
