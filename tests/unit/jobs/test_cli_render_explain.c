/* The explaining verdict and the pixel inspector of `bvhopt render` (needs_povray):
 *   1. `generate far` (POV-Ray's float specks and holes, about 560 differing pixels in
 *      watertight mode): the raw metric FAILs, re-tracing with POV-Ray's test explains
 *      all but a few pixels as artefacts, the verdict is PASS, the class image is
 *      written and the 20 worst pixels come with their rays;
 *   2. a real difference (the reference is POV-Ray's render of a scene with one colour
 *      changed) stays unexplained: FAIL, exit 1;
 *   3. --inspect X,Y prints and reports the pixel's ray, and bad values are refused.
 * Exits 77 (skipped) when povray is not on PATH; fails then under CI=true. */
#include "check.h"
#include "cli_run.h"
#include "need_povray.h"

#include <sys/stat.h>

static long long class_count(const json_t *ex, const char *cls) {
    const json_t *c = json_object_get(ex, cls);
    CHECK(c != NULL && json_is_object(c));
    return c != NULL ? get_int(c, "count") : -1;
}

static bool file_exists(const char *dir, const char *name) {
    char path[700];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    struct stat st;
    bool ok = stat(path, &st) == 0 && st.st_size > 0;
    remove(path);
    return ok;
}

static void test_far_is_explained(void) {
    char scene[600], out[600], rep[600];
    snprintf(scene, sizeof scene, "%s/far.pov", tmp_dir);
    snprintf(out, sizeof out, "%s/far.exr", tmp_dir);
    snprintf(rep, sizeof rep, "%s/far.json", tmp_dir);
    const char *gen[] = {"generate", "far", "--seed", "2", "-o", scene, NULL};
    run_result g = run_bvhopt(gen);
    CHECK_EQ(g.status, 0);
    run_free(&g);
    const char *args[] = {"render", scene, "-o", out, "--threads", "2", "--reference",
                          "povray", "--report", rep, NULL};
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    CHECK(r.out != NULL && strstr(r.out, "POV-Ray precision artefacts") != NULL);
    run_free(&r);
    json_t *j = load_report(rep);
    json_t *cmp = j ? json_object_get(j, "comparison") : NULL;
    json_t *ex = cmp ? json_object_get(cmp, "explained") : NULL;
    CHECK(ex != NULL && json_is_object(ex));
    if (ex) {
        long long flagged = get_int(ex, "flagged");
        long long art = class_count(ex, "artefacts"), ties = class_count(ex, "ties");
        long long unexpl = class_count(ex, "unexplained");
        printf("far: raw nfail %lld, flagged %lld: %lld artefacts, %lld ties, %lld unexplained\n",
               get_int(cmp, "nfail"), flagged, art, ties, unexpl);
        CHECK_STR_EQ(get_str(cmp, "raw_verdict"), "FAIL");
        CHECK_GT(get_int(cmp, "nfail"), get_int(cmp, "allowed_fail"));
        CHECK_STR_EQ(get_str(cmp, "verdict"), "PASS");
        CHECK_STR_EQ(get_str(ex, "retraced_with"), "povray");
        CHECK_EQ(flagged, get_int(cmp, "nwarn"));
        CHECK_EQ(art + ties + unexpl, flagged);
        CHECK_GE(10 * art, 9 * flagged);
        CHECK_LE(get_int(ex, "nfail"), get_int(cmp, "allowed_fail"));
        json_t *worst = json_object_get(ex, "worst_pixels");
        CHECK(worst != NULL && json_array_size(worst) == 20);
        double last = 1e30;
        for (size_t i = 0; worst != NULL && i < json_array_size(worst); ++i) {
            json_t *w = json_array_get(worst, i);
            double e = get_num(w, "error");
            CHECK(e <= last);
            last = e;
            json_t *ray = json_object_get(w, "ray");
            CHECK(ray != NULL && json_is_boolean(json_object_get(ray, "hit")));
            CHECK_EQ(get_int(ray, "x"), get_int(w, "x"));
            CHECK_EQ(get_int(ray, "y"), get_int(w, "y"));
        }
        json_t *art_obj = json_object_get(ex, "artefacts");
        CHECK_STR_EQ(get_str(art_obj, "image"), "class_artefact.png");
    }
    CHECK(file_exists(tmp_dir, "class_artefact.png"));
    (void)file_exists(tmp_dir, "class_unexplained.png");
    (void)file_exists(tmp_dir, "class_tie.png");
    json_decref(j);
    const char *left[] = {"far.pov", "far.exr", "far.png", "far.json", "far_povray.exr",
                          "diff.exr"};
    for (size_t i = 0; i < sizeof left / sizeof left[0]; ++i) {
        (void)file_exists(tmp_dir, left[i]);
    }
}

static const char *scene_text(const char *pigment) {
    static char buf[1024];
    snprintf(buf, sizeof buf,
             "#version 3.7;\n"
             "camera { location <0, 1.5, -4> look_at <0, 0.3, 0> }\n"
             "light_source { <3, 5, -4> color rgb 1 }\n"
             "mesh { triangle { <-2, 0, -2>, <2, 0, -2>, <2, 0, 2> }\n"
             "       triangle { <-2, 0, -2>, <2, 0, 2>, <-2, 0, 2> }\n"
             "       texture { pigment { color rgb <0.8, 0.8, 0.8> } } }\n"
             "mesh { triangle { <-0.5, 0, 0>, <0.5, 0, 0>, <0, 1, 0> }\n"
             "       texture { pigment { color rgb %s } } }\n",
             pigment);
    return buf;
}

