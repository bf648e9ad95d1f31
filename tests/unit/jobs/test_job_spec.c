/* job_spec: defaults, JSON in (every member, unknown members, wrong types, bounds), query
 * parameters in, and the canonical JSON out (round trip, same meaning -> same text). */
#include "check.h"
#include "jobs/job_spec.h"

#include <stdlib.h>
#include <string.h>

static bo_status from_json(const char *text, job_spec *spec, bo_error *err) {
    bo_error_clear(err);
    return job_spec_from_json(text, strlen(text), spec, err);
}

static void test_defaults(void) {
    job_spec s;
    job_spec_defaults(&s);
    CHECK_EQ(s.width, 640);
    CHECK_EQ(s.height, 480);
    CHECK(s.optimize && s.collapse && !s.reference_povray);
    CHECK_EQ(s.max_leaf, 8);
    CHECK_EQ(s.priority, 50);
    CHECK_DBL_EQ(s.batch_fraction, 0.01);
    CHECK_DBL_EQ(s.time_limit, 10.0);
    CHECK_EQ((int)s.builder, (int)BVH_BUILDER_SWEEP);
}

static void test_json_every_member(void) {
    const char *text =
        "{\"scene\":\"demo_gem_trio\",\"render\":{\"width\":64,\"height\":48,\"threads\":2},"
        "\"bvh\":{\"builder\":\"binned\",\"bins\":16,\"ct\":1.5,\"ci\":1,\"optimize\":false,"
        "\"select\":\"random\",\"batch\":0.05,\"converge\":7,\"seed\":99,\"collapse\":false,"
        "\"max_leaf\":4},\"limits\":{\"time_limit\":2.5,\"max_batches\":30,"
        "\"target_cost\":70,\"wall_seconds\":60},\"reference\":\"povray\",\"priority\":90}";
    job_spec s;
    bo_error err;
    CHECK_OK(from_json(text, &s, &err), &err);
    CHECK_STR_EQ(s.scene, "demo_gem_trio");
    CHECK_EQ(s.width, 64);
    CHECK_EQ(s.height, 48);
    CHECK_EQ(s.threads, 2);
    CHECK_EQ((int)s.builder, (int)BVH_BUILDER_BINNED);
    CHECK_EQ(s.bins, 16);
    CHECK_DBL_EQ(s.cost.ct, 1.5);
    CHECK_DBL_EQ(s.cost.ci, 1.0);
    CHECK(!s.optimize && !s.collapse && s.reference_povray);
    CHECK_EQ((int)s.select, (int)BVH_SELECT_RANDOM);
    CHECK_DBL_EQ(s.batch_fraction, 0.05);
    CHECK_EQ(s.converge, 7);
    CHECK_EQ(s.seed, 99);
    CHECK_EQ(s.max_leaf, 4);
    CHECK_DBL_EQ(s.time_limit, 2.5);
    CHECK_EQ(s.max_batches, 30);
    CHECK_DBL_EQ(s.target_cost, 70.0);
    CHECK_DBL_EQ(s.wall_seconds, 60.0);
    CHECK_EQ(s.priority, 90);
}

static void expect_bad(const char *text, bo_status want, const char *needle) {
    job_spec s;
    bo_error err;
    CHECK_EQ(from_json(text, &s, &err), want);
    CHECK_CONTAINS(err.message, needle);
}

