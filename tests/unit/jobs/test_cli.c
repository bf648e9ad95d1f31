/* The bvhopt program, run as a child process (posix_spawn) with stdout and stderr
 * captured: `build --json` with every builder, collapse, repeat and cost options, the
 * text reports, `main`, help/version, and bad input (exit status, one "bvhopt: " line). */
#include "check.h"
#include "cli_run.h"

/* The keys every build report has, with values that must hold for any tree. */
static void check_common_keys(const json_t *j) {
    CHECK_EQ(get_int(j, "triangles"), BUNNY_TRIANGLES);
    CHECK_EQ(get_int(j, "degenerate_triangles"), 0);
    long long nodes = get_int(j, "nodes"), leaves = get_int(j, "leaves");
    CHECK_EQ(nodes, 2 * leaves - 1);
    CHECK_EQ(get_int(j, "inner_nodes"), leaves - 1);
    long long depth = get_int(j, "depth");
    CHECK_GE(depth, 12); /* ceil(log2(3674)) for any binary tree */
    CHECK_LT(depth, leaves);
    double cost = get_num(j, "sah_cost");
    CHECK(isfinite(cost));
    CHECK_DBL_LT(0.0, cost);
    double build = get_num(j, "build_seconds");
    CHECK_DBL_GE(build, 0.0);
    CHECK_DBL_LT(build, 60.0);
    CHECK_DBL_GE(get_num(j, "import_seconds"), 0.0);
    CHECK_DBL_GE(get_num(j, "collapse_seconds"), 0.0);
    CHECK(json_is_array(json_object_get(j, "build_seconds_all")));
    CHECK_CONTAINS(get_str(j, "file"), "bunny_npm.obj.gz");
}

static void test_build_json_each_builder(void) {
    static const char *const builders[] = {"median", "sweep", "binned"};
    for (size_t b = 0; b < 3; ++b) {
        const char *args[] = {"build", bunny, "--builder", builders[b], "--json", NULL};
        json_t *j = run_json(args);
        if (!j) {
            continue;
        }
        check_common_keys(j);
        CHECK_EQ(get_int(j, "nodes"), 2 * BUNNY_TRIANGLES - 1);
        CHECK_EQ(get_int(j, "leaves"), BUNNY_TRIANGLES);
        CHECK_EQ(get_int(j, "largest_leaf"), 1);
        CHECK_EQ(get_int(j, "max_leaf_size"), 1);
        CHECK_STR_EQ(get_str(j, "leaf_policy"), "one_per_leaf");
        CHECK_STR_EQ(get_str(j, "builder"), builders[b]);
        CHECK_DBL_EQ(get_num(j, "ct"), 3.0);
        CHECK_DBL_EQ(get_num(j, "ci"), 2.0);
        CHECK_DBL_EQ(get_num(j, "collapse_seconds"), 0.0);
        CHECK_EQ(json_array_size(json_object_get(j, "build_seconds_all")), 1);
        if (b == 2) {
            CHECK_EQ(get_int(j, "bins"), 32);
        } else {
            CHECK(json_object_get(j, "bins") == NULL);
        }
        json_decref(j);
    }
}

static void test_build_json_collapse(void) {
    const char *plain_args[] = {"build", bunny, "--json", NULL};
    const char *collapse_args[] = {"build", bunny, "--collapse", "--max-leaf", "4", "--json", NULL};
    json_t *plain = run_json(plain_args);
    json_t *coll = run_json(collapse_args);
    if (plain && coll) {
        check_common_keys(coll);
        CHECK_STR_EQ(get_str(coll, "leaf_policy"), "sah_collapse");
        CHECK_EQ(get_int(coll, "max_leaf_size"), 4);
        CHECK_LE(get_int(coll, "largest_leaf"), 4);
        CHECK_GT(get_int(coll, "largest_leaf"), 1);
        CHECK_LT(get_int(coll, "nodes"), get_int(plain, "nodes"));
        /* A collapse only merges where that is cheaper: the cost cannot go up. */
        CHECK_DBL_LE(get_num(coll, "sah_cost"), get_num(plain, "sah_cost"));
    }
    json_decref(coll);
    json_decref(plain);
    /* The default cap is 8. */
    const char *default_args[] = {"build", bunny, "--collapse", "--json", NULL};
    json_t *def = run_json(default_args);
    if (def) {
        CHECK_EQ(get_int(def, "max_leaf_size"), 8);
        CHECK_LE(get_int(def, "largest_leaf"), 8);
    }
    json_decref(def);
}

