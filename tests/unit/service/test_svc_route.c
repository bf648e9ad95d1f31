/* The route table: fixed paths, job ids validated before any store sees them,
 * artifact names, 405 with Allow, and paths that must match nothing. */
#include "check.h"
#include "svc_route.h"

#include <stdio.h>
#include <string.h>

static void test_fixed_paths(void) {
    svc_route r;
    svc_route_match("GET", "/healthz", &r);
    CHECK_EQ(r.id, SVC_ROUTE_HEALTHZ);
    CHECK(r.method_allowed);
    svc_route_match("GET", "/v1/openapi.yaml", &r);
    CHECK_EQ(r.id, SVC_ROUTE_OPENAPI);
    svc_route_match("POST", "/v1/scenes", &r);
    CHECK_EQ(r.id, SVC_ROUTE_SCENES);
    CHECK(svc_route_has_body(&r));
    svc_route_match("GET", "/v1/jobs", &r);
    CHECK_EQ(r.id, SVC_ROUTE_JOBS);
    CHECK(!svc_route_has_body(&r));
    svc_route_match("POST", "/v1/jobs", &r);
    CHECK(svc_route_has_body(&r));
}

static void test_job_routes(void) {
    svc_route r;
    svc_route_match("GET", "/v1/jobs/0123456789abcdef", &r);
    CHECK_EQ(r.id, SVC_ROUTE_JOB);
    CHECK_STR_EQ(r.job_id, "0123456789abcdef");
    svc_route_match("DELETE", "/v1/jobs/0123456789abcdef", &r);
    CHECK(r.method_allowed);
    svc_route_match("GET", "/v1/jobs/0123456789abcdef/report", &r);
    CHECK_EQ(r.id, SVC_ROUTE_JOB_REPORT);
    svc_route_match("GET", "/v1/jobs/0123456789abcdef/events", &r);
    CHECK_EQ(r.id, SVC_ROUTE_JOB_EVENTS);
    svc_route_match("GET", "/v1/jobs/0123456789abcdef/artifacts/image.exr", &r);
    CHECK_EQ(r.id, SVC_ROUTE_JOB_ARTIFACT);
    CHECK_STR_EQ(r.artifact, "image.exr");
}

static void test_scene_and_batch_routes(void) {
    svc_route r;
    char path[128];
    snprintf(path, sizeof path, "/v1/scenes/%s",
             "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef");
    svc_route_match("GET", path, &r);
    CHECK_EQ(r.id, SVC_ROUTE_SCENE);
    svc_route_match("GET", "/v1/scenes/0123456789abcdef", &r);
    CHECK_EQ(r.id, SVC_ROUTE_NONE);
    svc_route_match("POST", "/v1/batches", &r);
    CHECK_EQ(r.id, SVC_ROUTE_BATCHES);
    CHECK(svc_route_has_body(&r));
    svc_route_match("GET", "/v1/batches/0123456789abcdef", &r);
    CHECK_EQ(r.id, SVC_ROUTE_BATCH);
    CHECK_STR_EQ(r.job_id, "0123456789abcdef");
    svc_route_match("GET", "/v1/batches/0123456789abcdef/report", &r);
    CHECK_EQ(r.id, SVC_ROUTE_BATCH_REPORT);
    svc_route_match("DELETE", "/v1/batches/0123456789abcdef", &r);
    CHECK(!r.method_allowed);
    svc_route_match("GET", "/v1/batches/0123456789abcdeX", &r);
    CHECK_EQ(r.id, SVC_ROUTE_NONE);
}

static void test_malformed_ids_match_nothing(void) {
    static const char *const paths[] = {
        "/v1/jobs/0123456789ABCDEF",  /* uppercase */
        "/v1/jobs/0123456789abcde",   /* 15 */
        "/v1/jobs/0123456789abcdef0", /* 17 */
        "/v1/jobs/../../etc/passwd",
        "/v1/jobs/0123456789abcdef/", /* trailing slash */
        "/v1/jobs/0123456789abcdef/nope",
        "/v1/jobs/0123456789abcdef/artifacts/",
        "/v1/jobs/0123456789abcdef/artifacts/../jobs.db",
        "/v1/jobs/0123456789abcdef/artifacts/.hidden",
        "/v1/jobs/0123456789abcdef/artifacts/a/b",
        "/v1/jobs/0123456789abcdef/artifacts/a b",
        "/v1/jobs/",
        "/v1/jobs//",
        "/healthz/",
        "/V1/jobs",
        "",
    };
    for (size_t i = 0; i < sizeof paths / sizeof paths[0]; i++) {
        svc_route r;
        svc_route_match("GET", paths[i], &r);
        CHECK_EQ(r.id, SVC_ROUTE_NONE);
    }
}

static void test_method_not_allowed(void) {
    svc_route r;
    svc_route_match("PUT", "/v1/jobs", &r);
    CHECK_EQ(r.id, SVC_ROUTE_JOBS);
    CHECK(!r.method_allowed);
    CHECK_STR_EQ(r.allow, "GET, HEAD, POST");
    svc_route_match("GET", "/v1/scenes", &r);
    CHECK(!r.method_allowed);
    CHECK_STR_EQ(r.allow, "POST");
    svc_route_match("POST", "/v1/jobs/0123456789abcdef", &r);
    CHECK(!r.method_allowed);
    CHECK_STR_EQ(r.allow, "GET, HEAD, DELETE");
    svc_route_match("HEAD", "/metrics", &r);
    CHECK(r.method_allowed);
}

static void test_public_routes(void) {
    CHECK(svc_route_is_public(SVC_ROUTE_HEALTHZ));
    CHECK(svc_route_is_public(SVC_ROUTE_READYZ));
    CHECK(!svc_route_is_public(SVC_ROUTE_METRICS));
    CHECK(!svc_route_is_public(SVC_ROUTE_JOBS));
    CHECK(!svc_route_is_public(SVC_ROUTE_NONE));
}

static void test_artifact_names(void) {
    CHECK(svc_artifact_name_is_valid("report.json"));
    CHECK(svc_artifact_name_is_valid("a-b_c.1"));
    CHECK(!svc_artifact_name_is_valid(""));
    CHECK(!svc_artifact_name_is_valid(".."));
    CHECK(!svc_artifact_name_is_valid("a/b"));
    CHECK(!svc_artifact_name_is_valid("a%2fb"));
    char name[65];
    memset(name, 'a', 64);
    name[64] = '\0';
    CHECK(!svc_artifact_name_is_valid(name)); /* 64 characters */
    name[63] = '\0';
    CHECK(svc_artifact_name_is_valid(name)); /* 63 */
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_fixed_paths),
                                         BO_TEST(test_job_routes),
                                         BO_TEST(test_malformed_ids_match_nothing),
                                         BO_TEST(test_method_not_allowed),
                                         BO_TEST(test_public_routes),
                                         BO_TEST(test_artifact_names),
                                         BO_TEST(test_scene_and_batch_routes)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
