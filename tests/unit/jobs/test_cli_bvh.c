/* Tree files on the command line: `build -o` and `optimize -o` write the tree, `optimize
 * --start` continues from it (the same tree: the same starting cost, which a fresh
 * build with optimize's default builder would not give), `render --bvh` renders with it
 * and gives the image it gives without, byte for byte, while its report names the
 * stored tree (nodes, SAH cost, builder, collapsed); a file that does not know its
 * builder is reported as "unknown" and `optimize -o` keeps it unknown; a truncated,
 * corrupted, missing or mismatched file, or a collapsed tree for the optimizer, is one
 * "bvhopt: " line and exit 1; misuse is exit 2. Also a one-triangle scene and a flat one.
 * No POV-Ray needed. */
#include "check.h"
#include "cli_run.h"
#include "core/bvh_file.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define SCENES BO_SOURCE_DIR "/scenes/files/"

static char path_a[600], path_b[600];

static const char *tmp(const char *name, char *buf) {
    snprintf(buf, 600, "%s/%s", tmp_dir, name);
    return buf;
}

static long file_size(const char *path) {
    struct stat sb;
    return stat(path, &sb) == 0 ? (long)sb.st_size : -1;
}

static bool same_bytes(const char *a, const char *b) {
    FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
    bool same = fa != NULL && fb != NULL;
    while (same) {
        int ca = fgetc(fa), cb = fgetc(fb);
        same = ca == cb;
        if (ca == EOF || cb == EOF) {
            break;
        }
    }
    if (fa) {
        fclose(fa);
    }
    if (fb) {
        fclose(fb);
    }
    return same;
}

/* The header of the tree file at path (bvh_file_read_info); false when it cannot be read. */
static bool read_info(const char *path, bvh_file_info *info) {
    size_t len = 0;
    char *buf = NULL;
    FILE *f = fopen(path, "rb");
    if (f != NULL && fseek(f, 0, SEEK_END) == 0) {
        long n = ftell(f);
        buf = n > 0 ? malloc((size_t)n) : NULL;
        rewind(f);
        len = buf != NULL ? fread(buf, 1, (size_t)n, f) : 0;
    }
    if (f != NULL) {
        fclose(f);
    }
    bo_error err;
    bo_error_clear(&err);
    bool ok = buf != NULL && bvh_file_read_info(buf, len, info, &err) == BO_OK;
    if (!ok) {
        fprintf(stderr, "  (%s: %s)\n", path, err.message);
    }
    CHECK(ok);
    free(buf);
    return ok;
}

/* A copy of the tree file src at dst whose header says its builder is unknown (the
 * checksum recomputed, so the copy is a valid file). src must not be binned (n_bins 0). */
static void unknown_builder_copy(const char *src, const char *dst) {
    static unsigned char buf[1 << 20];
    FILE *f = fopen(src, "rb");
    size_t len = f != NULL ? fread(buf, 1, sizeof buf, f) : 0;
    if (f != NULL) {
        fclose(f);
    }
    CHECK(len > 100 && len < sizeof buf);
    if (len <= 100 || len >= sizeof buf) {
        return;
    }
    memset(buf + 60, 0xFF, 4); /* builder: 0xFFFFFFFF (bvh_file.h) */
    uint32_t crc = bvh_file_crc32(buf, len - 4);
    for (int k = 0; k < 4; ++k) {
        buf[len - 4 + k] = (unsigned char)(crc >> (8 * k));
    }
    f = fopen(dst, "wb");
    CHECK(f != NULL);
    if (f != NULL) {
        CHECK_EQ(fwrite(buf, 1, len, f), len);
        CHECK_EQ(fclose(f), 0);
    }
}

static void run_ok(const char *const *args) {
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    if (r.status != 0) {
        fprintf(stderr, "  (%s %s: %s)\n", args[0], args[1], r.err ? r.err : "");
    }
    run_free(&r);
}

/* Removes name and its .png preview from the temp folder. */
static void remove_image(const char *name) {
    char p[600], png[600];
    tmp(name, p);
    remove(p);
    snprintf(png, sizeof png, "%.*s.png", (int)(strlen(p) - 4), p);
    remove(png);
}