static void test_build_json_repeat_and_costs(void) {
    const char *repeat_args[] = {"build",  bunny, "--repeat=3", "--builder=binned",
                                 "--bins", "8",   "--json",     NULL};
    json_t *j = run_json(repeat_args);
    if (j) {
        check_common_keys(j);
        CHECK_EQ(get_int(j, "repeat"), 3);
        CHECK_EQ(get_int(j, "bins"), 8);
        const json_t *all = json_object_get(j, "build_seconds_all");
        CHECK_EQ(json_array_size(all), 3);
        /* The reported time is the median: one of the three, between the other two. */
        double t[3], med = get_num(j, "build_seconds");
        int below = 0, above = 0, equal = 0;
        for (size_t i = 0; i < 3; ++i) {
            t[i] = json_number_value(json_array_get(all, i));
            below += t[i] < med;
            above += t[i] > med;
            equal += t[i] == med;
        }
        CHECK_GE(equal, 1);
        CHECK_LE(below, 1);
        CHECK_LE(above, 1);
    }
    json_decref(j);

    /* Same tree, both constants doubled: exactly twice the cost. */
    const char *base_args[] = {"build", bunny, "--json", NULL};
    const char *double_args[] = {"build", bunny, "--ct", "6", "--ci", "4", "--json", NULL};
    const char *odd_args[] = {"build", bunny, "--ct", "1.5", "--ci=0.25", "--json", NULL};
    json_t *base = run_json(base_args);
    json_t *twice = run_json(double_args);
    json_t *odd = run_json(odd_args);
    if (base && twice && odd) {
        CHECK_DBL_EQ(get_num(twice, "ct"), 6.0);
        CHECK_DBL_EQ(get_num(twice, "ci"), 4.0);
        CHECK_NEAR(get_num(twice, "sah_cost"), 2.0 * get_num(base, "sah_cost"), 1e-12);
        CHECK_DBL_EQ(get_num(odd, "ct"), 1.5);
        CHECK_DBL_EQ(get_num(odd, "ci"), 0.25);
        CHECK_DBL_LT(get_num(odd, "sah_cost"), get_num(base, "sah_cost"));
    }
    json_decref(odd);
    json_decref(twice);
    json_decref(base);
}

static void test_build_text_report(void) {
    const char *args[] = {"build", bunny, "--builder", "median", NULL};
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    CHECK_STR_EQ(r.err, "");
    CHECK_CONTAINS(r.out, "3674 (0 degenerate)");
    CHECK_CONTAINS(r.out, "builder:    median");
    CHECK_CONTAINS(r.out, "7347 nodes");
    CHECK_CONTAINS(r.out, "C_T = 3, C_I = 2, leaves: 1 triangle each");
    run_free(&r);

    const char *coll_args[] = {"build", bunny,  "--collapse", "--max-leaf",
                               "6",     "--ct", "2.5",        NULL};
    r = run_bvhopt(coll_args);
    CHECK_EQ(r.status, 0);
    CHECK_CONTAINS(r.out, "C_T = 2.5, C_I = 2, leaves: SAH collapse, max 6");
    CHECK_CONTAINS(r.out, "collapse ");
    run_free(&r);
}

/* The main job runs the whole pipeline into --out; without POV-Ray in this test the
 * reference is switched off, and the report says so. */
static void test_main_job(void) {
    char out[700], file[800];
    snprintf(out, sizeof out, "%s/main_default", tmp_dir);
    const char *args[] = {"main", "--out", out, "--reference", "none", NULL};
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    CHECK_STR_EQ(r.err, "");
    CHECK_CONTAINS(r.out, "bunny_npm.obj.gz (3674 triangles)");
    CHECK_CONTAINS(r.out, "  building    run ");
    CHECK_CONTAINS(r.out, "  optimizing  run ");
    CHECK_CONTAINS(r.out, "  rendering   run ");
    CHECK_CONTAINS(r.out, "  reference   skipped  no reference asked for");
    CHECK_CONTAINS(r.out, "SAH cost (C_T = 3, C_I = 2, SAH collapse, max 8)");
    CHECK_CONTAINS(r.out, "verdict against POV-Ray: not_compared");
    CHECK_CONTAINS(r.out, "artifacts: image.exr preview.png convergence.json report.json");
    run_free(&r);
    static const char *const names[] = {"image.exr", "preview.png", "report.json",
                                        "convergence.json", "scene.pov"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i) {
        snprintf(file, sizeof file, "%s/%s", out, names[i]);
        CHECK(access(file, R_OK) == 0);
    }
    remove_flat_dir(out);

    const char *scene_args[] = {"main", "--scene", bunny, "--out", out, "--reference", "none",
                                NULL};
    r = run_bvhopt(scene_args);
    CHECK_EQ(r.status, 0);
    CHECK_CONTAINS(r.out, "SAH collapse, max 8");
    run_free(&r);
    remove_flat_dir(out);
    const char *bad_ref[] = {"main", "--reference", "maybe", NULL};
    expect_failure(bad_ref, 2, "reference: expected povray or none");
}

static void test_help_and_version(void) {
    static const char *const forms[] = {"--help", "help", "-h"};
    for (size_t f = 0; f < 3; ++f) {
        const char *args[] = {forms[f], NULL};
        run_result r = run_bvhopt(args);
        CHECK_EQ(r.status, 0);
        CHECK_STR_EQ(r.err, "");
        CHECK_CONTAINS(r.out, "usage: bvhopt COMMAND");
        CHECK_CONTAINS(r.out, "bvhopt build FILE");
        CHECK_CONTAINS(r.out, "bvhopt main [--scene FILE]");
        run_free(&r);
    }
    const char *args[] = {"--version", NULL};
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    CHECK_EQ(strncmp(r.out, "bvhopt ", 7), 0);
    CHECK_EQ(count_lines(r.out), 1);
    run_free(&r);
}

