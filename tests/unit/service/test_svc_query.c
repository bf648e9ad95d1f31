/* Request value parsers: numbers, media types, If-None-Match, Accept. */
#include "check.h"
#include "svc_query.h"

#include <string.h>

static void test_parse_uint(void) {
    uint64_t v = 0;
    CHECK(svc_parse_uint("0", 0, 30, &v));
    CHECK_EQ(v, 0);
    CHECK(svc_parse_uint("30", 0, 30, &v));
    CHECK_EQ(v, 30);
    CHECK(!svc_parse_uint("31", 0, 30, &v));
    CHECK(!svc_parse_uint("", 0, 30, &v));
    CHECK(!svc_parse_uint("-1", 0, 30, &v));
    CHECK(!svc_parse_uint("+1", 0, 30, &v));
    CHECK(!svc_parse_uint(" 1", 0, 30, &v));
    CHECK(!svc_parse_uint("1x", 0, 30, &v));
    CHECK(!svc_parse_uint("99999999999999999999", 0, UINT64_MAX, &v));
    CHECK(!svc_parse_uint(NULL, 0, 30, &v));
    CHECK(!svc_parse_uint("0", 1, 1000, &v));
}

static void test_media(void) {
    CHECK_EQ(svc_media_parse("application/json"), SVC_MEDIA_JSON);
    CHECK_EQ(svc_media_parse("Application/JSON; charset=utf-8"), SVC_MEDIA_JSON);
    CHECK_EQ(svc_media_parse("text/x-povray"), SVC_MEDIA_POV);
    CHECK_EQ(svc_media_parse("application/x-tar"), SVC_MEDIA_TAR);
    CHECK_EQ(svc_media_parse("application/gzip"), SVC_MEDIA_GZIP);
    CHECK_EQ(svc_media_parse("application/x-gzip"), SVC_MEDIA_GZIP);
    CHECK_EQ(svc_media_parse("text/plain"), SVC_MEDIA_OTHER);
    CHECK_EQ(svc_media_parse("application/jsonx"), SVC_MEDIA_OTHER);
    CHECK_EQ(svc_media_parse(""), SVC_MEDIA_NONE);
    CHECK_EQ(svc_media_parse(NULL), SVC_MEDIA_NONE);
}

static void test_etag(void) {
    CHECK(svc_etag_matches("\"7\"", 7));
    CHECK(svc_etag_matches("W/\"7\"", 7));
    CHECK(svc_etag_matches("\"1\", \"7\"", 7));
    CHECK(svc_etag_matches("*", 7));
    CHECK(!svc_etag_matches("\"8\"", 7));
    CHECK(!svc_etag_matches("7", 7));
    CHECK(!svc_etag_matches("\"7", 7));
    CHECK(!svc_etag_matches("\"x7\"", 7));
    CHECK(!svc_etag_matches(NULL, 7));
    CHECK_EQ(svc_etag_version("\"12\""), 12);
    CHECK_EQ(svc_etag_version("W/\"3\", \"4\""), 3);
    CHECK_EQ(svc_etag_version("\"abc\""), -1);
    CHECK_EQ(svc_etag_version(NULL), -1);
    CHECK_EQ(svc_etag_version("\"99999999999999999999999\""), -1);
}

static void test_accept(void) {
    CHECK(svc_accepts_event_stream("text/event-stream"));
    CHECK(svc_accepts_event_stream("application/json, Text/Event-Stream;q=0.5"));
    CHECK(!svc_accepts_event_stream("application/json"));
    CHECK(!svc_accepts_event_stream(NULL));
}

static void test_unescape(void) {
    char a[] = "/v1/jobs/%61bc%2Fd";
    CHECK_EQ(svc_unescape(a), strlen("/v1/jobs/abc/d"));
    CHECK_STR_EQ(a, "/v1/jobs/abc/d");
    char b[] = "report.json%00.png";
    CHECK_EQ(svc_unescape(b), strlen("report.json%00.png"));
    CHECK_STR_EQ(b, "report.json%00.png");
    char c[] = "bad%zz%4";
    svc_unescape(c);
    CHECK_STR_EQ(c, "bad%zz%4");
    char d[] = "%";
    svc_unescape(d);
    CHECK_STR_EQ(d, "%");
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_parse_uint), BO_TEST(test_media),
                                         BO_TEST(test_etag), BO_TEST(test_accept),
                                         BO_TEST(test_unescape)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