static void test_build_then_optimize_start(void) {
    char tree[600], tree2[600];
    tmp("bunny.bvh", tree);
    tmp("bunny_opt.bvh", tree2);
    /* A median tree: optimize's own build (sweep) has another cost, so only the stored
     * tree can give the same cost before. */
    json_t *b = run_json(
        (const char *[]){"build", bunny, "--builder", "median", "-o", tree, "--json", NULL});
    json_t *sweep = run_json((const char *[]){"build", bunny, "--json", NULL});
    CHECK_GT(file_size(tree), 0);
    if (b && sweep) {
        CHECK(get_num(b, "sah_cost") != get_num(sweep, "sah_cost"));
    }
    json_decref(sweep);
    /* The stored tree is where optimize starts: its cost before is the build's cost. */
    json_t *o = run_json((const char *[]){"optimize", bunny, "--start", tree, "--max-batches", "10",
                                          "-o", tree2, "--json", NULL});
    if (b && o) {
        CHECK_DBL_EQ(get_num(o, "sah_cost_before"), get_num(b, "sah_cost"));
        CHECK_STR_EQ(get_str(o, "builder"), "median");
        CHECK_DBL_LT(get_num(o, "sah_cost_after"), get_num(o, "sah_cost_before"));
        /* Reading the file is its own phase: nothing was built, and the load is timed. */
        CHECK_DBL_EQ(get_num(o, "build_seconds"), 0.0);
        CHECK_DBL_LT(0.0, get_num(o, "load_seconds"));
    }
    /* And again from the optimized tree: it goes on from where the last run stopped. */
    json_t *o2 = run_json((const char *[]){"optimize", bunny, "--start", tree2, "--max-batches",
                                           "5", "--json", NULL});
    if (o && o2) {
        CHECK_DBL_EQ(get_num(o2, "sah_cost_before"), get_num(o, "sah_cost_after"));
    }
    json_decref(o2);
    json_decref(o);
    json_decref(b);
    /* A binned build keeps its builder and bins in the file. */
    json_t *bb = run_json((const char *[]){"build", bunny, "--builder", "binned", "--bins", "8",
                                           "-o", tree, "--json", NULL});
    json_t *ob = run_json(
        (const char *[]){"optimize", bunny, "--start", tree, "--max-batches", "1", "--json", NULL});
    if (bb && ob) {
        CHECK_STR_EQ(get_str(ob, "builder"), "binned");
        CHECK_EQ(get_int(ob, "bins"), 8);
        CHECK_DBL_EQ(get_num(ob, "sah_cost_before"), get_num(bb, "sah_cost"));
    }
    json_decref(ob);
    json_decref(bb);
    remove(tree);
    remove(tree2);
}

/* A copy of src with its length cut to n (n < 0: unchanged) and byte `flip` (if >= 0)
 * inverted. */
static void damaged_copy(const char *src, const char *dst, long n, long flip) {
    FILE *f = fopen(src, "rb");
    CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    static unsigned char buf[1 << 20];
    size_t len = fread(buf, 1, sizeof buf, f);
    fclose(f);
    if (n >= 0 && (size_t)n < len) {
        len = (size_t)n;
    }
    if (flip >= 0 && (size_t)flip < len) {
        buf[flip] ^= 0xFF;
    }
    f = fopen(dst, "wb");
    CHECK(f != NULL);
    if (f) {
        CHECK_EQ(fwrite(buf, 1, len, f), len);
        CHECK_EQ(fclose(f), 0);
    }
}

