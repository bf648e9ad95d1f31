/* `bvhopt batch`, run as a child process on a folder of two bundled scenes:
 *   1. --write-baseline: exit 0, the Markdown summary on stdout, the baseline holds both
 *      scenes sorted by name, each scene's artifacts in OUT/<scene>/;
 *   2. --baseline (the same settings): exit 0, every row passes, JUnit with no failure;
 *   3. a baseline edited to a much lower sah_cost_after for demo_gem_trio: exit 1, the
 *      JUnit names that scene (and only it) as a failure;
 *   4. a scene that does not parse next to the two: its row fails, the others still run;
 *   5. usage errors (exit 2) and bad input (exit 1): no DIR, unknown option, bad job
 *      setting, malformed baseline naming the member, a folder without scenes.
 * "povray" as argv[1] runs step 2 with --reference povray instead (skipped without povray,
 * failed without it under CI=true: need_povray.h). */
#include "check.h"
#include "cli_run.h"
#include "need_povray.h"
#include "temp_tree.h"

#include <dirent.h>
#include <sys/stat.h>

static const char *const scene_files[] = {"a_flat_mesh2_shadows.pov", "demo_gem_trio.pov"};

static char scenes_dir[600], out_dir[600];

/* Removes path and, for a folder, everything under it. */

static void copy_file(const char *from, const char *to) {
    char *text = slurp(from);
    FILE *f = fopen(to, "wb");
    CHECK(text != NULL && f != NULL);
    if (text && f) {
        CHECK(fputs(text, f) >= 0);
    }
    if (f) {
        CHECK_EQ(fclose(f), 0);
    }
    free(text);
}

static void setup_scenes(void) {
    snprintf(scenes_dir, sizeof scenes_dir, "%s/scenes", tmp_dir);
    snprintf(out_dir, sizeof out_dir, "%s/out", tmp_dir);
    CHECK_EQ(mkdir(scenes_dir, 0700), 0);
    for (size_t k = 0; k < 2; ++k) {
        char from[600], to[700];
        snprintf(from, sizeof from, "%s/scenes/files/%s", BO_SOURCE_DIR, scene_files[k]);
        snprintf(to, sizeof to, "%s/%s", scenes_dir, scene_files[k]);
        copy_file(from, to);
    }
    /* Not scenes: ignored. */
    char path[700];
    snprintf(path, sizeof path, "%s/notes.txt", scenes_dir);
    copy_file(BO_SOURCE_DIR "/README.md", path);
    snprintf(path, sizeof path, "%s/.hidden.pov", scenes_dir);
    copy_file(BO_SOURCE_DIR "/README.md", path);
}

static run_result run_verbose(const char *const *args, int want) {
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, want);
    if (r.status != want) {
        fprintf(stderr, "stdout: %s\nstderr: %s\n", r.out ? r.out : "", r.err ? r.err : "");
    }
    return r;
}

static json_t *load_json(const char *path) {
    json_error_t jerr;
    json_t *j = json_load_file(path, 0, &jerr);
    if (!j) {
        fprintf(stderr, "%s: %s\n", path, jerr.text);
    }
    CHECK(j != NULL);
    return j;
}

/* The <testcase ...>...</testcase> of scene `name` in xml, or NULL. */
static char *testcase_of(const char *xml, const char *name) {
    char needle[300];
    snprintf(needle, sizeof needle, "name=\"%s\"", name);
    const char *start = strstr(xml, needle);
    const char *end = start ? strstr(start, "</testcase>") : NULL;
    if (!end) {
        return NULL;
    }
    size_t n = (size_t)(end - start);
    char *s = malloc(n + 1);
    memcpy(s, start, n);
    s[n] = '\0';
    return s;
}

static void expect_pass_run(const char *baseline, bool povray) {
    char junit[600], report[600];
    snprintf(junit, sizeof junit, "%s/j.xml", tmp_dir);
    snprintf(report, sizeof report, "%s/r.json", tmp_dir);
    /* Timing is not what is tested here: a loaded machine may render slower. */
    const char *args[] = {"batch",
                          scenes_dir,
                          "--baseline",
                          baseline,
                          "--junit",
                          junit,
                          "--json",
                          report,
                          "--out",
                          out_dir,
                          "--width",
                          "64",
                          "--height",
                          "48",
                          "--time-limit",
                          "0.5",
                          "--threshold-render-min",
                          "100",
                          povray ? "--reference" : NULL,
                          "povray",
                          NULL};
    run_result r = run_verbose(args, 0);
    CHECK_CONTAINS(r.out, "## bvhopt batch: PASS");
    CHECK_CONTAINS(r.out, "2 scenes: 2 pass, 0 warn, 0 fail; against a baseline;");
    run_free(&r);
    char *xml = slurp(junit);
    CHECK_CONTAINS(xml, "<testsuite name=\"bvhopt-batch\" tests=\"2\" failures=\"0\"");
    CHECK(strstr(xml, "<failure") == NULL);
    CHECK_CONTAINS(xml, "name=\"a_flat_mesh2_shadows\"");
    CHECK_CONTAINS(xml, "name=\"demo_gem_trio\"");
    free(xml);
    json_t *j = load_json(report);
    json_t *summary = j ? json_object_get(j, "summary") : NULL;
    CHECK(summary != NULL);
    if (summary) {
        CHECK_STR_EQ(get_str(summary, "verdict"), "pass");
        CHECK_EQ(get_int(summary, "pass"), 2);
    }
    json_t *scenes = j ? json_object_get(j, "scenes") : NULL;
    for (size_t k = 0; k < json_array_size(scenes); ++k) {
        json_t *row = json_array_get(scenes, k);
        CHECK_STR_EQ(get_str(row, "status"), "ok");
        CHECK_EQ(json_is_true(json_object_get(row, "compared")), povray);
        if (povray) {
            CHECK(json_is_true(json_object_get(row, "pass")));
            CHECK_DBL_LE(get_num(row, "mean_error"), 1e-4);
        }
    }
    json_decref(j);
    remove(junit);
    remove(report);
}

