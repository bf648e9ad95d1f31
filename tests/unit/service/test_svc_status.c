/* The status -> HTTP table: the documented codes, and a row for every status. */
#include "check.h"
#include "service/svc_status.h"

static void test_documented_codes(void) {
    CHECK_EQ(svc_status_http(BO_ERR_PARSE).code, 422);
    CHECK_EQ(svc_status_http(BO_ERR_NOT_FOUND).code, 404);
    CHECK_EQ(svc_status_http(BO_ERR_LIMIT).code, 413);
    CHECK_EQ(svc_status_http(BO_ERR_CONFLICT).code, 409);
    CHECK_EQ(svc_status_http(BO_ERR_INVALID_ARG).code, 400);
    CHECK_EQ(svc_status_http(BO_OK).code, 200);
    CHECK_STR_EQ(svc_status_http(BO_ERR_PARSE).problem, "scene-parse-error");
}

static void test_every_status_has_a_row(void) {
    for (int s = 0; s < BO_STATUS_COUNT; ++s) {
        svc_http_status h = svc_status_http((bo_status)s);
        CHECK(h.code >= 200 && h.code < 600);
        CHECK(h.reason && *h.reason);
        CHECK(h.problem && *h.problem);
        if (s != BO_OK) {
            CHECK_GE(h.code, 400);
        }
    }
    /* Only real server-side faults are 500s. */
    int n500 = 0;
    for (int s = 0; s < BO_STATUS_COUNT; ++s) {
        n500 += svc_status_http((bo_status)s).code == 500;
    }
    CHECK_LE(n500, 2);
    CHECK_EQ(svc_status_http((bo_status)999).code, 500);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_documented_codes),
                                         BO_TEST(test_every_status_has_a_row)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
