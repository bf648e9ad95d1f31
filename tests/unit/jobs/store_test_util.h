/* Helpers the job store tests (test_job_store*.c) share: open a store, submit, claim and
 * read back jobs, count them by listing, sleep. Each CHECKs its own steps; check.h's
 * failure counter is per translation unit, so these are static inline in every test. */
#ifndef BO_TEST_STORE_TEST_UTIL_H
#define BO_TEST_STORE_TEST_UTIL_H

#include "check.h"
#include "jobs/job_store.h"

#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* The spec every helper-submitted job carries. */
#define SPEC "{\"scene\":\"bunny\",\"render\":{\"width\":64}}"

/* A store on location path with default options (aborts when it cannot open: nothing to
 * test then). */
static inline job_store *open_store(const char *path) {
    job_store *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_open(path, NULL, &s, &err), &err);
    if (!s) {
        abort();
    }
    return s;
}

/* Submits SPEC at priority without a key or a queue cap; its id goes to id. */
static inline void submit(job_store *s, int priority, char id[JOB_ID_SIZE]) {
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_submit(s, SPEC, priority, NULL, NULL, 0, id, NULL, &err), &err);
}

/* The state of id, or -1 when it cannot be read. */
static inline int state_of(job_store *s, const char *id) {
    job_record *r = NULL;
    int st = job_store_get(s, id, &r, NULL) == BO_OK ? (int)r->state : -1;
    job_record_free(r);
    return st;
}

/* The version of id, or -1 when it cannot be read. */
static inline int64_t version_of(job_store *s, const char *id) {
    job_record *r = NULL;
    int64_t v = job_store_get(s, id, &r, NULL) == BO_OK ? r->version : -1;
    job_record_free(r);
    return v;
}

/* Claims one job and returns its id in id (CHECKs that one was claimed). */
static inline void claim(job_store *s, char id[JOB_ID_SIZE]) {
    job_record *r = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_claim(s, &r, &err), &err);
    snprintf(id, JOB_ID_SIZE, "%s", r ? r->id : "");
    if (r) {
        CHECK_EQ(r->state, JOB_STATE_RUNNING);
    }
    job_record_free(r);
}

/* Number of jobs stored (in state, or all when state is NULL), by listing them all. */
static inline size_t count_jobs(job_store *s, const job_state *state) {
    size_t total = 0;
    char cursor[JOB_CURSOR_SIZE] = "";
    do {
        job_record *recs = NULL;
        size_t n = 0;
        char next[JOB_CURSOR_SIZE];
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(job_store_list(s, state, 7, cursor, &recs, &n, next, &err), &err);
        total += n;
        job_record_array_free(recs, n);
        memcpy(cursor, next, sizeof cursor);
    } while (cursor[0]);
    return total;
}

/* Sleeps ms milliseconds, through signals. */
static inline void sleep_ms(int ms) {
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
    }
}

#endif