static void test_batch(bool povray) {
    char baseline[600], edited[600], junit[600];
    snprintf(baseline, sizeof baseline, "%s/b.json", tmp_dir);
    snprintf(edited, sizeof edited, "%s/b2.json", tmp_dir);
    snprintf(junit, sizeof junit, "%s/j2.xml", tmp_dir);

    /* 1. The baseline. */
    const char *a1[] = {
        "batch",    scenes_dir, "--write-baseline", baseline, "--out", out_dir, "--width", "64",
        "--height", "48",       "--time-limit",     "0.5",    NULL};
    run_result r = run_verbose(a1, 0);
    CHECK_CONTAINS(r.out, "## bvhopt batch: PASS");
    CHECK_CONTAINS(r.out, "no baseline given");
    CHECK_CONTAINS(r.out, "| a_flat_mesh2_shadows | pass | ");
    CHECK_STR_EQ(r.err, "");
    run_free(&r);
    json_t *b = load_json(baseline);
    json_t *scenes = b ? json_object_get(b, "scenes") : NULL;
    CHECK_EQ(json_array_size(scenes), 2);
    if (json_array_size(scenes) == 2) {
        CHECK_STR_EQ(get_str(json_array_get(scenes, 0), "name"), "a_flat_mesh2_shadows");
        CHECK_STR_EQ(get_str(json_array_get(scenes, 1), "name"), "demo_gem_trio");
        CHECK_GT(get_int(json_array_get(scenes, 1), "triangles"), 0);
        CHECK_DBL_GT(get_num(json_array_get(scenes, 1), "sah_cost_after"), 0.0);
    }
    char artifact[700];
    snprintf(artifact, sizeof artifact, "%s/demo_gem_trio/report.json", out_dir);
    struct stat st;
    CHECK(stat(artifact, &st) == 0 && st.st_size > 0);

    /* 2. Against itself. */
    expect_pass_run(baseline, povray);

    /* 3. demo_gem_trio's optimized cost was much lower "yesterday". */
    for (size_t k = 0; k < json_array_size(scenes); ++k) {
        json_t *row = json_array_get(scenes, k);
        if (strcmp(json_string_value(json_object_get(row, "name")), "demo_gem_trio") == 0) {
            double c = json_number_value(json_object_get(row, "sah_cost_after"));
            CHECK_EQ(json_object_set_new(row, "sah_cost_after", json_real(0.5 * c)), 0);
        }
    }
    CHECK_EQ(json_dump_file(b, edited, JSON_INDENT(2)), 0);
    json_decref(b);
    const char *a3[] = {"batch",    scenes_dir, "--baseline",   edited,    "--junit",
                        junit,      "--out",    out_dir,        "--width", "64",
                        "--height", "48",       "--time-limit", "0.5",     NULL};
    r = run_verbose(a3, 1);
    CHECK_CONTAINS(r.out, "## bvhopt batch: FAIL");
    CHECK_CONTAINS(r.out, "| demo_gem_trio | fail | ");
    CHECK_CONTAINS(r.out, "above the baseline");
    CHECK_STR_EQ(r.err, "");
    run_free(&r);
    char *xml = slurp(junit);
    CHECK_CONTAINS(xml, "tests=\"2\" failures=\"1\"");
    char *tc = testcase_of(xml, "demo_gem_trio");
    CHECK_CONTAINS(tc, "<failure type=\"fail\" message=\"sah_cost_after ");
    CHECK_CONTAINS(tc, "(fail &gt; 1%)");
    free(tc);
    tc = testcase_of(xml, "a_flat_mesh2_shadows");
    CHECK(tc != NULL && strstr(tc, "<failure") == NULL);
    free(tc);
    free(xml);
    remove(junit);
    remove(edited);
    remove(baseline);
}

