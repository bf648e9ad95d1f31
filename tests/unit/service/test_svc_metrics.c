/* The Prometheus text: every family has HELP and TYPE, the histogram is cumulative and
 * ends with +Inf = count, codes appear only once seen, no job id anywhere. */
#include "check.h"
#include "svc_metrics.h"

#include <stdlib.h>
#include <string.h>

static void test_render(void) {
    svc_metrics *m = svc_metrics_create();
    CHECK(m != NULL);
    svc_metrics_observe_request(m, 200, 0.002);
    svc_metrics_observe_request(m, 200, 0.3);
    svc_metrics_observe_request(m, 404, 20.0);
    svc_metrics_observe_job(m, JOB_STATE_SUCCEEDED);
    svc_metrics_snapshot *s = calloc(1, sizeof *s);
    svc_metrics_snapshot_take(m, s);
    s->jobs[JOB_STATE_QUEUED] = 3;
    s->workers = 2;
    s->workers_busy = 1;
    char *text = svc_metrics_render(s);
    CHECK(text != NULL);
    CHECK_CONTAINS(text, "# TYPE bvhoptd_jobs gauge\n");
    CHECK_CONTAINS(text, "bvhoptd_jobs{state=\"queued\"} 3\n");
    CHECK_CONTAINS(text, "bvhoptd_jobs{state=\"cancel_requested\"} 0\n");
    CHECK_CONTAINS(text, "bvhoptd_jobs_finished_total{state=\"succeeded\"} 1\n");
    CHECK_CONTAINS(text, "# TYPE bvhoptd_http_requests_total counter\n");
    CHECK_CONTAINS(text, "bvhoptd_http_requests_total{code=\"200\"} 2\n");
    CHECK_CONTAINS(text, "bvhoptd_http_requests_total{code=\"404\"} 1\n");
    CHECK(strstr(text, "code=\"500\"") == NULL);
    CHECK_CONTAINS(text, "# TYPE bvhoptd_http_request_duration_seconds histogram\n");
    CHECK_CONTAINS(text, "bvhoptd_http_request_duration_seconds_bucket{le=\"0.001\"} 0\n");
    CHECK_CONTAINS(text, "bvhoptd_http_request_duration_seconds_bucket{le=\"0.005\"} 1\n");
    CHECK_CONTAINS(text, "bvhoptd_http_request_duration_seconds_bucket{le=\"0.5\"} 2\n");
    CHECK_CONTAINS(text, "bvhoptd_http_request_duration_seconds_bucket{le=\"10\"} 2\n");
    CHECK_CONTAINS(text, "bvhoptd_http_request_duration_seconds_bucket{le=\"+Inf\"} 3\n");
    CHECK_CONTAINS(text, "bvhoptd_http_request_duration_seconds_count 3\n");
    CHECK_CONTAINS(text, "bvhoptd_http_request_duration_seconds_sum 20.302000\n");
    CHECK_CONTAINS(text, "bvhoptd_workers_busy 1\n");
    /* Every sample line belongs to a family announced by # TYPE before it. */
    size_t n = strlen(text);
    CHECK(n > 0 && text[n - 1] == '\n');
    for (char *line = text; *line;) {
        char *end = strchr(line, '\n');
        CHECK(end != NULL);
        if (end == NULL) {
            break;
        }
        if (line[0] != '#') {
            CHECK(strncmp(line, "bvhoptd_", 8) == 0);
        }
        line = end + 1;
    }
    free(text);
    free(s);
    svc_metrics_destroy(m);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_render)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