static void test_json_rejects(void) {
    expect_bad("{", BO_ERR_PARSE, "invalid JSON");
    expect_bad("[1]", BO_ERR_INVALID_ARG, "expected an object");
    expect_bad("{}", BO_ERR_INVALID_ARG, "scene: required");
    expect_bad("{\"scene\":\"../../etc/passwd\"}", BO_ERR_INVALID_ARG, "scene: expected");
    expect_bad("{\"scene\":\"Bunny\"}", BO_ERR_INVALID_ARG, "scene: expected");
    expect_bad("{\"scene\":\"a\",\"colour\":1}", BO_ERR_INVALID_ARG, "unknown member 'colour'");
    expect_bad("{\"scene\":\"a\",\"render\":{\"depth\":1}}", BO_ERR_INVALID_ARG,
               "unknown member 'render.depth'");
    expect_bad("{\"scene\":\"a\",\"render\":3}", BO_ERR_INVALID_ARG, "render: expected an object");
    expect_bad("{\"scene\":\"a\",\"render\":{\"width\":0}}", BO_ERR_INVALID_ARG,
               "render.width: expected an integer in [1, 16384]");
    expect_bad("{\"scene\":\"a\",\"render\":{\"width\":16385}}", BO_ERR_INVALID_ARG,
               "render.width");
    expect_bad("{\"scene\":\"a\",\"render\":{\"width\":64.5}}", BO_ERR_INVALID_ARG, "render.width");
    expect_bad("{\"scene\":\"a\",\"render\":{\"width\":\"64\"}}", BO_ERR_INVALID_ARG,
               "render.width: expected a number");
    expect_bad("{\"scene\":\"a\",\"bvh\":{\"batch\":0}}", BO_ERR_INVALID_ARG,
               "bvh.batch: expected a number in (0, 1]");
    expect_bad("{\"scene\":\"a\",\"bvh\":{\"builder\":\"octree\"}}", BO_ERR_INVALID_ARG,
               "one of median, sweep, binned");
    expect_bad("{\"scene\":\"a\",\"bvh\":{\"optimize\":1}}", BO_ERR_INVALID_ARG, "true or false");
    expect_bad("{\"scene\":\"a\",\"limits\":{\"time_limit\":-1}}", BO_ERR_INVALID_ARG,
               "limits.time_limit");
    expect_bad("{\"scene\":\"a\",\"priority\":101}", BO_ERR_INVALID_ARG, "priority");
    expect_bad("{\"scene\":\"a\",\"reference\":\"idiff\"}", BO_ERR_INVALID_ARG, "povray or none");
    expect_bad("{\"scene\":\"a\",\"render\":{\"intersect\":\"exact\"}}", BO_ERR_INVALID_ARG,
               "render.intersect: expected watertight or povray");
    expect_bad("{\"scene\":\"a\",\"scene\":\"b\"}", BO_ERR_PARSE, "duplicate");
}

static void test_query_set(void) {
    job_spec s;
    job_spec_defaults(&s);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_spec_set(&s, "width", "64", &err), &err);
    CHECK_OK(job_spec_set(&s, "time_limit", "0.5", &err), &err);
    CHECK_OK(job_spec_set(&s, "builder", "median", &err), &err);
    CHECK_OK(job_spec_set(&s, "optimize", "false", &err), &err);
    CHECK_OK(job_spec_set(&s, "reference", "povray", &err), &err);
    CHECK_OK(job_spec_set(&s, "scene", "room", &err), &err);
    CHECK(!s.intersect_povray);
    CHECK_OK(job_spec_set(&s, "intersect", "povray", &err), &err);
    CHECK(s.intersect_povray);
    CHECK_EQ(s.width, 64);
    CHECK_DBL_EQ(s.time_limit, 0.5);
    CHECK_EQ((int)s.builder, (int)BVH_BUILDER_MEDIAN);
    CHECK(!s.optimize && s.reference_povray);
    CHECK_STR_EQ(s.scene, "room");
    static const char *const bad[][3] = {
        {"width", "64px", "render.width"},
        {"width", "", "render.width"},
        {"width", "1e2", "render.width"},
        {"height", "-1", "render.height"},
        {"nope", "1", "unknown job setting 'nope'"},
        {"collapse", "yes", "true or false"},
        {"time_limit", "nan", "limits.time_limit"},
        {"seed", "1.5", "bvh.seed"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        bo_error_clear(&err);
        CHECK_EQ(job_spec_set(&s, bad[i][0], bad[i][1], &err), BO_ERR_INVALID_ARG);
        CHECK_CONTAINS(err.message, bad[i][2]);
    }
    CHECK_EQ(s.width, 64); /* a rejected value leaves the field alone */
}

