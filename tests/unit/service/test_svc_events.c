/* The event log: order, resuming from an index, the end on a terminal state, sample
 * decimation, and concurrent writers and readers (run under TSan with label threads). */
#include "check.h"
#include "svc_events.h"

#include <pthread.h>
#include <string.h>

static const char *id_a = "0123456789abcdef";

static void test_order_and_resume(void) {
    svc_events *ev = svc_events_create();
    json_t *arr = NULL;
    size_t next = 0;
    bool ended = true;
    CHECK(!svc_events_read(ev, id_a, 0, &arr, &next, &ended));
    svc_events_begin(ev, id_a);
    svc_events_state(ev, id_a, JOB_STATE_RUNNING, NULL);
    svc_events_phase(ev, id_a, "parsing", 0.0);
    svc_events_sample(ev, id_a, 0.5, 1, 10.0, 9.0);
    CHECK(svc_events_read(ev, id_a, 0, &arr, &next, &ended));
    CHECK_EQ(json_array_size(arr), 3);
    CHECK_EQ(next, 3);
    CHECK(!ended);
    CHECK_STR_EQ(json_string_value(json_object_get(json_array_get(arr, 0), "type")), "state");
    CHECK_STR_EQ(json_string_value(json_object_get(json_array_get(arr, 1), "phase")), "parsing");
    json_t *s = json_array_get(arr, 2);
    CHECK_EQ(json_integer_value(json_object_get(s, "batch")), 1);
    CHECK_DBL_EQ(json_real_value(json_object_get(s, "best_cost")), 9.0);
    json_decref(arr);
    svc_events_state(ev, id_a, JOB_STATE_FAILED, "parse_error");
    CHECK(svc_events_read(ev, id_a, next, &arr, &next, &ended));
    CHECK_EQ(json_array_size(arr), 1);
    CHECK(ended);
    CHECK_STR_EQ(json_string_value(json_object_get(json_array_get(arr, 0), "reason")),
                 "parse_error");
    json_decref(arr);
    svc_events_destroy(ev);
}

static void test_decimation(void) {
    svc_events *ev = svc_events_create();
    svc_events_begin(ev, id_a);
    for (uint32_t i = 0; i < 100000; i++) {
        svc_events_sample(ev, id_a, i * 1e-3, i, 1.0, 1.0);
    }
    json_t *arr = NULL;
    size_t next = 0;
    bool ended = false;
    CHECK(svc_events_read(ev, id_a, 0, &arr, &next, &ended));
    CHECK_LE(json_array_size(arr), SVC_EVENTS_MAX_SAMPLES);
    CHECK_GE(json_array_size(arr), SVC_EVENTS_SAMPLE_STEP);
    /* Batches stay in order, and the first one is kept. */
    CHECK_EQ(json_integer_value(json_object_get(json_array_get(arr, 0), "batch")), 0);
    json_int_t prev = -1;
    size_t i;
    json_t *e;
    json_array_foreach(arr, i, e) {
        json_int_t b = json_integer_value(json_object_get(e, "batch"));
        CHECK_GT(b, prev);
        prev = b;
    }
    json_decref(arr);
    svc_events_destroy(ev);
}

static void test_eviction(void) {
    svc_events *ev = svc_events_create();
    char id[JOB_ID_SIZE];
    for (int i = 0; i < SVC_EVENTS_MAX_JOBS + 10; i++) {
        snprintf(id, sizeof id, "%016x", i);
        svc_events_begin(ev, id);
        svc_events_state(ev, id, JOB_STATE_SUCCEEDED, NULL);
    }
    json_t *arr = NULL;
    size_t next = 0;
    bool ended = false;
    CHECK(!svc_events_read(ev, "0000000000000000", 0, &arr, &next, &ended));
    CHECK(svc_events_read(ev, id, 0, &arr, &next, &ended));
    json_decref(arr);
    svc_events_destroy(ev);
}

static void *writer(void *arg) {
    svc_events *ev = arg;
    for (uint32_t i = 0; i < 20000; i++) {
        svc_events_sample(ev, id_a, 0.0, i, 1.0, 1.0);
    }
    svc_events_state(ev, id_a, JOB_STATE_SUCCEEDED, NULL);
    return NULL;
}

static void test_concurrent(void) {
    svc_events *ev = svc_events_create();
    svc_events_begin(ev, id_a);
    pthread_t t;
    CHECK_EQ(pthread_create(&t, NULL, writer, ev), 0);
    size_t next = 0, total = 0;
    bool ended = false;
    while (!ended) {
        json_t *arr = NULL;
        CHECK(svc_events_read(ev, id_a, next, &arr, &next, &ended));
        total += json_array_size(arr);
        json_decref(arr);
    }
    CHECK_EQ(pthread_join(t, NULL), 0);
    json_t *arr = NULL;
    CHECK(svc_events_read(ev, id_a, next, &arr, &next, &ended));
    total += json_array_size(arr);
    json_decref(arr);
    CHECK_EQ(total, next);
    svc_events_destroy(ev);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_order_and_resume), BO_TEST(test_decimation),
                                         BO_TEST(test_eviction), BO_TEST(test_concurrent)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