static void test_bad_files(void) {
    char tree[600], bad[600], flat[600];
    tmp("good.bvh", tree);
    tmp("bad.bvh", bad);
    tmp("flat.bvh", flat);
    run_ok((const char *[]){"build", bunny, "-o", tree, NULL});
    long n = file_size(tree);
    const long cuts[] = {0, 5, 50, 95, 96, 1000, n / 2, n - 1};
    for (size_t i = 0; i < sizeof cuts / sizeof cuts[0]; ++i) {
        damaged_copy(tree, bad, cuts[i], -1);
        expect_failure((const char *[]){"optimize", bunny, "--start", bad, NULL}, 1,
                       "bad.bvh: truncated");
    }
    damaged_copy(tree, bad, -1, n / 3);
    expect_failure((const char *[]){"optimize", bunny, "--start", bad, NULL}, 1,
                   "bad.bvh: checksum mismatch");
    damaged_copy(tree, bad, -1, 2);
    expect_failure((const char *[]){"optimize", bunny, "--start", bad, NULL}, 1,
                   "bad.bvh: not a bvhopt tree file: bad magic");
    damaged_copy(tree, bad, -1, 12);
    expect_failure((const char *[]){"optimize", bunny, "--start", bad, NULL}, 1,
                   "bad.bvh: unsupported version 254");
    expect_failure((const char *[]){"render", SCENES "a_flat_mesh2_shadows.pov", "-o",
                                    tmp("x.exr", path_a), "--bvh", bad, NULL},
                   1, "bad.bvh: unsupported version");
    expect_failure((const char *[]){"optimize", bunny, "--start", tmp("none.bvh", path_a), NULL}, 1,
                   "none.bvh: cannot open");
    /* A tree of another mesh. */
    run_ok((const char *[]){"build", SCENES "a_flat_mesh2_shadows.pov", "-o", flat, NULL});
    expect_failure((const char *[]){"optimize", bunny, "--start", flat, NULL}, 1,
                   "flat.bvh: the tree is for another mesh");
    expect_failure((const char *[]){"render", SCENES "demo_gem_trio.pov", "-o",
                                    tmp("x.exr", path_a), "--bvh", flat, NULL},
                   1, "the tree is for another mesh");
    /* A collapsed tree renders, but does not optimize. */
    run_ok((const char *[]){"build", SCENES "a_flat_mesh2_shadows.pov", "--collapse", "-o", flat,
                            NULL});
    expect_failure(
        (const char *[]){"optimize", SCENES "a_flat_mesh2_shadows.pov", "--start", flat, NULL}, 1,
        "the optimizer needs one triangle per leaf");
    /* Misuse. */
    expect_failure(
        (const char *[]){"optimize", bunny, "--start", tree, "--builder", "median", NULL}, 2,
        "--builder does not apply with --start");
    expect_failure((const char *[]){"render", SCENES "a_flat_mesh2_shadows.pov", "-o",
                                    tmp("x.exr", path_a), "--bins", "8", "--bvh", flat, NULL},
                   2, "--bins does not apply with --bvh");
    expect_failure((const char *[]){"build", bunny, "-o", NULL}, 2, "-o needs a tree file name");
    expect_failure((const char *[]){"optimize", bunny, "--start", NULL}, 2,
                   "--start needs a tree file name");
    /* A failed run leaves no tree file behind. */
    char never[600];
    expect_failure(
        (const char *[]){"build", tmp("missing.obj", path_b), "-o", tmp("never.bvh", never), NULL},
        1, "missing.obj");
    CHECK_EQ(file_size(never), -1);
    remove(tree);
    remove(bad);
    remove(flat);
}

/* render with and without --bvh: the same image file, byte for byte (the image does not
 * depend on the tree); the --report of the --bvh render describes the stored tree, which
 * the default binned build would not match. */
static void check_render_same(const char *scene, const char *const *build_extra) {
    char tree[600], a[600], b[600], report[600];
    tmp("r.bvh", tree);
    tmp("a.exr", a);
    tmp("b.exr", b);
    tmp("r.json", report);
    const char *args[16] = {"build", scene, "-o", tree};
    size_t n = 4;
    for (size_t i = 0; build_extra[i] != NULL; ++i) {
        args[n++] = build_extra[i];
    }
    args[n] = NULL;
    run_ok(args);
    run_ok((const char *[]){"render", scene, "-o", a, "--width", "40", "--height", "30", NULL});
    run_ok((const char *[]){"render", scene, "-o", b, "--width", "40", "--height", "30", "--bvh",
                            tree, "--report", report, NULL});
    CHECK(file_size(a) > 0 && same_bytes(a, b));
    bvh_file_info info;
    json_t *r = load_report(report);
    const json_t *t = json_object_get(r, "tree");
    if (read_info(tree, &info) && t != NULL) {
        CHECK_EQ(get_int(t, "nodes"), info.n_nodes);
        CHECK_NEAR(get_num(t, "sah_cost"), info.sah_cost, 1e-9 * info.sah_cost);
        const char *names[3] = {"median", "sweep", "binned"};
        CHECK(info.meta.builder < 3);
        if (info.meta.builder < 3) {
            CHECK_STR_EQ(get_str(t, "builder"), names[info.meta.builder]);
        }
        CHECK_STR_EQ(get_str(t, "source"), "file");
        CHECK_EQ(json_is_true(json_object_get(t, "collapsed")), info.meta.collapsed);
    }
    CHECK(t != NULL);
    json_decref(r);
    remove(report);
    remove_image("a.exr");
    remove_image("b.exr");
    remove(tree);
}

/* A file that does not say which builder made its tree: the reports say "unknown" (not
 * the command line's default builder) and `optimize -o` writes it unknown again. */
