/* `bvhopt render` against POV-Ray (needs_povray): one scene per run, named on the command
 * line as "file PATH", "generate KIND" (bvhopt generate output) or "convert MESH" (bvhopt
 * convert output; skipped when the mesh, from ../shared, is absent).
 *   1. --threads 1 --reference povray: exit 0, verdict PASS (section 9), diff.exr written;
 *   2. --threads 2: the same pixels (compared with --reference, the 1-thread EXR);
 *   3. with the optimizer (--max-batches 20): exit 0, "identical": true (the initial and
 *      the optimized tree render the same floats), the same pixels again.
 * The lighter mode "gen KIND SEED SIZE [GENERATE ARGS...]" generates a scene and renders
 * it twice at 320x240 on 2 threads: watertight against POV-Ray (--reference povray),
 * then --intersect povray against the same POV-Ray image; both must exit 0 with verdict
 * PASS. The comparison numbers (and comparison.explained, when the report has it) are
 * printed either way, so that the log shows how far a failing case is.
 * Exits 77 (skipped) when povray is not on PATH; fails then under CI=true (need_povray.h). */
#include "check.h"
#include "cli_run.h"
#include "need_povray.h"

#include <sys/stat.h>

/* The report's comparison shows no difference at all (same pixels after half rounding). */
static void expect_identical(const char *report) {
    json_error_t jerr;
    json_t *j = json_load_file(report, 0, &jerr);
    CHECK(j != NULL);
    json_t *cmp = j ? json_object_get(j, "comparison") : NULL;
    CHECK(cmp != NULL && json_is_object(cmp));
    if (cmp) {
        CHECK_EQ(get_int(cmp, "nwarn"), 0);
        CHECK_DBL_EQ(get_num(cmp, "max_error"), 0.0);
    }
    json_decref(j);
}

static void run_ok(const char *const *args) {
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    if (r.status != 0) {
        fprintf(stderr, "stdout: %s\nstderr: %s\n", r.out ? r.out : "", r.err ? r.err : "");
    }
    run_free(&r);
}

static long long class_count(json_t *explained, const char *cls) {
    json_t *c = json_object_get(explained, cls);
    return c != NULL ? get_int(c, "count") : -1;
}

/* The explaining verdict's class images, written next to the output. */
static void remove_class_images(void) {
    const char *names[] = {"class_artefact.png", "class_tie.png", "class_unexplained.png"};
    char tmp[600];
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i) {
        snprintf(tmp, sizeof tmp, "%s/%s", tmp_dir, names[i]);
        remove(tmp);
    }
}