/* A scene that does not parse: its row fails (parse_error), the others run. */
static void test_failed_scene(void) {
    char bad[700], report[600];
    snprintf(bad, sizeof bad, "%s/broken.pov", scenes_dir);
    FILE *f = fopen(bad, "wb");
    CHECK(f != NULL);
    if (f) {
        fputs("#version 3.7;\nmesh2 { vertex_vectors { 1, <0,0,0> }\n", f);
        CHECK_EQ(fclose(f), 0);
    }
    snprintf(report, sizeof report, "%s/r.json", tmp_dir);
    const char *args[] = {"batch",   scenes_dir, "--json",   report, "--out", out_dir,
                          "--width", "32",       "--height", "24",   NULL};
    run_result r = run_verbose(args, 1);
    CHECK_CONTAINS(r.out, "| broken | fail | - | - | - | - | - | - | fail: the scene failed "
                          "(parse_error): ");
    CHECK_CONTAINS(r.out, "| demo_gem_trio | pass | ");
    run_free(&r);
    json_t *j = load_json(report);
    json_t *scenes = j ? json_object_get(j, "scenes") : NULL;
    CHECK_EQ(json_array_size(scenes), 3);
    if (json_array_size(scenes) == 3) {
        json_t *row = json_array_get(scenes, 1);
        CHECK_STR_EQ(get_str(row, "name"), "broken");
        CHECK_STR_EQ(get_str(row, "status"), "failed");
        CHECK_STR_EQ(get_str(row, "fail_reason"), "parse_error");
        CHECK_CONTAINS(get_str(row, "error"), "broken.pov:");
        CHECK_STR_EQ(get_str(json_array_get(scenes, 2), "status"), "ok");
    }
    json_decref(j);
    remove(report);
    remove(bad);
}

static void test_usage(void) {
    const char *no_dir[] = {"batch", NULL};
    expect_error_line(no_dir, 2, "bvhopt: batch: DIR (a folder of .pov scenes) is required");
    const char *unknown[] = {"batch", scenes_dir, "--frobnicate", NULL};
    expect_failure(unknown, 2, "batch: unknown option '--frobnicate'");
    const char *bad_width[] = {"batch", scenes_dir, "--width", "0", NULL};
    expect_failure(bad_width, 2, "batch: --width: ");
    const char *bad_builder[] = {"batch", scenes_dir, "--builder", "magic", NULL};
    expect_failure(bad_builder, 2, "magic");
    const char *bad_th[] = {"batch", scenes_dir, "--threshold-cost-fail", "-1", NULL};
    expect_failure(bad_th, 2, "--threshold-cost-fail must be a number >= 0, got '-1'");
    const char *th_order[] = {"batch", scenes_dir, "--threshold-cost-warn", "5", NULL};
    expect_failure(th_order, 2, "cost_warn_pct 5 is above cost_fail_pct 1");

    char path[600];
    write_tmp("bad.json",
              "{\"format\": \"bvhopt-batch\", \"version\": 1, \"scenes\": [{\"name\": \"x\", "
              "\"status\": \"ok\", \"triangles\": \"many\"}]}",
              path, sizeof path);
    const char *bad_base[] = {"batch", scenes_dir, "--baseline", path, NULL};
    expect_failure(bad_base, 1, "bad.json: scenes[0].triangles: expected an integer");
    write_tmp("bad.json", "{\"format\": ", path, sizeof path);
    expect_failure(bad_base, 1, "bad.json:1:");
    remove(path);
    snprintf(path, sizeof path, "%s/nothing-here.json", tmp_dir);
    expect_failure(bad_base, 1, "nothing-here.json");

    char empty[600];
    snprintf(empty, sizeof empty, "%s/empty", tmp_dir);
    CHECK_EQ(mkdir(empty, 0700), 0);
    const char *no_scenes[] = {"batch", empty, "--out", out_dir, NULL};
    expect_failure(no_scenes, 1, "no .pov scenes in");
    remove(empty);
    const char *help[] = {"batch", "--help", NULL};
    run_result r = run_verbose(help, 0);
    CHECK_CONTAINS(r.out, "usage: bvhopt batch DIR");
    CHECK_CONTAINS(r.out, "--threshold-cost-fail PCT");
    run_free(&r);
}

int main(int argc, char **argv) {
    bool povray = argc == 2 && strcmp(argv[1], "povray") == 0;
    if (povray && !bo_test_find_povray(NULL, 0)) {
        return bo_test_without_povray("bvhopt batch --reference povray");
    }
    if (!cli_run_setup()) {
        return 1;
    }
    setup_scenes();
    test_batch(povray);
    if (!povray) {
        test_failed_scene();
        test_usage();
    }
    CHECK(bo_test_remove_tree(scenes_dir));
    CHECK(bo_test_remove_tree(out_dir));
    cli_run_teardown();
    return bo_test_failures ? 1 : 0;
}