static void test_canonical_round_trip(void) {
    job_spec a, b;
    bo_error err;
    CHECK_OK(from_json("{\"priority\":7,\"scene\":\"x\",\"render\":{\"height\":10}}", &a, &err),
             &err);
    CHECK_OK(from_json("{\"render\":{\"height\":10},\"scene\":\"x\",\"priority\":7}", &b, &err),
             &err);
    char *ta = job_spec_to_json(&a), *tb = job_spec_to_json(&b);
    CHECK(ta != NULL && tb != NULL);
    CHECK_STR_EQ(ta, tb); /* same meaning, same text, same hash */
    job_spec c;
    CHECK_OK(from_json(ta, &c, &err), &err);
    char *tc = job_spec_to_json(&c);
    CHECK_STR_EQ(ta, tc);
    CHECK_CONTAINS(ta, "\"scene\":\"x\"");
    CHECK_CONTAINS(ta, "\"height\":10");
    free(ta);
    free(tb);
    free(tc);
}

/* The idempotency identity names only what differs from the defaults: a request that
 * leaves a field out and one that gives its default value are the same request, and a
 * field a later version adds (at its default) does not change it. */
static void test_identity(void) {
    job_spec a, b, c;
    bo_error err;
    CHECK_OK(from_json("{\"scene\":\"x\",\"render\":{\"height\":10}}", &a, &err), &err);
    CHECK_OK(from_json("{\"scene\":\"x\",\"render\":{\"height\":10,\"width\":640},"
                       "\"artifacts\":{\"bvh_bin\":false},\"priority\":50}",
                       &b, &err),
             &err);
    CHECK_OK(from_json("{\"scene\":\"x\",\"render\":{\"height\":10},"
                       "\"artifacts\":{\"bvh_bin\":true}}",
                       &c, &err),
             &err);
    char *ia = job_spec_identity_json(&a), *ib = job_spec_identity_json(&b);
    char *ic = job_spec_identity_json(&c);
    CHECK(ia != NULL && ib != NULL && ic != NULL);
    CHECK_STR_EQ(ia, "{\"scene\":\"x\",\"render\":{\"height\":10}}");
    CHECK_STR_EQ(ia, ib);
    CHECK_STR_EQ(ic, "{\"scene\":\"x\",\"render\":{\"height\":10},"
                     "\"artifacts\":{\"bvh_bin\":true}}");
    /* Defaults alone: the scene only. */
    job_spec d;
    job_spec_defaults(&d);
    (void)snprintf(d.scene, sizeof d.scene, "y");
    char *id = job_spec_identity_json(&d);
    CHECK_STR_EQ(id, "{\"scene\":\"y\"}");
    free(ia);
    free(ib);
    free(ic);
    free(id);
}

static void test_scene_names(void) {
    CHECK(job_spec_scene_name_is_valid("demo_gem_trio"));
    CHECK(job_spec_scene_name_is_valid("a"));
    CHECK(!job_spec_scene_name_is_valid(""));
    CHECK(!job_spec_scene_name_is_valid("_a"));
    CHECK(!job_spec_scene_name_is_valid("a/b"));
    CHECK(!job_spec_scene_name_is_valid("a.pov"));
    CHECK(!job_spec_scene_name_is_valid(NULL));
    char id[65];
    memset(id, 'a', 64);
    id[64] = '\0';
    CHECK(job_spec_scene_is_id(id));
    CHECK(job_spec_scene_name_is_valid(id));
    id[3] = 'g';
    CHECK(!job_spec_scene_is_id(id));
    CHECK(!job_spec_scene_name_is_valid(id)); /* 64 characters must be an id */
}

int main(int argc, char **argv) {
    const bo_test_case cases[] = {
        BO_TEST(test_defaults),    BO_TEST(test_json_every_member),    BO_TEST(test_json_rejects),
        BO_TEST(test_query_set),   BO_TEST(test_canonical_round_trip), BO_TEST(test_identity),
        BO_TEST(test_scene_names),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