static void test_render_scene(const char *scene) {
    char o1[600], o2[600], o3[600], rep1[600], rep3[600], tmp[600];
    snprintf(o1, sizeof o1, "%s/t1.exr", tmp_dir);
    snprintf(o2, sizeof o2, "%s/t2.exr", tmp_dir);
    snprintf(o3, sizeof o3, "%s/t3.exr", tmp_dir);
    snprintf(rep1, sizeof rep1, "%s/r1.json", tmp_dir);
    snprintf(rep3, sizeof rep3, "%s/r3.json", tmp_dir);

    const char *a1[] = {"render",      scene,      "-o",       o1,          "--width",
                        "320",         "--height", "240",      "--threads", "1",
                        "--reference", "povray",   "--report", rep1,        NULL};
    run_ok(a1);
    json_t *j = load_report(rep1);
    json_t *cmp = j ? json_object_get(j, "comparison") : NULL;
    CHECK(cmp != NULL && json_is_object(cmp));
    if (cmp) {
        CHECK_STR_EQ(get_str(cmp, "verdict"), "PASS");
        printf("%s: nfail %lld nwarn %lld mean %.3g rms %.3g max %.4g at (%lld, %lld)\n", scene,
               get_int(cmp, "nfail"), get_int(cmp, "nwarn"), get_num(cmp, "mean_error"),
               get_num(cmp, "rms_error"), get_num(cmp, "max_error"), get_int(cmp, "max_x"),
               get_int(cmp, "max_y"));
        CHECK_LE(get_int(cmp, "nfail"), 7);
        CHECK_LE(get_num(cmp, "mean_error"), 1e-4);
    }
    json_t *opt = j ? json_object_get(j, "optimize") : NULL;
    CHECK(opt != NULL && json_is_string(opt) && strcmp(json_string_value(opt), "skipped") == 0);
    json_decref(j);

    /* 2 threads: the image of 1 thread, read back from its EXR as the reference. */
    const char *a2[] = {"render",      scene, "-o",       o2,   "--threads", "2",
                        "--reference", o1,    "--report", rep1, NULL};
    run_ok(a2);
    expect_identical(rep1);

    const char *a3[] = {
        "render", scene,         "-o", o3,         "--threads", "2", "--max-batches",
        "20",     "--reference", o1,   "--report", rep3,        NULL};
    run_ok(a3);
    expect_identical(rep3);
    j = load_report(rep3);
    opt = j ? json_object_get(j, "optimize") : NULL;
    CHECK(opt != NULL && json_is_object(opt));
    if (opt) {
        CHECK(json_is_true(json_object_get(opt, "identical")));
        CHECK_DBL_GT(get_num(opt, "render_seconds_initial"), 0.0);
    }
    json_decref(j);

    /* POV-Ray's own test (--intersect povray): PASS against the same POV-Ray image, the
     * same pixels for 1 and 2 threads, and for the initial and the optimized tree. */
    char o4[600], o5[600], ref[600];
    snprintf(o4, sizeof o4, "%s/t4.exr", tmp_dir);
    snprintf(o5, sizeof o5, "%s/t5.exr", tmp_dir);
    snprintf(ref, sizeof ref, "%s/t1_povray.exr", tmp_dir);
    const char *a4[] = {"render",      scene, "-o",       o4,         "--threads", "1",
                        "--intersect", "povray", "--reference", ref, "--report", rep1, NULL};
    run_ok(a4);
    j = load_report(rep1);
    cmp = j ? json_object_get(j, "comparison") : NULL;
    CHECK(cmp != NULL && json_is_object(cmp));
    if (cmp) {
        CHECK_STR_EQ(get_str(cmp, "verdict"), "PASS");
        printf("%s (povray test): nfail %lld nwarn %lld\n", scene, get_int(cmp, "nfail"),
               get_int(cmp, "nwarn"));
    }
    CHECK_STR_EQ(j ? get_str(j, "intersect") : "", "povray");
    json_decref(j);
    const char *a5[] = {"render",        scene,    "-o",          o5, "--threads", "2",
                        "--max-batches", "20",     "--intersect", "povray",    "--reference",
                        o4,              "--report", rep3,        NULL};
    run_ok(a5);
    expect_identical(rep3);
    j = load_report(rep3);
    opt = j ? json_object_get(j, "optimize") : NULL;
    CHECK(opt != NULL && json_is_object(opt) && json_is_true(json_object_get(opt, "identical")));
    json_decref(j);
    remove(o4);
    remove(o5);
    for (int k = 4; k <= 5; ++k) {
        snprintf(tmp, sizeof tmp, "%s/t%d.png", tmp_dir, k);
        remove(tmp);
    }

    const char *outs[] = {o1, o2, o3};
    for (int i = 0; i < 3; ++i) {
        remove(outs[i]);
        snprintf(tmp, sizeof tmp, "%.*s.png", (int)(strlen(outs[i]) - 4), outs[i]);
        struct stat st;
        CHECK(stat(tmp, &st) == 0 && st.st_size > 0);
        remove(tmp);
    }
    snprintf(tmp, sizeof tmp, "%s/t1_povray.exr", tmp_dir);
    remove(tmp);
    snprintf(tmp, sizeof tmp, "%s/diff.exr", tmp_dir);
    struct stat st;
    CHECK(stat(tmp, &st) == 0 && st.st_size > 0);
    remove(tmp);
    remove(rep1);
    remove(rep3);
    remove_class_images();
}

/* One render of the gen mode: exit 0 and verdict PASS, the numbers printed. */
static void render_and_judge(const char *const *args, const char *report, const char *mode) {
    run_result r = run_bvhopt(args);
    json_t *j = load_report(report);
    json_t *cmp = j ? json_object_get(j, "comparison") : NULL;
    CHECK(cmp != NULL && json_is_object(cmp));
    if (cmp) {
        json_t *raw = json_object_get(cmp, "raw_verdict");
        printf("%s: verdict %s raw_verdict %s nfail %lld nwarn %lld mean %.3g max %.4g\n", mode,
               get_str(cmp, "verdict"), raw && json_is_string(raw) ? json_string_value(raw) : "-",
               get_int(cmp, "nfail"), get_int(cmp, "nwarn"), get_num(cmp, "mean_error"),
               get_num(cmp, "max_error"));
        json_t *ex = json_object_get(cmp, "explained");
        CHECK(ex != NULL && json_is_object(ex));
        if (ex) {
            printf("%s: explained: %lld flagged, %lld artefacts, %lld ties, %lld unexplained "
                   "(nfail %lld nwarn %lld mean %.3g)\n",
                   mode, get_int(ex, "flagged"), class_count(ex, "artefacts"),
                   class_count(ex, "ties"), class_count(ex, "unexplained"), get_int(ex, "nfail"),
                   get_int(ex, "nwarn"), get_num(ex, "mean_error"));
        }
        CHECK_STR_EQ(get_str(cmp, "verdict"), "PASS");
    }
    CHECK_EQ(r.status, 0);
    if (r.status != 0) {
        fprintf(stderr, "%s: stderr: %s\n", mode, r.err ? r.err : "");
    }
    run_free(&r);
    json_decref(j);
}