static void test_usage_errors(void) {
    enum { U = 2 };
    const char *none[] = {NULL};
    expect_failure(none, U, "no command");
    const char *unknown[] = {"frobnicate", NULL};
    expect_failure(unknown, U, "unknown command 'frobnicate'");
    const char *no_file[] = {"build", "--json", NULL};
    expect_failure(no_file, U, "missing FILE");
    const char *two_files[] = {"build", bunny, bunny, NULL};
    expect_failure(two_files, U, "more than one FILE");
    const char *builder[] = {"build", bunny, "--builder", "octree", "--json", NULL};
    expect_failure(builder, U, "unknown builder 'octree'");
    const char *no_builder[] = {"build", bunny, "--builder", NULL};
    expect_failure(no_builder, U, "--builder needs a value");
    static const char *const bad_costs[] = {"abc", "-1", "0", "nan", "inf", "3x", ""};
    for (size_t i = 0; i < sizeof bad_costs / sizeof bad_costs[0]; ++i) {
        const char *ct[] = {"build", bunny, "--ct", bad_costs[i], "--json", NULL};
        expect_failure(ct, U, "--ct must be a positive number");
        const char *ci[] = {"build", bunny, "--ci", bad_costs[i], NULL};
        expect_failure(ci, U, "--ci must be a positive number");
    }
    const char *bins_range[] = {"build", bunny, "--builder", "binned", "--bins", "1", NULL};
    expect_failure(bins_range, U, "--bins must be an integer in 2..256");
    const char *bins_sweep[] = {"build", bunny, "--bins", "16", NULL};
    expect_failure(bins_sweep, U, "--bins applies only to --builder binned");
    const char *leaf_alone[] = {"build", bunny, "--max-leaf", "4", NULL};
    expect_failure(leaf_alone, U, "--max-leaf applies only with --collapse");
    const char *leaf_zero[] = {"build", bunny, "--collapse", "--max-leaf", "0", NULL};
    expect_failure(leaf_zero, U, "--max-leaf must be an integer");
    const char *repeat[] = {"build", bunny, "--repeat", "0", NULL};
    expect_failure(repeat, U, "--repeat must be an integer");
    const char *repeat_neg[] = {"build", bunny, "--repeat", "-3", NULL};
    expect_failure(repeat_neg, U, "--repeat must be an integer");
    const char *option[] = {"build", bunny, "--fast", NULL};
    expect_failure(option, U, "unknown option '--fast'");
    const char *main_arg[] = {"main", "--bogus", NULL};
    expect_failure(main_arg, U, "unexpected argument '--bogus'");
}

static void test_input_errors(void) {
    enum { I = 1 };
    char missing[600], nan_obj[600], lines_obj[600], garbage[600];
    snprintf(missing, sizeof missing, "%s/no_such_scene.obj", tmp_dir);
    const char *miss[] = {"build", missing, "--json", NULL};
    expect_failure(miss, I, missing);
    expect_failure(miss, I, strerror(ENOENT));
    write_tmp("nan.obj", "v 0 0 0\nv nan 1 0\nv 0 1 0\nf 1 2 3\n", nan_obj, sizeof nan_obj);
    const char *nan_args[] = {"build", nan_obj, "--json", NULL};
    expect_failure(nan_args, I, "vertex 1 has a non-finite coordinate");
    write_tmp("lines.obj", "v 0 0 0\nv 1 0 0\nl 1 2\n", lines_obj, sizeof lines_obj);
    const char *empty_args[] = {"build", lines_obj, NULL};
    expect_failure(empty_args, I, "no triangles");
    write_tmp("garbage.ply", "this is not\na ply file\n", garbage, sizeof garbage);
    const char *garbage_args[] = {"build", garbage, "--builder", "binned", NULL};
    expect_failure(garbage_args, I, garbage);
    const char *main_missing[] = {"main", "--scene", missing, NULL};
    expect_failure(main_missing, I, missing);
    remove(nan_obj);
    remove(lines_obj);
    remove(garbage);
}

int main(int argc, char **argv) {
    if (!cli_run_setup()) {
        return 1;
    }
    static const bo_test_case cases[] = {
        BO_TEST(test_build_json_each_builder),
        BO_TEST(test_build_json_collapse),
        BO_TEST(test_build_json_repeat_and_costs),
        BO_TEST(test_build_text_report),
        BO_TEST(test_main_job),
        BO_TEST(test_help_and_version),
        BO_TEST(test_usage_errors),
        BO_TEST(test_input_errors),
    };
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    cli_run_teardown();
    return rc || bo_test_failures ? 1 : 0;
}