static void test_real_difference_fails(void) {
    char a[600], b[600], out_a[600], out_b[600], ref[600], rep[600];
    write_tmp("a.pov", scene_text("<1, 0.2, 0.2>"), a, sizeof a);
    write_tmp("b.pov", scene_text("<1, 0.25, 0.2>"), b, sizeof b);
    snprintf(out_a, sizeof out_a, "%s/a.exr", tmp_dir);
    snprintf(out_b, sizeof out_b, "%s/b.exr", tmp_dir);
    snprintf(ref, sizeof ref, "%s/b_povray.exr", tmp_dir);
    snprintf(rep, sizeof rep, "%s/a.json", tmp_dir);
    const char *make_ref[] = {"render", b, "-o", out_b, "--reference", "povray", NULL};
    run_result r = run_bvhopt(make_ref);
    CHECK_EQ(r.status, 0);
    run_free(&r);
    const char *args[] = {"render", a, "-o", out_a, "--reference", ref, "--report", rep, NULL};
    r = run_bvhopt(args);
    CHECK_EQ(r.status, 1);
    CHECK(r.err != NULL && strstr(r.err, "unexplained pixels") != NULL);
    run_free(&r);
    json_t *j = load_report(rep);
    json_t *cmp = j ? json_object_get(j, "comparison") : NULL;
    json_t *ex = cmp ? json_object_get(cmp, "explained") : NULL;
    CHECK(ex != NULL);
    if (ex) {
        CHECK_STR_EQ(get_str(cmp, "verdict"), "FAIL");
        CHECK_EQ(class_count(ex, "artefacts"), 0);
        CHECK_GT(class_count(ex, "unexplained"), 1000);
        CHECK_STR_EQ(get_str(json_object_get(ex, "unexplained"), "image"),
                     "class_unexplained.png");
    }
    json_decref(j);
    CHECK(file_exists(tmp_dir, "class_unexplained.png"));
    const char *left[] = {"a.pov", "b.pov", "a.exr", "a.png", "b.exr", "b.png",
                          "b_povray.exr", "a.json", "diff.exr", "class_tie.png"};
    for (size_t i = 0; i < sizeof left / sizeof left[0]; ++i) {
        (void)file_exists(tmp_dir, left[i]);
    }
}

static void test_inspect(void) {
    char scene[600], out[600], rep[600];
    write_tmp("i.pov", scene_text("<1, 0.2, 0.2>"), scene, sizeof scene);
    snprintf(out, sizeof out, "%s/i.exr", tmp_dir);
    snprintf(rep, sizeof rep, "%s/i.json", tmp_dir);
    /* Pixel (130, 126) sees the ground in the triangle's shadow; (160, 5) sees nothing. */
    const char *args[] = {"render", scene, "-o", out, "--inspect", "130,126", "--report",
                          rep, NULL};
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    CHECK(r.out != NULL && strstr(r.out, "inspect:    pixel (130, 126)") != NULL);
    CHECK(r.out != NULL && strstr(r.out, "  hit:      object 0") != NULL);
    CHECK(r.out != NULL && strstr(r.out, "  light 0:  distance") != NULL);
    CHECK(r.out != NULL && strstr(r.out, "blocked by object 1") != NULL);
    run_free(&r);
    json_t *j = load_report(rep);
    json_t *in = j ? json_object_get(j, "inspect") : NULL;
    CHECK(in != NULL && json_is_object(in));
    if (in) {
        CHECK_EQ(get_int(in, "x"), 130);
        CHECK_EQ(get_int(in, "y"), 126);
        CHECK(json_is_true(json_object_get(in, "hit")));
        CHECK_EQ(get_int(in, "object"), 0);
        json_t *l0 = json_array_get(json_object_get(in, "lights"), 0);
        CHECK(l0 != NULL && json_is_true(json_object_get(l0, "blocked")));
        json_t *b = l0 ? json_object_get(l0, "blocker") : NULL;
        CHECK(b != NULL && get_int(b, "object") == 1);
    }
    json_decref(j);
    const char *sky[] = {"render", scene, "-o", out, "--inspect", "160,5", NULL};
    r = run_bvhopt(sky);
    CHECK_EQ(r.status, 0);
    CHECK(r.out != NULL && strstr(r.out, "  no hit:   background") != NULL);
    run_free(&r);
    const char *outside[] = {"render", scene, "-o", out, "--inspect", "320,0", NULL};
    expect_failure(outside, 2, "--inspect 320,0 is outside the 320 x 240 image");
    const char *garbled[] = {"render", scene, "-o", out, "--inspect", "12", NULL};
    expect_failure(garbled, 2, "--inspect needs X,Y");
    const char *left[] = {"i.pov", "i.exr", "i.png", "i.json"};
    for (size_t i = 0; i < sizeof left / sizeof left[0]; ++i) {
        (void)file_exists(tmp_dir, left[i]);
    }
}

int main(int argc, char **argv) {
    if (!bo_test_find_povray(NULL, 0)) {
        return bo_test_without_povray("the explaining verdict");
    }
    if (!cli_run_setup()) {
        return 1;
    }
    static const bo_test_case cases[] = {BO_TEST(test_far_is_explained),
                                         BO_TEST(test_real_difference_fails),
                                         BO_TEST(test_inspect)};
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    cli_run_teardown();
    return rc;
}