static void test_render_generated(const char *scene) {
    char out[600], ref[600], rep[600], tmp[600];
    snprintf(out, sizeof out, "%s/g.exr", tmp_dir);
    snprintf(ref, sizeof ref, "%s/g_povray.exr", tmp_dir);
    snprintf(rep, sizeof rep, "%s/g.json", tmp_dir);
    const char *wt[] = {"render",      scene,    "-o",       out, "--width", "320", "--height", "240",
                        "--threads",   "2",      "--reference", "povray", "--report", rep, NULL};
    render_and_judge(wt, rep, "watertight");
    const char *pv[] = {"render",    scene,      "-o",     out,           "--width", "320",
                        "--height",  "240",      "--threads", "2",        "--intersect", "povray",
                        "--reference", ref,      "--report", rep,         NULL};
    render_and_judge(pv, rep, "povray");
    const char *files[] = {out, ref, rep};
    for (int i = 0; i < 3; ++i) {
        remove(files[i]);
    }
    snprintf(tmp, sizeof tmp, "%s/g.png", tmp_dir);
    remove(tmp);
    snprintf(tmp, sizeof tmp, "%s/diff.exr", tmp_dir);
    remove(tmp);
    remove_class_images();
}

/* Usage errors and a scene our parser rejects: one "bvhopt: " line, the right status. */
static void test_usage(void) {
    const char *scene = BO_SOURCE_DIR "/scenes/files/a_flat_mesh2_shadows.pov";
    const char *no_out[] = {"render", scene, NULL};
    expect_error_line(no_out, 2, "bvhopt: render: -o OUT.exr is required");
    const char *not_pov[] = {"render", bunny, "-o", "x.exr", NULL};
    expect_failure(not_pov, 2, "SCENE must be a .pov file");
    const char *bad_threads[] = {"render", scene, "-o", "x.exr", "--threads", "0", NULL};
    expect_failure(bad_threads, 2, "--threads must be an integer in 1..1024");
    char bad[600];
    write_tmp("bad.pov",
              "#version 3.7;\nmesh2 { vertex_vectors { 1, <0,0,0> }\n"
              "face_indices { 1, <0,0,5> } }\n",
              bad, sizeof bad);
    char out[600];
    snprintf(out, sizeof out, "%s/bad.exr", tmp_dir);
    const char *bad_scene[] = {"render", bad, "-o", out, NULL};
    expect_failure(bad_scene, 1, "bad.pov:3:");
    remove(bad);
    /* Its only triangle is degenerate, so dropped: nothing to build a tree over. */
    write_tmp("flat.pov",
              "#version 3.7;\ncamera { location <0,0,-5> look_at <0,0,0> }\n"
              "light_source { <0,5,-5> color rgb 1 }\n"
              "triangle { <0,0,0>, <1,1,1>, <2,2,2> pigment { color rgb 1 } }\n",
              bad, sizeof bad);
    const char *flat[] = {"render", bad, "-o", out, NULL};
    expect_failure(flat, 1, "no triangles to build a BVH over");
    remove(bad);
    const char *bad_inspect[] = {"render", scene, "-o", out, "--inspect", "1,x", NULL};
    expect_failure(bad_inspect, 2, "--inspect needs X,Y");
    const char *bad_obj[] = {"render", scene, "-o", out, "--objective", "fast", NULL};
    expect_failure(bad_obj, 2, "--objective must be sah, sah-ep or rays, got 'fast'");
    const char *bad_rep[] = {"render", scene, "-o", out, "--render-repeat", "0", NULL};
    expect_failure(bad_rep, 2, "--render-repeat must be an integer in 1..100");
    const char *bad_stride[] = {"render", scene, "-o", out, "--sample-stride", "x", NULL};
    expect_failure(bad_stride, 2, "--sample-stride must be an integer in 1..4096");
}

/* The trees in the report: each objective prices both trees on the sample, traces the
 * cheaper one (tree_used), renders both --render-repeat times, and gives the same
 * image; the rays objective never keeps a tree priced above the start. */