static void test_unknown_builder(void) {
    const char *scene = SCENES "a_flat_mesh2_shadows.pov";
    char tree[600], unknown[600], out[600], image[600], report[600];
    tmp("known.bvh", tree);
    tmp("unknown.bvh", unknown);
    tmp("unknown_opt.bvh", out);
    tmp("u.exr", image);
    tmp("u.json", report);
    run_ok((const char *[]){"build", scene, "-o", tree, NULL});
    unknown_builder_copy(tree, unknown);
    json_t *o = run_json((const char *[]){"optimize", scene, "--start", unknown, "--max-batches",
                                          "2", "-o", out, "--json", NULL});
    if (o) {
        CHECK_STR_EQ(get_str(o, "builder"), "unknown");
        CHECK(json_object_get(o, "bins") == NULL);
    }
    json_decref(o);
    bvh_file_info info;
    if (read_info(out, &info)) {
        CHECK_EQ(info.meta.builder, BVH_FILE_BUILDER_UNKNOWN);
        CHECK(info.meta.optimized);
    }
    run_ok((const char *[]){"render", scene, "-o", image, "--width", "20", "--height", "15",
                            "--bvh", unknown, "--report", report, NULL});
    json_t *r = load_report(report);
    const json_t *t = json_object_get(r, "tree");
    CHECK(t != NULL);
    if (t) {
        CHECK_STR_EQ(get_str(t, "builder"), "unknown");
    }
    json_decref(r);
    remove(report);
    remove_image("u.exr");
    remove(out);
    remove(unknown);
    remove(tree);
}

static void test_render_with_stored_tree(void) {
    const char *scene = SCENES "a_flat_mesh2_shadows.pov";
    check_render_same(scene, (const char *[]){NULL});
    check_render_same(scene, (const char *[]){"--builder", "median", "--collapse", NULL});
    check_render_same(SCENES "demo_gem_trio.pov", (const char *[]){"--builder", "binned", NULL});
    /* An optimized tree, and optimizing a stored tree inside render. */
    char tree[600], a[600], b[600];
    tmp("o.bvh", tree);
    tmp("a.exr", a);
    tmp("b.exr", b);
    run_ok((const char *[]){"optimize", scene, "--max-batches", "5", "-o", tree, NULL});
    run_ok((const char *[]){"render", scene, "-o", a, "--width", "40", "--height", "30", NULL});
    run_ok((const char *[]){"render", scene, "-o", b, "--width", "40", "--height", "30", "--bvh",
                            tree, "--max-batches", "3", NULL});
    CHECK(same_bytes(a, b));
    remove_image("a.exr");
    remove_image("b.exr");
    remove(tree);
}

/* One triangle (the root is the only node) and a scene flat in y. */
static void test_degenerate_scenes(void) {
    const char *head = "camera { location <0, 3, -4> look_at <0, 0, 0> }\n"
                       "light_source { <2, 6, -3> color rgb <1, 1, 1> }\n";
    char one[2000], flat[2000];
    snprintf(one, sizeof one, "%striangle { <-1, 0, 0>, <1, 0, 0>, <0, 1, 0> }\n", head);
    snprintf(flat, sizeof flat,
             "%smesh2 { vertex_vectors { 6, <-2,0,-2>, <2,0,-2>, <2,0,2>, <-2,0,2>, <0,0,0>, "
             "<1,0,-1> }\n  face_indices { 4, <0,1,4>, <1,2,4>, <2,3,4>, <3,0,5> } }\n",
             head);
    const char *texts[2] = {one, flat};
    const char *names[2] = {"one.pov", "flat.pov"};
    const long nodes[2] = {1, 7};
    for (int k = 0; k < 2; ++k) {
        char scene[600];
        write_tmp(names[k], texts[k], scene, sizeof scene);
        char tree[600];
        tmp("d.bvh", tree);
        json_t *b = run_json((const char *[]){"build", scene, "-o", tree, "--json", NULL});
        if (b) {
            CHECK_EQ(get_int(b, "nodes"), nodes[k]);
        }
        json_decref(b);
        CHECK_EQ(file_size(tree), 96 + 40 * nodes[k] + 4 * (nodes[k] + 1) / 2 + 4);
        check_render_same(scene, (const char *[]){NULL});
        check_render_same(scene, (const char *[]){"--collapse", NULL});
        json_t *o = run_json((const char *[]){"optimize", scene, "--start", tree, "--max-batches",
                                              "2", "--json", NULL});
        json_decref(o);
        remove(tree);
        remove(scene);
    }
}

int main(int argc, char **argv) {
    if (!cli_run_setup()) {
        return 1;
    }
    static const bo_test_case cases[] = {
        BO_TEST(test_build_then_optimize_start), BO_TEST(test_bad_files),
        BO_TEST(test_render_with_stored_tree), BO_TEST(test_unknown_builder),
        BO_TEST(test_degenerate_scenes)};
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    cli_run_teardown();
    return rc;
}
