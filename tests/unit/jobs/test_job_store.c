/* The job store's queue semantics (jobs/job_store.h) on either back end: submit and get,
 * the state machine, claim order, idempotency keys, queue depth, id validation, artifacts,
 * counts by state, keyset pagination, finishing with artifacts in one step, the cheap
 * version read, and batches. Without options on a temp SQLite file; with
 * --store-url-file FILE on the PostgreSQL database that FILE names (store_test_db.h).
 * Leases and recovery: test_job_store_lease.c; several connections at once:
 * test_job_store_concurrency.c; each back end's own schema and connection:
 * test_job_store_backend.c. */
#include "check.h"
#include "jobs/job_store.h"
#include "jobs/job_store_batch.h"
#include "store_test_db.h"
#include "store_test_util.h"

#include <math.h>
#include <sqlite3.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

static void test_submit_get(void) {
    job_store *s = open_store(fresh_db());
    char id[JOB_ID_SIZE];
    submit(s, 70, id);
    CHECK(job_id_is_valid(id));
    job_record *r = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_get(s, id, &r, &err), &err);
    if (r) {
        CHECK_STR_EQ(r->id, id);
        CHECK_STR_EQ(r->spec_json, SPEC);
        CHECK_EQ(r->state, JOB_STATE_QUEUED);
        CHECK_EQ(r->priority, 70);
        CHECK_EQ(r->attempt, 1);
        CHECK_EQ(r->max_attempts, 3);
        CHECK_EQ(r->version, 1);
        CHECK(r->reason == NULL && r->phase == NULL && r->idempotency_key == NULL);
        CHECK_GT(r->created_at, 1600000000000LL);
        CHECK_EQ(r->updated_at, r->created_at);
    }
    job_record_free(r);
    char other[JOB_ID_SIZE];
    submit(s, JOB_PRIORITY_DEFAULT, other);
    CHECK(strcmp(id, other) != 0);
    CHECK_EQ(job_store_submit(s, SPEC, -1, NULL, NULL, 0, other, NULL, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_submit(s, SPEC, 101, NULL, NULL, 0, other, NULL, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_submit(s, "", 50, NULL, NULL, 0, other, NULL, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_submit(s, NULL, 50, NULL, NULL, 0, other, NULL, NULL), BO_ERR_INVALID_ARG);
    job_store_close(s);
}

/* Every operation that a terminal job must refuse. */
static void check_terminal_refuses(job_store *s, const char *id, job_state terminal) {
    const job_state finals[] = {JOB_STATE_SUCCEEDED, JOB_STATE_FAILED, JOB_STATE_CANCELED};
    int64_t v = version_of(s, id);
    for (int i = 0; i < 3; ++i) {
        CHECK_EQ(job_store_finish(s, id, finals[i], "timeout", NULL), BO_ERR_CONFLICT);
    }
    job_state now = JOB_STATE_QUEUED;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(job_store_cancel(s, id, &now, &err), BO_ERR_CONFLICT);
    CHECK_EQ(now, terminal);
    CHECK_CONTAINS(err.message, job_state_name(terminal));
    CHECK_EQ(job_store_set_progress(s, id, "rendering", 0.5, NULL), BO_ERR_CONFLICT);
    CHECK_EQ(state_of(s, id), terminal);
    CHECK_EQ(version_of(s, id), v); /* a refused change changes nothing */
}

static void test_state_machine(void) {
    job_store *s = open_store(fresh_db());
    bo_error err;
    char a[JOB_ID_SIZE], got[JOB_ID_SIZE];
    job_state now;

    /* queued: cannot finish or report progress; cancel -> canceled. */
    submit(s, 50, a);
    for (int f = JOB_STATE_SUCCEEDED; f <= JOB_STATE_CANCELED; ++f) {
        CHECK_EQ(job_store_finish(s, a, (job_state)f, "x", NULL), BO_ERR_CONFLICT);
    }
    CHECK_EQ(job_store_set_progress(s, a, "parsing", 0.1, NULL), BO_ERR_CONFLICT);
    bo_error_clear(&err);
    CHECK_OK(job_store_cancel(s, a, &now, &err), &err);
    CHECK_EQ(now, JOB_STATE_CANCELED);
    CHECK_EQ(version_of(s, a), 2);
    check_terminal_refuses(s, a, JOB_STATE_CANCELED);

    /* running: progress, then succeeded. */
    submit(s, 50, a);
    claim(s, got);
    CHECK_STR_EQ(got, a);
    CHECK_EQ(version_of(s, a), 2);
    bo_error_clear(&err);
    CHECK_OK(job_store_set_progress(s, a, "rendering", 0.25, &err), &err);
    job_record *r = NULL;
    CHECK_OK(job_store_get(s, a, &r, &err), &err);
    if (r) {
        CHECK_STR_EQ(r->phase, "rendering");
        CHECK_DBL_EQ(r->progress, 0.25);
        CHECK_EQ(r->version, 3);
    }
    job_record_free(r);
    CHECK_EQ(job_store_set_progress(s, a, "x", 1.5, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_set_progress(s, a, "x", -0.1, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_set_progress(s, a, "x", (double)NAN, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_finish(s, a, JOB_STATE_RUNNING, NULL, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_finish(s, a, JOB_STATE_QUEUED, NULL, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_finish(s, a, JOB_STATE_CANCEL_REQUESTED, NULL, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_finish(s, a, JOB_STATE_FAILED, NULL, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(state_of(s, a), JOB_STATE_RUNNING);
    bo_error_clear(&err);
    CHECK_OK(job_store_finish(s, a, JOB_STATE_SUCCEEDED, NULL, &err), &err);
    check_terminal_refuses(s, a, JOB_STATE_SUCCEEDED);

    /* running -> failed with a reason. */
    submit(s, 50, a);
    claim(s, got);
    bo_error_clear(&err);
    CHECK_OK(job_store_finish(s, a, JOB_STATE_FAILED, "parse_error", &err), &err);
    r = NULL;
    CHECK_OK(job_store_get(s, a, &r, &err), &err);
    if (r) {
        CHECK_EQ(r->state, JOB_STATE_FAILED);
        CHECK_STR_EQ(r->reason, "parse_error");
    }
    job_record_free(r);
    check_terminal_refuses(s, a, JOB_STATE_FAILED);

    /* running -> cancel_requested (idempotent) -> canceled by the worker. */
    submit(s, 50, a);
    claim(s, got);
    CHECK_OK(job_store_cancel(s, a, &now, &err), &err);
    CHECK_EQ(now, JOB_STATE_CANCEL_REQUESTED);
    CHECK_OK(job_store_cancel(s, a, &now, &err), &err);
    CHECK_EQ(now, JOB_STATE_CANCEL_REQUESTED);
    CHECK_OK(job_store_set_progress(s, a, "rendering", 0.5, &err), &err);
    CHECK_OK(job_store_finish(s, a, JOB_STATE_CANCELED, NULL, &err), &err);
    check_terminal_refuses(s, a, JOB_STATE_CANCELED);

    /* cancel_requested may also end failed (the worker hit its limit first). */
    submit(s, 50, a);
    claim(s, got);
    CHECK_OK(job_store_cancel(s, a, &now, &err), &err);
    CHECK_OK(job_store_finish(s, a, JOB_STATE_FAILED, "timeout", &err), &err);
    CHECK_EQ(state_of(s, a), JOB_STATE_FAILED);

    /* Nothing is left to claim: terminal jobs are never claimed. */
    r = NULL;
    CHECK_EQ(job_store_claim(s, &r, NULL), BO_ERR_NOT_FOUND);
    CHECK(r == NULL);
    job_store_close(s);
}

static void test_claim_order(void) {
    job_store *s = open_store(fresh_db());
    const int prio[] = {50, 10, 90, 50, 90, 10, 100, 0};
    const int order[] = {6, 2, 4, 0, 3, 1, 5, 7}; /* priority desc, then submission order */
    char ids[8][JOB_ID_SIZE], got[JOB_ID_SIZE];
    for (int i = 0; i < 8; ++i) {
        submit(s, prio[i], ids[i]);
    }
    for (int i = 0; i < 8; ++i) {
        claim(s, got);
        CHECK_STR_EQ(got, ids[order[i]]);
    }
    job_record *r = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(job_store_claim(s, &r, &err), BO_ERR_NOT_FOUND);
    CHECK(r == NULL);
    job_store_close(s);
}

static void test_idempotency(void) {
    job_store *s = open_store(fresh_db());
    char a[JOB_ID_SIZE], b[JOB_ID_SIZE], c[JOB_ID_SIZE];
    bo_error err;
    bo_error_clear(&err);
    bool replayed = true;
    CHECK_OK(job_store_submit(s, SPEC, 50, "key-1", "hash-A", 0, a, &replayed, &err), &err);
    CHECK(!replayed); /* this call inserted the job */
    CHECK_OK(job_store_submit(s, SPEC, 50, "key-1", "hash-A", 0, b, &replayed, &err), &err);
    CHECK(replayed);
    CHECK_STR_EQ(a, b);
    CHECK_EQ(count_jobs(s, NULL), 1);
    CHECK_EQ(job_store_submit(s, "{}", 50, "key-1", "hash-B", 0, c, NULL, &err), BO_ERR_CONFLICT);
    CHECK_CONTAINS(err.message, "key-1");
    CHECK_STR_EQ(c, a); /* the conflicting job is named */
    CHECK_EQ(count_jobs(s, NULL), 1);
    bo_error_clear(&err);
    CHECK_OK(job_store_submit(s, SPEC, 50, "key-2", "hash-A", 0, c, &replayed, &err), &err);
    CHECK(strcmp(c, a) != 0);
    CHECK(!replayed);
    CHECK_EQ(job_store_submit(s, SPEC, 50, "key-3", NULL, 0, c, NULL, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_submit(s, SPEC, 50, "", "h", 0, c, NULL, NULL), BO_ERR_INVALID_ARG);
    /* A replay is not a new job: it is answered even when the queue is full. */
    CHECK_OK(job_store_submit(s, SPEC, 50, "key-1", "hash-A", 2, b, NULL, &err), &err);
    CHECK_STR_EQ(b, a);
    CHECK_EQ(job_store_submit(s, SPEC, 50, "key-4", "hash-A", 2, b, NULL, NULL), BO_ERR_LIMIT);
    /* The key still identifies the job after it finished. */
    claim(s, b);
    CHECK_OK(job_store_finish(s, b, JOB_STATE_SUCCEEDED, NULL, &err), &err);
    CHECK_OK(job_store_submit(s, SPEC, 50, "key-1", "hash-A", 0, b, NULL, &err), &err);
    CHECK_STR_EQ(b, a);
    CHECK_EQ(count_jobs(s, NULL), 2);
    job_store_close(s);
}

static void test_queue_depth(void) {
    job_store *s = open_store(fresh_db());
    char id[JOB_ID_SIZE];
    bo_error err;
    for (int i = 0; i < 3; ++i) {
        bo_error_clear(&err);
        CHECK_OK(job_store_submit(s, SPEC, 50, NULL, NULL, 3, id, NULL, &err), &err);
    }
    bo_error_clear(&err);
    CHECK_EQ(job_store_submit(s, SPEC, 50, NULL, NULL, 3, id, NULL, &err), BO_ERR_LIMIT);
    CHECK_STR_EQ(id, "");
    CHECK_CONTAINS(err.message, "full");
    CHECK_EQ(count_jobs(s, NULL), 3);
    claim(s, id); /* a running job no longer counts against the queue */
    bo_error_clear(&err);
    CHECK_OK(job_store_submit(s, SPEC, 50, NULL, NULL, 3, id, NULL, &err), &err);
    CHECK_EQ(job_store_submit(s, SPEC, 50, NULL, NULL, 3, id, NULL, NULL), BO_ERR_LIMIT);
    CHECK_OK(job_store_submit(s, SPEC, 50, NULL, NULL, 0, id, NULL, &err), &err); /* 0: no cap */
    CHECK_EQ(count_jobs(s, NULL), 5);
    job_store_close(s);
}

static void test_bad_ids(void) {
    job_store *s = open_store(fresh_db());
    char real[JOB_ID_SIZE];
    submit(s, 50, real);
    const char *bad[] = {"../../etc/passwd",
                         "",
                         "0123456789abcdef0",
                         "0123456789ABCDEF",
                         "0123456789abcde",
                         "0123456789abcdeg",
                         "0123456789abcde'",
                         "'; DROP TABLE jobs; --",
                         NULL};
    const char *sha = "0000000000000000000000000000000000000000000000000000000000000000";
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        const char *id = bad[i];
        CHECK(!job_id_is_valid(id));
        job_record *r = NULL;
        job_artifact art;
        CHECK_EQ(job_store_get(s, id, &r, NULL), BO_ERR_INVALID_ARG);
        CHECK(r == NULL);
        CHECK_EQ(job_store_cancel(s, id, NULL, NULL), BO_ERR_INVALID_ARG);
        CHECK_EQ(job_store_finish(s, id, JOB_STATE_SUCCEEDED, NULL, NULL), BO_ERR_INVALID_ARG);
        CHECK_EQ(job_store_set_progress(s, id, "x", 0.5, NULL), BO_ERR_INVALID_ARG);
        CHECK_EQ(job_store_add_artifact(s, id, "image.exr", "/tmp/x", 1, sha, NULL),
                 BO_ERR_INVALID_ARG);
        CHECK_EQ(job_store_get_artifact(s, id, "image.exr", &art, NULL), BO_ERR_INVALID_ARG);
    }
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(job_store_get(s, "../../etc/passwd", &(job_record *){NULL}, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "../../etc/passwd");
    const char *unknown =
        strcmp(real, "0123456789abcdef") ? "0123456789abcdef" : "fedcba9876543210";
    job_record *r = NULL;
    job_artifact art;
    CHECK_EQ(job_store_get(s, unknown, &r, NULL), BO_ERR_NOT_FOUND);
    CHECK_EQ(job_store_cancel(s, unknown, NULL, NULL), BO_ERR_NOT_FOUND);
    CHECK_EQ(job_store_finish(s, unknown, JOB_STATE_SUCCEEDED, NULL, NULL), BO_ERR_NOT_FOUND);
    CHECK_EQ(job_store_set_progress(s, unknown, "x", 0.5, NULL), BO_ERR_NOT_FOUND);
    CHECK_EQ(job_store_add_artifact(s, unknown, "image.exr", "/tmp/x", 1, sha, NULL),
             BO_ERR_NOT_FOUND);
    CHECK_EQ(job_store_get_artifact(s, unknown, "image.exr", &art, NULL), BO_ERR_NOT_FOUND);
    CHECK_EQ(count_jobs(s, NULL), 1);
    job_store_close(s);
}

static void test_artifacts(void) {
    job_store *s = open_store(fresh_db());
    char id[JOB_ID_SIZE];
    submit(s, 50, id);
    const char *sha1 = "a3f0000000000000000000000000000000000000000000000000000000000001";
    const char *sha2 = "b3f0000000000000000000000000000000000000000000000000000000000002";
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_add_artifact(s, id, "image.exr", "/data/a/image.exr", 1234, sha1, &err),
             &err);
    CHECK_EQ(version_of(s, id), 2);
    job_artifact art;
    CHECK_OK(job_store_get_artifact(s, id, "image.exr", &art, &err), &err);
    CHECK_STR_EQ(art.path, "/data/a/image.exr");
    CHECK_EQ(art.bytes, 1234);
    CHECK_STR_EQ(art.sha256, sha1);
    job_artifact_clear(&art);
    CHECK_OK(job_store_add_artifact(s, id, "image.exr", "/data/b/image.exr", 99, sha2, &err),
             &err); /* recorded again after a retry: replaced */
    CHECK_OK(job_store_get_artifact(s, id, "image.exr", &art, &err), &err);
    CHECK_STR_EQ(art.path, "/data/b/image.exr");
    CHECK_EQ(art.bytes, 99);
    job_artifact_clear(&art);
    CHECK_EQ(job_store_get_artifact(s, id, "diff.exr", &art, NULL), BO_ERR_NOT_FOUND);
    CHECK_EQ(job_store_add_artifact(s, id, "../x", "/p", 1, sha1, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_add_artifact(s, id, ".hidden", "/p", 1, sha1, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_add_artifact(s, id, "a.exr", "/p", -1, sha1, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_add_artifact(s, id, "a.exr", "/p", 1, "abc", NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_add_artifact(s, id, "a.exr", "", 1, sha1, NULL), BO_ERR_INVALID_ARG);
    /* The list: every recorded name once, with its latest record. */
    CHECK_OK(job_store_add_artifact(s, id, "report.json", "/data/b/report.json", 7, sha1, &err),
             &err);
    job_artifact *arts = NULL;
    size_t n = 0;
    CHECK_OK(job_store_list_artifacts(s, id, &arts, &n, &err), &err);
    CHECK_EQ(n, 2);
    bool saw_image = false, saw_report = false;
    for (size_t i = 0; i < n; ++i) {
        saw_image |= strcmp(arts[i].name, "image.exr") == 0 && arts[i].bytes == 99 &&
                     strcmp(arts[i].path, "/data/b/image.exr") == 0;
        saw_report |= strcmp(arts[i].name, "report.json") == 0 && arts[i].bytes == 7 &&
                      strcmp(arts[i].sha256, sha1) == 0;
    }
    CHECK(saw_image && saw_report);
    job_artifact_array_free(arts, n);
    char other[JOB_ID_SIZE];
    submit(s, 50, other);
    CHECK_OK(job_store_list_artifacts(s, other, &arts, &n, &err), &err);
    CHECK_EQ(n, 0);
    job_artifact_array_free(arts, n);
    CHECK_EQ(job_store_list_artifacts(s, "0123456789abcdef", &arts, &n, NULL), BO_ERR_NOT_FOUND);
    CHECK_EQ(job_store_list_artifacts(s, "../../etc/passwd", &arts, &n, NULL), BO_ERR_INVALID_ARG);
    CHECK(arts == NULL && n == 0);
    job_store_close(s);
}

/* Counts per state in one query match what listing by state finds. */
static void test_count_by_state(void) {
    job_store *s = open_store(fresh_db());
    uint64_t counts[JOB_STATE_COUNT];
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_count_by_state(s, counts, &err), &err);
    for (int i = 0; i < JOB_STATE_COUNT; ++i) {
        CHECK_EQ(counts[i], 0);
    }
    char ids[6][JOB_ID_SIZE], got[JOB_ID_SIZE];
    for (int i = 0; i < 6; ++i) {
        submit(s, 50, ids[i]);
    }
    claim(s, got);
    claim(s, got);
    CHECK_OK(job_store_finish(s, got, JOB_STATE_FAILED, "crash", &err), &err);
    CHECK_OK(job_store_cancel(s, ids[5], NULL, &err), &err);
    CHECK_OK(job_store_count_by_state(s, counts, &err), &err);
    CHECK_EQ(counts[JOB_STATE_QUEUED], 3);
    CHECK_EQ(counts[JOB_STATE_RUNNING], 1);
    CHECK_EQ(counts[JOB_STATE_FAILED], 1);
    CHECK_EQ(counts[JOB_STATE_CANCELED], 1);
    CHECK_EQ(counts[JOB_STATE_SUCCEEDED], 0);
    for (int i = 0; i < JOB_STATE_COUNT; ++i) {
        job_state st = (job_state)i;
        CHECK_EQ(counts[i], (uint64_t)count_jobs(s, &st));
    }
    job_store_close(s);
}

#define N_LIST 57

static void test_list_pagination(void) {
    job_store *s = open_store(fresh_db());
    static char ids[N_LIST][JOB_ID_SIZE];
    for (int i = 0; i < N_LIST; ++i) {
        submit(s, i % 3 * 40, ids[i]);
    }
    char got[JOB_ID_SIZE];
    for (int i = 0; i < 10; ++i) {
        claim(s, got); /* ten running, the rest queued */
    }
    for (size_t limit = 1; limit <= 60; limit += 11) {
        static char seen[N_LIST + 1][JOB_ID_SIZE];
        size_t n_seen = 0;
        char cursor[JOB_CURSOR_SIZE] = "";
        int64_t last_seq = 0;
        int pages = 0;
        do {
            job_record *recs = NULL;
            size_t n = 0;
            char next[JOB_CURSOR_SIZE];
            bo_error err;
            bo_error_clear(&err);
            CHECK_OK(job_store_list(s, NULL, limit, cursor, &recs, &n, next, &err), &err);
            CHECK_LE(n, limit);
            for (size_t i = 0; i < n && n_seen <= N_LIST; ++i) {
                CHECK_GT(recs[i].seq, last_seq);
                last_seq = recs[i].seq;
                memcpy(seen[n_seen++], recs[i].id, JOB_ID_SIZE);
            }
            job_record_array_free(recs, n);
            memcpy(cursor, next, sizeof cursor);
            ++pages;
        } while (cursor[0] && pages < 100);
        CHECK_EQ(n_seen, N_LIST);
        CHECK_EQ(pages, (N_LIST + (int)limit - 1) / (int)limit);
        /* Submission order itself, not sorted: every job once, in the order accepted
         * (most were submitted in the same millisecond). */
        for (size_t i = 0; i < n_seen && i < N_LIST; ++i) {
            CHECK_STR_EQ(seen[i], ids[i]);
        }
    }
    job_state queued = JOB_STATE_QUEUED, running = JOB_STATE_RUNNING;
    job_state failed = JOB_STATE_FAILED;
    CHECK_EQ(count_jobs(s, &queued), N_LIST - 10);
    CHECK_EQ(count_jobs(s, &running), 10);
    CHECK_EQ(count_jobs(s, &failed), 0);
    job_record *recs = NULL;
    size_t n = 0;
    char next[JOB_CURSOR_SIZE];
    const char *bad[] = {"x", "12.", "-5", "+5", " 12", "12 ", "1x", "0x10",
                         "99999999999999999999999", "12.0123456789abcdef"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        CHECK_EQ(job_store_list(s, NULL, 10, bad[i], &recs, &n, next, NULL), BO_ERR_INVALID_ARG);
        CHECK(recs == NULL);
    }
    CHECK_EQ(job_store_list(s, NULL, 0, NULL, &recs, &n, next, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_list(s, NULL, 1001, NULL, &recs, &n, next, NULL), BO_ERR_INVALID_ARG);
    job_store_close(s);
}

/* Artifacts and the final state in one transaction: all or nothing, one version step. */
static void test_finish_with_artifacts(void) {
    job_store *s = open_store(fresh_db());
    const char *sha1 = "a3f0000000000000000000000000000000000000000000000000000000000001";
    const char *sha2 = "b3f0000000000000000000000000000000000000000000000000000000000002";
    char id[JOB_ID_SIZE], got[JOB_ID_SIZE];
    submit(s, 50, id);
    bo_error err;
    bo_error_clear(&err);
    job_artifact_record arts[] = {
        {.name = "image.exr", .path = "/d/image.exr", .bytes = 10, .sha256 = sha1},
        {.name = "report.json", .path = "/d/report.json", .bytes = 3, .sha256 = sha2},
    };
    /* Queued: cannot finish, and nothing is recorded. */
    CHECK_EQ(job_store_finish_with_artifacts(s, id, JOB_STATE_SUCCEEDED, NULL, arts, 2, NULL),
             BO_ERR_CONFLICT);
    job_artifact *list = NULL;
    size_t n = 9;
    CHECK_OK(job_store_list_artifacts(s, id, &list, &n, &err), &err);
    CHECK_EQ(n, 0);
    job_artifact_array_free(list, n);
    claim(s, got);
    CHECK_STR_EQ(got, id);
    int64_t v0 = version_of(s, id);
    /* A bad record anywhere in the list: nothing changes. */
    job_artifact_record bad[] = {arts[0],
                                 {.name = "../x", .path = "/d/x", .bytes = 1, .sha256 = sha1}};
    CHECK_EQ(job_store_finish_with_artifacts(s, id, JOB_STATE_SUCCEEDED, NULL, bad, 2, NULL),
             BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_finish_with_artifacts(s, id, JOB_STATE_FAILED, NULL, arts, 2, NULL),
             BO_ERR_INVALID_ARG); /* a failure needs a reason */
    CHECK_EQ(state_of(s, id), JOB_STATE_RUNNING);
    CHECK_EQ(version_of(s, id), v0);
    CHECK_OK(job_store_list_artifacts(s, id, &list, &n, &err), &err);
    CHECK_EQ(n, 0);
    job_artifact_array_free(list, n);
    /* The real one: both records, succeeded, one version step. */
    CHECK_OK(job_store_finish_with_artifacts(s, id, JOB_STATE_SUCCEEDED, NULL, arts, 2, &err),
             &err);
    CHECK_EQ(state_of(s, id), JOB_STATE_SUCCEEDED);
    CHECK_EQ(version_of(s, id), v0 + 1);
    job_artifact art;
    CHECK_OK(job_store_get_artifact(s, id, "report.json", &art, &err), &err);
    CHECK_STR_EQ(art.path, "/d/report.json");
    CHECK_EQ(art.bytes, 3);
    CHECK_STR_EQ(art.sha256, sha2);
    job_artifact_clear(&art);
    CHECK_OK(job_store_list_artifacts(s, id, &list, &n, &err), &err);
    CHECK_EQ(n, 2);
    job_artifact_array_free(list, n);
    /* Terminal now: a second finish is a conflict and records nothing more. */
    job_artifact_record more = {
        .name = "diff.exr", .path = "/d/diff.exr", .bytes = 1, .sha256 = sha1};
    CHECK_EQ(job_store_finish_with_artifacts(s, id, JOB_STATE_FAILED, "x", &more, 1, NULL),
             BO_ERR_CONFLICT);
    CHECK_EQ(job_store_get_artifact(s, id, "diff.exr", &art, NULL), BO_ERR_NOT_FOUND);
    /* No artifacts at all is a plain finish. */
    char b[JOB_ID_SIZE];
    submit(s, 50, b);
    claim(s, got);
    CHECK_OK(job_store_finish_with_artifacts(s, b, JOB_STATE_FAILED, "timeout", NULL, 0, &err),
             &err);
    CHECK_EQ(state_of(s, b), JOB_STATE_FAILED);
    job_store_close(s);
}

/* The cheap version read follows every change; statements reused from the cache see
 * the changes of other connections. */
static void test_get_version(void) {
    const char *path = fresh_db();
    job_store *s = open_store(path);
    job_store *other = open_store(path);
    char id[JOB_ID_SIZE], got[JOB_ID_SIZE];
    submit(s, 50, id);
    bo_error err;
    bo_error_clear(&err);
    int64_t v = 0;
    job_state st = JOB_STATE_CANCELED;
    CHECK_OK(job_store_get_version(s, id, &v, &st, &err), &err);
    CHECK_EQ(v, 1);
    CHECK_EQ(st, JOB_STATE_QUEUED);
    claim(other, got);
    CHECK_OK(job_store_set_progress(other, id, "parsing", 0.5, &err), &err);
    for (int i = 0; i < 3; ++i) { /* the same cached statement, reset in between */
        CHECK_OK(job_store_get_version(s, id, &v, &st, &err), &err);
        CHECK_EQ(v, 3);
        CHECK_EQ(st, JOB_STATE_RUNNING);
        CHECK_EQ(v, version_of(s, id));
    }
    CHECK_OK(job_store_finish(other, id, JOB_STATE_SUCCEEDED, NULL, &err), &err);
    CHECK_OK(job_store_get_version(s, id, &v, &st, &err), &err);
    CHECK_EQ(v, 4);
    CHECK_EQ(st, JOB_STATE_SUCCEEDED);
    CHECK_EQ(job_store_get_version(s, "0123456789abcdef", &v, &st, NULL), BO_ERR_NOT_FOUND);
    CHECK_EQ(job_store_get_version(s, "../x", &v, &st, NULL), BO_ERR_INVALID_ARG);
    if (!store_on_pg()) {
        /* A checkpoint can run: no cached statement keeps a read transaction open. */
        sqlite3 *db = NULL;
        CHECK_EQ(sqlite3_open(path, &db), SQLITE_OK);
        CHECK_EQ(sqlite3_exec(db, "SELECT count(*) FROM jobs", NULL, NULL, NULL), SQLITE_OK);
        int log = -1, done = -1;
        CHECK_EQ(sqlite3_wal_checkpoint_v2(db, NULL, SQLITE_CHECKPOINT_TRUNCATE, &log, &done),
                 SQLITE_OK);
        CHECK_EQ(log, 0);
        sqlite3_close(db);
    }
    job_store_close(other);
    job_store_close(s);
}

/* A batch is one transaction: all its jobs and its row, or nothing, even when the
 * failure comes after some of its jobs were inserted; Idempotency-Key replays it. */
static void test_batch(void) {
    const char *path = fresh_db();
    job_store *s = open_store(path);
    bo_error err;
    bo_error_clear(&err);
    char lone[JOB_ID_SIZE];
    submit(s, 50, lone);
    job_store_batch_job jobs[3];
    memset(jobs, 0, sizeof jobs);
    const char *specs[3] = {"{\"scene\":\"a\"}", "{\"scene\":\"b\"}", "{\"scene\":\"c\"}"};
    for (int i = 0; i < 3; ++i) {
        jobs[i].spec_json = specs[i];
        jobs[i].priority = 10 * i;
    }
    char bid[JOB_ID_SIZE];
    bool replayed = true;
    CHECK_OK(job_store_submit_batch(s, "{\"names\":[1]}", jobs, 3, "nightly-1", "h1", 0, bid,
                                    &replayed, &err),
             &err);
    CHECK(!replayed);
    CHECK(job_id_is_valid(bid));
    job_batch_record rec;
    CHECK_OK(job_store_get_batch(s, bid, &rec, &err), &err);
    CHECK_STR_EQ(rec.record_json ? rec.record_json : "", "{\"names\":[1]}");
    CHECK_EQ(rec.n_jobs, 3);
    CHECK_EQ(rec.seq, 1);
    for (size_t i = 0; i < rec.n_jobs && i < 3; ++i) {
        CHECK_STR_EQ(rec.job_ids[i], jobs[i].id);
        job_record *r = NULL;
        CHECK_OK(job_store_get(s, jobs[i].id, &r, &err), &err);
        if (r) {
            CHECK_STR_EQ(r->spec_json, specs[i]);
            CHECK_EQ(r->priority, 10 * (int)i);
            CHECK_STR_EQ(r->batch_id ? r->batch_id : "", bid);
            CHECK_EQ(r->state, JOB_STATE_QUEUED);
        }
        job_record_free(r);
    }
    job_batch_record_clear(&rec);

    /* The same key and body: the same batch and jobs, nothing added. */
    job_store_batch_job again[3];
    memcpy(again, jobs, sizeof again);
    char bid2[JOB_ID_SIZE];
    CHECK_OK(job_store_submit_batch(s, "{\"names\":[1]}", again, 3, "nightly-1", "h1", 0, bid2,
                                    &replayed, &err),
             &err);
    CHECK(replayed);
    CHECK_STR_EQ(bid2, bid);
    for (int i = 0; i < 3; ++i) {
        CHECK_STR_EQ(again[i].id, jobs[i].id);
    }
    CHECK_EQ(count_jobs(s, NULL), 4);
    /* Another body: a conflict naming the batch. Job keys are a separate name space. */
    CHECK_EQ(job_store_submit_batch(s, "{}", again, 3, "nightly-1", "h2", 0, bid2, NULL, &err),
             BO_ERR_CONFLICT);
    CHECK_STR_EQ(bid2, bid);
    char jid[JOB_ID_SIZE];
    CHECK_OK(job_store_submit(s, SPEC, 50, "nightly-1", "h3", 0, jid, &replayed, &err), &err);
    CHECK(!replayed);

    /* The queue cap counts the whole batch: 5 queued, cap 7, a batch of 3 does not fit. */
    CHECK_EQ(job_store_submit_batch(s, "{}", again, 3, NULL, NULL, 7, bid2, NULL, &err),
             BO_ERR_LIMIT);
    CHECK_STR_EQ(bid2, "");
    CHECK_OK(job_store_submit_batch(s, "{}", again, 2, NULL, NULL, 7, bid2, NULL, &err), &err);
    job_store_close(s);
    CHECK_EQ(db_count("SELECT count(*) FROM jobs"), 7);
    CHECK_EQ(db_count("SELECT count(*) FROM batches"), 2);

    /* A failure after two of three jobs were inserted leaves nothing behind. */
    CHECK(db_run(store_on_pg()
                     ? "CREATE FUNCTION bo_test_third_fails() RETURNS trigger LANGUAGE plpgsql"
                       " AS $$ BEGIN IF NEW.batch_pos = 2 THEN"
                       " RAISE EXCEPTION 'injected failure'; END IF; RETURN NEW; END $$;"
                       "CREATE TRIGGER third_fails BEFORE INSERT ON jobs FOR EACH ROW"
                       " EXECUTE FUNCTION bo_test_third_fails()"
                     : "CREATE TRIGGER third_fails BEFORE INSERT ON jobs WHEN NEW.batch_pos = 2"
                       " BEGIN SELECT RAISE(ABORT, 'injected failure'); END",
                 NULL));
    s = open_store(path);
    bo_error_clear(&err);
    CHECK_EQ(job_store_submit_batch(s, "{}", again, 3, "k-fail", "h", 0, bid2, NULL, &err),
             BO_ERR_IO);
    CHECK_CONTAINS(err.message, "injected failure");
    CHECK_STR_EQ(bid2, "");
    CHECK_STR_EQ(again[0].id, "");
    job_store_close(s);
    CHECK_EQ(db_count("SELECT count(*) FROM jobs"), 7);
    CHECK_EQ(db_count("SELECT count(*) FROM batches"), 2);

    s = open_store(path);
    CHECK_EQ(job_store_get_batch(s, "0123456789abcdef", &rec, NULL), BO_ERR_NOT_FOUND);
    CHECK_EQ(job_store_get_batch(s, "../x", &rec, NULL), BO_ERR_INVALID_ARG);
    CHECK(rec.record_json == NULL && rec.job_ids == NULL);
    CHECK_EQ(job_store_submit_batch(s, "{}", again, 0, NULL, NULL, 0, bid2, NULL, NULL),
             BO_ERR_INVALID_ARG);
    job_store_close(s);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_submit_get),      BO_TEST(test_state_machine),
        BO_TEST(test_claim_order),     BO_TEST(test_idempotency),
        BO_TEST(test_queue_depth),     BO_TEST(test_bad_ids),
        BO_TEST(test_artifacts),       BO_TEST(test_count_by_state),
        BO_TEST(test_list_pagination), BO_TEST(test_finish_with_artifacts),
        BO_TEST(test_get_version),     BO_TEST(test_batch),
    };
    return store_test_main(argc, argv, cases, sizeof cases / sizeof cases[0], NULL, 0, NULL, 0);
}