static void test_trees_report(void) {
    const char *scene = BO_SOURCE_DIR "/scenes/files/c_two_lights_transforms.pov";
    char out[600], rep[600];
    snprintf(out, sizeof out, "%s/trees.exr", tmp_dir);
    snprintf(rep, sizeof rep, "%s/trees.json", tmp_dir);
    static const char *const objectives[] = {"sah", "rays", "sah-ep"};
    for (int k = 0; k < 3; ++k) {
        const char *args[] = {"render",
                              scene,
                              "-o",
                              out,
                              "--width",
                              "160",
                              "--height",
                              "120",
                              "--max-batches",
                              "40",
                              "--collapse",
                              "--objective",
                              objectives[k],
                              "--render-repeat",
                              "3",
                              "--report",
                              rep,
                              NULL};
        run_ok(args);
        json_t *j = load_report(rep);
        CHECK(j != NULL);
        if (j == NULL) {
            continue;
        }
        json_t *opt = json_object_get(j, "optimize");
        CHECK(json_is_true(json_object_get(opt, "identical")));
        CHECK_STR_EQ(get_str(opt, "objective"), objectives[k]);
        CHECK_EQ(get_int(opt, "render_repeat"), 3);
        json_t *trees = json_object_get(j, "trees");
        json_t *ti = json_object_get(trees, "initial"), *to = json_object_get(trees, "optimized");
        CHECK(json_is_object(ti) && json_is_object(to));
        double ci = get_num(json_object_get(ti, "ray_cost"), "total");
        double co = get_num(json_object_get(to, "ray_cost"), "total");
        CHECK_DBL_GT(ci, 0.0);
        CHECK_DBL_GT(get_num(json_object_get(ti, "ray_cost"), "shadow"), 0.0);
        CHECK_DBL_GT(get_num(ti, "render_seconds"), 0.0);
        CHECK_DBL_GT(get_num(to, "render_seconds"), 0.0);
        CHECK_DBL_EQ(get_num(to, "sah_cost"), get_num(opt, "sah_cost_after"));
        CHECK_STR_EQ(get_str(j, "tree_used"), ci < co ? "initial" : "optimized");
        if (k == 1) {
            CHECK_DBL_LE(co, ci);
        }
        /* 160 x 120, every 8th pixel: 20 x 15 camera rays; checkpoints 0-4, 6, 8, 16, 32
         * and the last (40). */
        json_t *smp = json_object_get(j, "ray_sample");
        CHECK_EQ(get_int(smp, "primary_rays"), 300);
        CHECK_EQ(get_int(smp, "checkpoints"), 10);
        json_decref(j);
    }
    remove(out);
    snprintf(out, sizeof out, "%s/trees.png", tmp_dir);
    remove(out);
    remove(rep);
}

int main(int argc, char **argv) {
    if (argc == 2 && strcmp(argv[1], "usage") == 0) {
        if (!cli_run_setup()) {
            return 1;
        }
        test_usage();
        test_trees_report();
        cli_run_teardown();
        return bo_test_failures ? 1 : 0;
    }
    bool gen_mode = argc >= 5 && strcmp(argv[1], "gen") == 0;
    if (argc != 3 && !gen_mode) {
        fprintf(stderr,
                "usage: %s file PATH | generate KIND | convert MESH | gen KIND SEED SIZE "
                "[GENERATE ARGS...]\n",
                argv[0]);
        return 2;
    }
    if (!bo_test_find_povray(NULL, 0)) {
        return bo_test_without_povray(argv[2]);
    }
    struct stat st;
    if (strcmp(argv[1], "convert") == 0 && stat(argv[2], &st) != 0) {
        printf("SKIP: %s is absent (../shared not set up)\n", argv[2]);
        return BO_TEST_SKIP;
    }
    if (!cli_run_setup()) {
        return 1;
    }
    char scene[600];
    snprintf(scene, sizeof scene, "%s", argv[2]);
    if (gen_mode) {
        snprintf(scene, sizeof scene, "%s/scene.pov", tmp_dir);
        const char *args[32] = {"generate", argv[2], "-o",     scene, "--seed",
                                argv[3],    "--size", argv[4]};
        int n = 8;
        for (int i = 5; i < argc && n < 31; ++i) {
            args[n++] = argv[i];
        }
        args[n] = NULL;
        run_ok(args);
        test_render_generated(scene);
        remove(scene);
        cli_run_teardown();
        return bo_test_failures ? 1 : 0;
    }
    bool made = false;
    if (strcmp(argv[1], "generate") == 0 || strcmp(argv[1], "convert") == 0) {
        snprintf(scene, sizeof scene, "%s/scene.pov", tmp_dir);
        const char *gen[] = {argv[1], argv[2], "-o", scene, NULL};
        run_ok(gen);
        made = true;
    }
    test_render_scene(scene);
    if (made) {
        remove(scene);
    }
    cli_run_teardown();
    return bo_test_failures ? 1 : 0;
}
