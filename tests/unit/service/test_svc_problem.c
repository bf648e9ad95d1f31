/* Problem details: the RFC 9457 members, the errors[] location of a parse error. */
#include "check.h"
#include "svc_problem.h"

#include <stdlib.h>
#include <string.h>

static void test_members(void) {
    json_t *p = svc_problem_new(404, "not-found", "no job with this id", "/v1/jobs/x", "r1");
    CHECK(p != NULL);
    CHECK_STR_EQ(json_string_value(json_object_get(p, "type")), "urn:bvhopt:problem:not-found");
    CHECK_STR_EQ(json_string_value(json_object_get(p, "title")), "Not Found");
    CHECK_EQ(json_integer_value(json_object_get(p, "status")), 404);
    CHECK_STR_EQ(json_string_value(json_object_get(p, "detail")), "no job with this id");
    CHECK_STR_EQ(json_string_value(json_object_get(p, "instance")), "/v1/jobs/x");
    CHECK_STR_EQ(json_string_value(json_object_get(p, "request_id")), "r1");
    CHECK(json_object_get(p, "errors") == NULL);
    json_decref(p);
}

static void test_optional_members(void) {
    json_t *p = svc_problem_new(503, "draining", NULL, NULL, NULL);
    CHECK(p != NULL);
    CHECK(json_object_get(p, "detail") == NULL);
    CHECK(json_object_get(p, "instance") == NULL);
    CHECK_STR_EQ(json_string_value(json_object_get(p, "title")), "Service Unavailable");
    json_decref(p);
    /* Invalid UTF-8 in a detail must not lose the whole problem. */
    p = svc_problem_new(422, "invalid-scene", "bad \xff byte", NULL, NULL);
    CHECK(p != NULL);
    CHECK(json_object_get(p, "detail") != NULL);
    json_decref(p);
}

static void test_location(void) {
    bo_error err;
    bo_error_clear(&err);
    bo_error_set_at(&err, BO_ERR_PARSE, "scene.pov", 12, 7, "expected '}', found 'x'");
    json_t *p = svc_problem_new(422, "scene-parse-error", err.message, NULL, NULL);
    CHECK_EQ(svc_problem_add_location(p, &err), 0);
    json_t *errors = json_object_get(p, "errors");
    CHECK_EQ(json_array_size(errors), 1);
    json_t *e = json_array_get(errors, 0);
    CHECK_STR_EQ(json_string_value(json_object_get(e, "file")), "scene.pov");
    CHECK_EQ(json_integer_value(json_object_get(e, "line")), 12);
    CHECK_EQ(json_integer_value(json_object_get(e, "column")), 7);
    CHECK_CONTAINS(json_string_value(json_object_get(e, "message")), "expected '}'");
    json_decref(p);

    bo_error plain;
    bo_error_clear(&plain);
    bo_error_set(&plain, BO_ERR_INVALID_ARG, "no location");
    json_t *arr = svc_problem_errors(&plain);
    CHECK_EQ(json_array_size(arr), 0);
    json_decref(arr);
}

static void test_reasons(void) {
    CHECK_STR_EQ(svc_http_reason(413), "Content Too Large");
    CHECK_STR_EQ(svc_http_reason(429), "Too Many Requests");
    CHECK_STR_EQ(svc_http_reason(299), "Error");
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_members), BO_TEST(test_optional_members),
                                         BO_TEST(test_location), BO_TEST(test_reasons)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
