/* The access log line: one JSON object per line with every field, whatever bytes the
 * path holds (quotes, backslashes, control characters, non-ASCII). */
#include "check.h"
#include "svc_log.h"

#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Runs svc_log_request with stderr sent to a temp file; returns the text written. */
static char *capture(const char *path, int aborted, const char *job_id) {
    char tmpl[] = "/tmp/bo_svc_log_XXXXXX";
    int fd = mkstemp(tmpl);
    CHECK_GE(fd, 0);
    int saved = dup(STDERR_FILENO);
    CHECK(dup2(fd, STDERR_FILENO) >= 0);
    svc_log_request("r1-7", "GET", path, 200, 1.25, aborted, job_id);
    CHECK(dup2(saved, STDERR_FILENO) >= 0);
    close(saved);
    static char buf[8192];
    ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
    close(fd);
    unlink(tmpl);
    buf[n > 0 ? n : 0] = '\0';
    return buf;
}

static void test_fields(void) {
    const char *line = capture("/v1/jobs/0123456789abcdef", -1, "0123456789abcdef");
    size_t n = strlen(line);
    CHECK(n > 0 && line[n - 1] == '\n' && strchr(line, '\n') == line + n - 1);
    json_error_t jerr;
    json_t *o = json_loads(line, 0, &jerr);
    CHECK(o != NULL);
    CHECK_STR_EQ(json_string_value(json_object_get(o, "event")), "request");
    CHECK_STR_EQ(json_string_value(json_object_get(o, "level")), "info");
    CHECK_STR_EQ(json_string_value(json_object_get(o, "request_id")), "r1-7");
    CHECK_STR_EQ(json_string_value(json_object_get(o, "method")), "GET");
    CHECK_STR_EQ(json_string_value(json_object_get(o, "path")), "/v1/jobs/0123456789abcdef");
    CHECK_STR_EQ(json_string_value(json_object_get(o, "job_id")), "0123456789abcdef");
    CHECK_EQ(json_integer_value(json_object_get(o, "status")), 200);
    CHECK(json_number_value(json_object_get(o, "ms")) > 1.2);
    CHECK(json_object_get(o, "aborted") == NULL);
    const char *ts = json_string_value(json_object_get(o, "ts"));
    CHECK(ts != NULL && strlen(ts) == 24 && ts[23] == 'Z');
    json_decref(o);
}

static void test_hostile_path(void) {
    const char *line = capture("/a\"b\\c\n\x01\xc3\xa9", 2, "");
    json_error_t jerr;
    json_t *o = json_loads(line, 0, &jerr);
    CHECK(o != NULL);
    CHECK_STR_EQ(json_string_value(json_object_get(o, "path")),
                 "/a\"b\\c\n\x01\xc3\x83\xc2\xa9"); /* bytes >= 0x80 as U+0080-U+00FF */
    CHECK_EQ(json_integer_value(json_object_get(o, "aborted")), 2);
    CHECK(json_object_get(o, "job_id") == NULL);
    json_decref(o);
    /* A path longer than the line buffer is cut, and the line stays whole JSON. */
    char *longp = malloc(6000);
    memset(longp, '"', 5999);
    longp[5999] = '\0';
    line = capture(longp, -1, NULL);
    free(longp);
    o = json_loads(line, 0, &jerr);
    CHECK(o != NULL);
    CHECK_EQ(json_integer_value(json_object_get(o, "status")), 200);
    json_decref(o);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_fields), BO_TEST(test_hostile_path)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
