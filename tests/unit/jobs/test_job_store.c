/* The durable job store (jobs/job_store.h) on either back end: state machine, claim order,
 * concurrent claims from several connections, idempotency keys, queue depth, id validation,
 * keyset pagination (also while others submit), leases between two nodes, recovery and
 * drain, artifacts and batches. Without options on a temp SQLite file (plus its WAL mode and
 * the migration of a version-1 file); with --store-url-file FILE on the PostgreSQL database
 * that FILE names (store_test_db.h), plus its schema table, concurrent schema creation and a
 * connection the server dropped. */
#include "check.h"
#include "jobs/job_store.h"
#include "jobs/job_store_batch.h"
#include "store_test_db.h"

#include <errno.h>
#include <pthread.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define SPEC "{\"scene\":\"bunny\",\"render\":{\"width\":64}}"

static job_store *open_store(const char *path) {
    job_store *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_open(path, NULL, &s, &err), &err);
    if (!s) {
        abort();
    }
    return s;
}

static void submit(job_store *s, int priority, char id[JOB_ID_SIZE]) {
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_submit(s, SPEC, priority, NULL, NULL, 0, id, NULL, &err), &err);
}

/* The state of id, or -1 when it cannot be read. */
static int state_of(job_store *s, const char *id) {
    job_record *r = NULL;
    int st = job_store_get(s, id, &r, NULL) == BO_OK ? (int)r->state : -1;
    job_record_free(r);
    return st;
}

static int64_t version_of(job_store *s, const char *id) {
    job_record *r = NULL;
    int64_t v = job_store_get(s, id, &r, NULL) == BO_OK ? r->version : -1;
    job_record_free(r);
    return v;
}

/* Claims one job and returns its id in id (CHECKs that one was claimed). */
static void claim(job_store *s, char id[JOB_ID_SIZE]) {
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

static void test_wal_and_schema(void) {
    const char *path = fresh_db();
    job_store *s = open_store(path);
    char id[JOB_ID_SIZE];
    submit(s, 50, id);
    job_store_close(s);

    sqlite3 *db = NULL;
    CHECK_EQ(sqlite3_open(path, &db), SQLITE_OK);
    sqlite3_stmt *st = NULL;
    CHECK_EQ(sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &st, NULL), SQLITE_OK);
    CHECK_EQ(sqlite3_step(st), SQLITE_ROW);
    CHECK_STR_EQ((const char *)sqlite3_column_text(st, 0), "wal");
    CHECK_EQ(sqlite3_finalize(st), SQLITE_OK);
    CHECK_EQ(sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &st, NULL), SQLITE_OK);
    CHECK_EQ(sqlite3_step(st), SQLITE_ROW);
    CHECK_EQ(sqlite3_column_int(st, 0), JOB_STORE_SCHEMA_VERSION);
    CHECK_EQ(sqlite3_finalize(st), SQLITE_OK);

    /* Reopening an existing database keeps its jobs. */
    s = open_store(path);
    CHECK_EQ(state_of(s, id), JOB_STATE_QUEUED);
    job_store_close(s);

    /* A newer schema is refused, naming the version. */
    CHECK_EQ(sqlite3_exec(db, "PRAGMA user_version = 99", NULL, NULL, NULL), SQLITE_OK);
    CHECK_EQ(sqlite3_close(db), SQLITE_OK);
    bo_error err;
    bo_error_clear(&err);
    s = NULL;
    CHECK_EQ(job_store_open(path, NULL, &s, &err), BO_ERR_CONFLICT);
    CHECK(s == NULL);
    CHECK_CONTAINS(err.message, "99");
}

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
    CHECK_EQ(job_store_set_progress(s, a, "x", NAN, NULL), BO_ERR_INVALID_ARG);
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

#define N_CONCURRENT 200
#define MAX_CLAIMERS 4

static pthread_barrier_t start_line;
static pthread_barrier_t first_claims;

typedef struct claimer {
    const char *path;
    char ids[N_CONCURRENT][JOB_ID_SIZE];
    int n;
    int errors;
} claimer;

static void *claim_loop(void *arg) {
    claimer *c = arg;
    job_store *s = NULL;
    if (job_store_open(c->path, NULL, &s, NULL) != BO_OK) {
        c->errors++;
    }
    (void)pthread_barrier_wait(&start_line); /* every connection open, then race */
    if (!s) {
        (void)pthread_barrier_wait(&first_claims); /* the others must not wait forever */
        return NULL;
    }
    for (bool first = true; s; first = false) {
        job_record *r = NULL;
        bo_status st = job_store_claim(s, &r, NULL);
        if (first) {
            /* SQLite's busy handler backs off in growing sleeps, so a connection that lost
               the first race can sleep through every later claim; meeting again after one
               claim each makes every connection take part, and the rest stays a race. */
            (void)pthread_barrier_wait(&first_claims);
        }
        if (st == BO_ERR_NOT_FOUND) {
            break;
        }
        if (st != BO_OK || c->n >= N_CONCURRENT) {
            c->errors++;
            job_record_free(r);
            break;
        }
        memcpy(c->ids[c->n++], r->id, JOB_ID_SIZE);
        job_record_free(r);
        /* A worker works between claims; this gives the other connections their turns. */
        (void)nanosleep(&(struct timespec){0, 300 * 1000}, NULL);
    }
    job_store_close(s);
    return NULL;
}

static int cmp_id(const void *a, const void *b) {
    return strcmp(a, b);
}

/* Several connections (threads, each with its own store) claim 200 queued jobs at once:
 * every job is claimed exactly once, and every connection takes part. SQLite has one writer
 * at a time, so two connections are its real case; PostgreSQL claims concurrently
 * (SKIP LOCKED), so more of them race there. */
static void test_concurrent_claim(void) {
    const char *path = fresh_db();
    const int n_claimers = store_on_pg() ? MAX_CLAIMERS : 2;
    job_store *s = open_store(path);
    static char submitted[N_CONCURRENT][JOB_ID_SIZE];
    for (int i = 0; i < N_CONCURRENT; ++i) {
        submit(s, (i * 37) % 101, submitted[i]);
    }
    static claimer c[MAX_CLAIMERS];
    pthread_t th[MAX_CLAIMERS];
    CHECK_EQ(pthread_barrier_init(&start_line, NULL, (unsigned)n_claimers), 0);
    CHECK_EQ(pthread_barrier_init(&first_claims, NULL, (unsigned)n_claimers), 0);
    for (int t = 0; t < n_claimers; ++t) {
        memset(&c[t], 0, sizeof c[t]);
        c[t].path = path;
        CHECK_EQ(pthread_create(&th[t], NULL, claim_loop, &c[t]), 0);
    }
    int total = 0;
    for (int t = 0; t < n_claimers; ++t) {
        CHECK_EQ(pthread_join(th[t], NULL), 0);
        CHECK_EQ(c[t].errors, 0);
        CHECK_GT(c[t].n, 0); /* every connection really claimed */
        total += c[t].n;
    }
    CHECK_EQ(pthread_barrier_destroy(&start_line), 0);
    CHECK_EQ(pthread_barrier_destroy(&first_claims), 0);
    CHECK_EQ(total, N_CONCURRENT);
    static char all[MAX_CLAIMERS * N_CONCURRENT][JOB_ID_SIZE];
    int n = 0;
    for (int t = 0; t < n_claimers; ++t) {
        for (int i = 0; i < c[t].n; ++i) {
            memcpy(all[n++], c[t].ids[i], JOB_ID_SIZE);
        }
    }
    /* Sorted only to compare two sets: the claim order has its own test. */
    qsort(all, (size_t)n, JOB_ID_SIZE, cmp_id);
    qsort(submitted, N_CONCURRENT, JOB_ID_SIZE, cmp_id);
    for (int i = 0; i < n && i < N_CONCURRENT; ++i) {
        CHECK_STR_EQ(all[i], submitted[i]); /* each job claimed exactly once */
    }
    for (int i = 0; i < N_CONCURRENT; ++i) {
        CHECK_EQ(state_of(s, submitted[i]), JOB_STATE_RUNNING);
    }
    job_store_close(s);
}

/* Number of jobs stored, by listing them all. */
static size_t count_jobs(job_store *s, const job_state *state) {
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

/* Recovery in-process: attempts are counted on crash recovery, not on drain, and a job
 * whose attempts are used up fails with reason "crash". */
static void test_recover_attempts(void) {
    const char *path = fresh_db();
    job_store_options opts;
    job_store_options_defaults(&opts);
    opts.max_attempts = 2;
    job_store *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_open(path, &opts, &s, &err), &err);
    if (!s) {
        return;
    }
    char a[JOB_ID_SIZE], b[JOB_ID_SIZE], c[JOB_ID_SIZE], got[JOB_ID_SIZE];
    job_state now;
    submit(s, 90, a);
    submit(s, 50, b);
    submit(s, 10, c);
    claim(s, got);
    claim(s, got);
    CHECK_OK(job_store_cancel(s, b, &now, &err), &err);
    CHECK_EQ(now, JOB_STATE_CANCEL_REQUESTED);

    /* Drain: a back to queued, attempt not counted; b (cancel requested) canceled. */
    size_t n_req = 99, n_fail = 99, n_canc = 99;
    CHECK_OK(job_store_requeue_running(s, &n_req, &err), &err);
    CHECK_EQ(n_req, 1);
    CHECK_EQ(state_of(s, a), JOB_STATE_QUEUED);
    CHECK_EQ(state_of(s, b), JOB_STATE_CANCELED);
    job_record *r = NULL;
    CHECK_OK(job_store_get(s, a, &r, &err), &err);
    CHECK_EQ(r ? r->attempt : -1, 1);
    job_record_free(r);

    /* Crash 1: a requeued with attempt 2. c stays queued, untouched. */
    claim(s, got);
    CHECK_STR_EQ(got, a);
    CHECK_OK(job_store_set_progress(s, a, "rendering", 0.5, &err), &err);
    CHECK_OK(job_store_recover(s, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 1);
    CHECK_EQ(n_fail, 0);
    CHECK_EQ(n_canc, 0);
    r = NULL;
    CHECK_OK(job_store_get(s, a, &r, &err), &err);
    if (r) {
        CHECK_EQ(r->state, JOB_STATE_QUEUED);
        CHECK_EQ(r->attempt, 2);
        CHECK(r->phase == NULL);
        CHECK_DBL_EQ(r->progress, 0.0);
    }
    job_record_free(r);
    CHECK_EQ(state_of(s, c), JOB_STATE_QUEUED);

    /* Crash 2: attempts used up, a fails with reason crash. */
    claim(s, got);
    CHECK_STR_EQ(got, a);
    CHECK_OK(job_store_recover(s, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 0);
    CHECK_EQ(n_fail, 1);
    r = NULL;
    CHECK_OK(job_store_get(s, a, &r, &err), &err);
    if (r) {
        CHECK_EQ(r->state, JOB_STATE_FAILED);
        CHECK_STR_EQ(r->reason, "crash");
        CHECK_EQ(r->attempt, 2);
    }
    job_record_free(r);

    /* Nothing running: recovery changes nothing. */
    CHECK_OK(job_store_recover(s, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req + n_fail + n_canc, 0);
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

/* Copies file from to to (CHECKs each step). */
static void copy_file(const char *from, const char *to) {
    FILE *in = fopen(from, "rb");
    FILE *out = fopen(to, "wb");
    CHECK(in != NULL && out != NULL);
    char buf[8192];
    size_t n;
    while (in && out && (n = fread(buf, 1, sizeof buf, in)) > 0) {
        CHECK_EQ(fwrite(buf, 1, n, out), n);
    }
    if (in) {
        fclose(in);
    }
    if (out) {
        CHECK_EQ(fclose(out), 0);
    }
}

/* A version-1 database, as the previous release wrote it (data/jobs_v1.db: seven jobs,
 * one canceled, the last with Idempotency-Key "k1"), is moved forward on open: its jobs
 * keep the order they were accepted in even though their clock went backwards, new jobs
 * come after them, and keys still deduplicate. */
static void test_migrate_v1(void) {
    const char *path = fresh_db();
    copy_file(BO_JOBS_TEST_DATA "/jobs_v1.db", path);
    sqlite3 *db = NULL;
    CHECK_EQ(sqlite3_open(path, &db), SQLITE_OK);
    /* The clock stepped back between every two submissions. */
    CHECK_EQ(sqlite3_exec(db, "UPDATE jobs SET created_at = 1800000000000 - rowid * 1000",
                          NULL, NULL, NULL),
             SQLITE_OK);
    enum { N_OLD = 7 };
    char old_ids[N_OLD][JOB_ID_SIZE];
    sqlite3_stmt *st = NULL;
    CHECK_EQ(sqlite3_prepare_v2(db, "SELECT id FROM jobs ORDER BY rowid", -1, &st, NULL),
             SQLITE_OK);
    int n_old = 0;
    while (n_old < N_OLD && sqlite3_step(st) == SQLITE_ROW) {
        snprintf(old_ids[n_old++], JOB_ID_SIZE, "%s", (const char *)sqlite3_column_text(st, 0));
    }
    CHECK_EQ(sqlite3_finalize(st), SQLITE_OK);
    CHECK_EQ(n_old, N_OLD);
    char k1_hash[128] = "";
    CHECK_EQ(sqlite3_prepare_v2(db, "SELECT body_hash FROM jobs WHERE idempotency_key = 'k1'",
                                -1, &st, NULL),
             SQLITE_OK);
    CHECK_EQ(sqlite3_step(st), SQLITE_ROW);
    snprintf(k1_hash, sizeof k1_hash, "%s", (const char *)sqlite3_column_text(st, 0));
    CHECK_EQ(sqlite3_finalize(st), SQLITE_OK);
    CHECK_EQ(sqlite3_close(db), SQLITE_OK);

    for (int round = 0; round < 2; ++round) { /* the second open finds version 2 */
        job_store *s = open_store(path);
        char new_id[JOB_ID_SIZE];
        submit(s, 50, new_id);
        job_record *recs = NULL;
        size_t n = 0;
        char next[JOB_CURSOR_SIZE];
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(job_store_list(s, NULL, 100, NULL, &recs, &n, next, &err), &err);
        CHECK_EQ(n, (size_t)(N_OLD + 1 + round));
        for (size_t i = 0; i < n && i < N_OLD; ++i) {
            CHECK_STR_EQ(recs[i].id, old_ids[i]);
            CHECK_EQ(recs[i].seq, (int64_t)i + 1);
        }
        if (n == (size_t)(N_OLD + 1 + round)) {
            CHECK_STR_EQ(recs[n - 1].id, new_id);
            CHECK_EQ(recs[n - 1].seq, (int64_t)n);
        }
        CHECK_EQ(recs[0].state, JOB_STATE_CANCELED);
        job_record_array_free(recs, n);

        /* The cursor of a page continues after it. */
        CHECK_OK(job_store_list(s, NULL, 3, NULL, &recs, &n, next, &err), &err);
        CHECK_STR_EQ(next, "3");
        job_record_array_free(recs, n);
        char cursor[JOB_CURSOR_SIZE];
        memcpy(cursor, next, sizeof cursor);
        CHECK_OK(job_store_list(s, NULL, 3, cursor, &recs, &n, next, &err), &err);
        CHECK_EQ(n, 3);
        if (n == 3) {
            CHECK_STR_EQ(recs[0].id, old_ids[3]);
        }
        job_record_array_free(recs, n);

        char again[JOB_ID_SIZE];
        bool replayed = false;
        CHECK_OK(job_store_submit(s, SPEC, 50, "k1", k1_hash, 0, again, &replayed, &err), &err);
        CHECK(replayed);
        CHECK_STR_EQ(again, old_ids[N_OLD - 1]);

        /* Claims follow the submission order too: the oldest queued job first. */
        if (round == 0) {
            char got[JOB_ID_SIZE];
            claim(s, got);
            CHECK_STR_EQ(got, old_ids[1]);
        }
        job_store_close(s);
    }
    CHECK_EQ(sqlite3_open(path, &db), SQLITE_OK);
    CHECK_EQ(sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &st, NULL), SQLITE_OK);
    CHECK_EQ(sqlite3_step(st), SQLITE_ROW);
    CHECK_EQ(sqlite3_column_int(st, 0), JOB_STORE_SCHEMA_VERSION);
    CHECK_EQ(sqlite3_finalize(st), SQLITE_OK);
    CHECK_EQ(sqlite3_close(db), SQLITE_OK);
}

/* Jobs submitted by several connections at once while another pages through the list
 * with the cursor: the lister sees every job exactly once, in seq order, and the numbers
 * have no gaps. A sequence drawn before commit would let a later page pass a number that
 * an earlier transaction fills in afterwards, and that job would never be listed. */
#define N_SUBMITTERS  4
#define N_PER_SUBMIT  50
#define N_LIST_SUBMIT (N_SUBMITTERS * N_PER_SUBMIT)

typedef struct submitter {
    const char *loc;
    int errors;
} submitter;

static void *submit_loop(void *arg) {
    submitter *sub = arg;
    job_store *s = NULL;
    if (job_store_open(sub->loc, NULL, &s, NULL) != BO_OK) {
        sub->errors++;
    }
    (void)pthread_barrier_wait(&start_line);
    for (int i = 0; s && i < N_PER_SUBMIT; ++i) {
        char id[JOB_ID_SIZE];
        sub->errors += job_store_submit(s, SPEC, 50, NULL, NULL, 0, id, NULL, NULL) != BO_OK;
    }
    job_store_close(s);
    return NULL;
}

static void test_list_while_submitting(void) {
    const char *loc = fresh_db();
    job_store *s = open_store(loc);
    static submitter subs[N_SUBMITTERS];
    pthread_t th[N_SUBMITTERS];
    CHECK_EQ(pthread_barrier_init(&start_line, NULL, N_SUBMITTERS + 1), 0);
    for (int t = 0; t < N_SUBMITTERS; ++t) {
        subs[t] = (submitter){.loc = loc};
        CHECK_EQ(pthread_create(&th[t], NULL, submit_loop, &subs[t]), 0);
    }
    (void)pthread_barrier_wait(&start_line);
    static char seen[N_LIST_SUBMIT][JOB_ID_SIZE];
    int n_seen = 0, errors = 0;
    int64_t last = 0;
    int64_t deadline = 0;
    for (int round = 0; n_seen < N_LIST_SUBMIT && errors == 0; ++round) {
        char cursor[JOB_CURSOR_SIZE], next[JOB_CURSOR_SIZE];
        (void)snprintf(cursor, sizeof cursor, "%lld", (long long)last);
        job_record *recs = NULL;
        size_t n = 0;
        bo_error err;
        bo_error_clear(&err);
        if (job_store_list(s, NULL, 7, cursor, &recs, &n, next, &err) != BO_OK) {
            fprintf(stderr, "list: %s\n", err.message);
            errors++;
        }
        for (size_t i = 0; i < n; ++i) {
            CHECK_EQ(recs[i].seq, last + 1); /* in order, and no number passed over */
            last = recs[i].seq;
            if (n_seen < N_LIST_SUBMIT) {
                memcpy(seen[n_seen++], recs[i].id, JOB_ID_SIZE);
            }
        }
        job_record_array_free(recs, n);
        struct timespec now;
        (void)clock_gettime(CLOCK_MONOTONIC, &now);
        int64_t now_ms = (int64_t)now.tv_sec * 1000 + now.tv_nsec / 1000000;
        deadline = round == 0 ? now_ms + 30000 : deadline;
        if (now_ms > deadline) {
            fprintf(stderr, "listing saw %d of %d jobs in 30 s\n", n_seen, N_LIST_SUBMIT);
            errors++;
        }
    }
    for (int t = 0; t < N_SUBMITTERS; ++t) {
        CHECK_EQ(pthread_join(th[t], NULL), 0);
        CHECK_EQ(subs[t].errors, 0);
    }
    CHECK_EQ(pthread_barrier_destroy(&start_line), 0);
    CHECK_EQ(errors, 0);
    CHECK_EQ(n_seen, N_LIST_SUBMIT);
    CHECK_EQ(count_jobs(s, NULL), N_LIST_SUBMIT);
    /* Sorted only to find duplicates; the order was checked above (seq + 1 each). */
    qsort(seen, (size_t)n_seen, JOB_ID_SIZE, cmp_id);
    for (int i = 1; i < n_seen; ++i) {
        CHECK(strcmp(seen[i - 1], seen[i]) != 0);
    }
    job_store_close(s);
}

/* Leases between two nodes, "a" and "b", on one queue. LEASE_MS is short so that a lease
 * runs out within the test; the waits are LEASE_MS plus a margin. */
#define LEASE_MS 300

static job_store *open_node(const char *loc, const char *node, int lease_ms, int max_attempts) {
    job_store_options opts;
    job_store_options_defaults(&opts);
    (void)snprintf(opts.node, sizeof opts.node, "%s", node);
    opts.lease_ms = lease_ms;
    opts.max_attempts = max_attempts;
    job_store *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_open(loc, &opts, &s, &err), &err);
    if (!s) {
        abort();
    }
    return s;
}

static void sleep_ms(int ms) {
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
    }
}

static void wait_past_lease(void) {
    sleep_ms(LEASE_MS + 150);
}

static int64_t wall_ms(void) {
    struct timespec ts;
    (void)clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

/* The record of id (CHECKs that it reads; abort when it does not, nothing to test then). */
static job_record *get_rec(job_store *s, const char *id) {
    job_record *r = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_get(s, id, &r, &err), &err);
    if (!r) {
        abort();
    }
    return r;
}

/* Only the lease's owner reports, renews or finishes; after the lease runs out the job is
 * requeued (attempt + 1), the other node claims it, and the first owner's late finish is
 * refused: the job succeeds exactly once. */
static void test_lease_conflicts(void) {
    const char *loc = fresh_db();
    job_store *a = open_node(loc, "a", LEASE_MS, 3);
    job_store *b = open_node(loc, "b", LEASE_MS, 3);
    CHECK(strncmp(job_store_owner(a), "a/", 2) == 0);
    CHECK(strncmp(job_store_owner(b), "b/", 2) == 0);
    char id[JOB_ID_SIZE], got[JOB_ID_SIZE];
    submit(a, 50, id);
    int64_t before = wall_ms();
    claim(a, got);
    CHECK_STR_EQ(got, id);
    job_record *r = get_rec(b, id);
    CHECK_STR_EQ(r->owner, job_store_owner(a));
    CHECK_GE(r->lease_until, before + LEASE_MS);
    CHECK_LE(r->lease_until, wall_ms() + LEASE_MS);
    CHECK_EQ(r->attempt, 1);
    int64_t v = r->version;
    job_record_free(r);

    bo_error err;
    bo_error_clear(&err);
    job_state st = JOB_STATE_QUEUED;
    CHECK_OK(job_store_heartbeat(a, id, &st, &err), &err);
    CHECK_EQ(st, JOB_STATE_RUNNING);
    CHECK_EQ(version_of(a, id), v); /* a heartbeat is not a change */
    bo_error_clear(&err);
    CHECK_EQ(job_store_heartbeat(b, id, &st, &err), BO_ERR_CONFLICT);
    CHECK_CONTAINS(err.message, "another owner's lease");
    bo_error_clear(&err);
    CHECK_EQ(job_store_set_progress(b, id, "rendering", 0.5, &err), BO_ERR_CONFLICT);
    CHECK_CONTAINS(err.message, "lease");
    bo_error_clear(&err);
    CHECK_EQ(job_store_finish(b, id, JOB_STATE_SUCCEEDED, NULL, &err), BO_ERR_CONFLICT);
    CHECK_CONTAINS(err.message, "lease");
    CHECK_EQ(state_of(a, id), JOB_STATE_RUNNING);
    CHECK_EQ(version_of(a, id), v); /* refused changes change nothing */
    CHECK_OK(job_store_set_progress(a, id, "rendering", 0.5, &err), &err);

    /* Renewed just now: nothing has run out. */
    size_t n_req = 9, n_fail = 9, n_canc = 9;
    CHECK_OK(job_store_requeue_expired(b, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req + n_fail + n_canc, 0);
    CHECK_EQ(state_of(a, id), JOB_STATE_RUNNING);

    wait_past_lease();
    CHECK_OK(job_store_requeue_expired(b, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 1);
    CHECK_EQ(n_fail, 0);
    CHECK_EQ(n_canc, 0);
    r = get_rec(a, id);
    CHECK_EQ(r->state, JOB_STATE_QUEUED);
    CHECK_EQ(r->attempt, 2);
    CHECK(r->owner == NULL);
    CHECK_EQ(r->lease_until, 0);
    CHECK(r->phase == NULL);
    job_record_free(r);
    CHECK_EQ(job_store_heartbeat(a, id, &st, NULL), BO_ERR_CONFLICT); /* a's lease is gone */

    claim(b, got);
    CHECK_STR_EQ(got, id);
    bo_error_clear(&err);
    CHECK_EQ(job_store_finish(a, id, JOB_STATE_SUCCEEDED, NULL, &err), BO_ERR_CONFLICT);
    CHECK_CONTAINS(err.message, "another owner's lease");
    CHECK_EQ(job_store_set_progress(a, id, "rendering", 0.9, NULL), BO_ERR_CONFLICT);
    bo_error_clear(&err);
    CHECK_OK(job_store_finish(b, id, JOB_STATE_SUCCEEDED, NULL, &err), &err);
    CHECK_EQ(job_store_finish(a, id, JOB_STATE_SUCCEEDED, NULL, NULL), BO_ERR_CONFLICT);
    uint64_t counts[JOB_STATE_COUNT];
    CHECK_OK(job_store_count_by_state(a, counts, &err), &err);
    CHECK_EQ(counts[JOB_STATE_SUCCEEDED], 1);
    CHECK_EQ(counts[JOB_STATE_RUNNING], 0);
    r = get_rec(a, id);
    CHECK_EQ(r->state, JOB_STATE_SUCCEEDED);
    CHECK_STR_EQ(r->owner, job_store_owner(b)); /* who ran it */
    CHECK_EQ(r->lease_until, 0);
    job_record_free(r);
    job_store_close(b);
    job_store_close(a);
}

/* Start-up recovery of a restarted node: a new store of node "a" (the same owner prefix
 * "a/" as the store that claimed; a new process would also have a new instance id) takes
 * the jobs node a held, whether or not their lease ran out, and leaves node b's alone. */
static void test_lease_recover_restarted_node(void) {
    const char *loc = fresh_db();
    job_store *a1 = open_node(loc, "a", 60000, 3);
    job_store *b = open_node(loc, "b", 60000, 3);
    char x[JOB_ID_SIZE], y[JOB_ID_SIZE], z[JOB_ID_SIZE], got[JOB_ID_SIZE];
    submit(a1, 90, x);
    submit(a1, 80, z);
    submit(a1, 10, y);
    claim(a1, got);
    CHECK_STR_EQ(got, x);
    claim(a1, got);
    CHECK_STR_EQ(got, z);
    claim(b, got);
    CHECK_STR_EQ(got, y);
    bo_error err;
    bo_error_clear(&err);
    job_state now;
    CHECK_OK(job_store_cancel(b, z, &now, &err), &err);
    CHECK_EQ(now, JOB_STATE_CANCEL_REQUESTED);

    job_store *a2 = open_node(loc, "a", 60000, 3);
    CHECK(strncmp(job_store_owner(a2), "a/", 2) == 0);
    size_t n_req = 9, n_fail = 9, n_canc = 9;
    CHECK_OK(job_store_requeue_expired(a2, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req + n_fail + n_canc, 0); /* no lease ran out */
    CHECK_OK(job_store_recover(a2, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 1);
    CHECK_EQ(n_fail, 0);
    CHECK_EQ(n_canc, 1);
    job_record *r = get_rec(b, x);
    CHECK_EQ(r->state, JOB_STATE_QUEUED);
    CHECK_EQ(r->attempt, 2);
    CHECK(r->owner == NULL);
    job_record_free(r);
    CHECK_EQ(state_of(b, z), JOB_STATE_CANCELED);
    r = get_rec(b, y);
    CHECK_EQ(r->state, JOB_STATE_RUNNING);
    CHECK_EQ(r->attempt, 1);
    CHECK_STR_EQ(r->owner, job_store_owner(b));
    job_record_free(r);
    CHECK_EQ(job_store_finish(a1, x, JOB_STATE_SUCCEEDED, NULL, NULL), BO_ERR_CONFLICT);
    CHECK_OK(job_store_finish(b, y, JOB_STATE_SUCCEEDED, NULL, &err), &err);
    job_store_close(a2);
    job_store_close(b);
    job_store_close(a1);
}

/* A drain (requeue_running) gives back this owner's jobs only, without counting an
 * attempt. */
static void test_lease_requeue_running_own(void) {
    const char *loc = fresh_db();
    job_store *a = open_node(loc, "a", 60000, 3);
    job_store *b = open_node(loc, "b", 60000, 3);
    char p[JOB_ID_SIZE], q[JOB_ID_SIZE], got[JOB_ID_SIZE];
    submit(a, 90, p);
    submit(a, 10, q);
    claim(a, got);
    CHECK_STR_EQ(got, p);
    claim(b, got);
    CHECK_STR_EQ(got, q);
    bo_error err;
    bo_error_clear(&err);
    size_t n = 9;
    CHECK_OK(job_store_requeue_running(a, &n, &err), &err);
    CHECK_EQ(n, 1);
    job_record *r = get_rec(a, p);
    CHECK_EQ(r->state, JOB_STATE_QUEUED);
    CHECK_EQ(r->attempt, 1);
    CHECK(r->owner == NULL);
    job_record_free(r);
    r = get_rec(a, q);
    CHECK_EQ(r->state, JOB_STATE_RUNNING);
    CHECK_STR_EQ(r->owner, job_store_owner(b));
    job_record_free(r);
    CHECK_OK(job_store_requeue_running(b, &n, &err), &err);
    CHECK_EQ(n, 1);
    CHECK_EQ(state_of(a, q), JOB_STATE_QUEUED);
    CHECK_OK(job_store_requeue_running(a, &n, &err), &err);
    CHECK_EQ(n, 0);
    job_store_close(b);
    job_store_close(a);
}

/* Expiry counts attempts: with max_attempts 2, the second lease to run out fails the job
 * with reason "crash"; a cancel_requested job whose lease runs out is canceled. */
static void test_lease_attempts_exhausted(void) {
    const char *loc = fresh_db();
    job_store *a = open_node(loc, "a", LEASE_MS, 2);
    job_store *b = open_node(loc, "b", LEASE_MS, 2);
    char j[JOB_ID_SIZE], k[JOB_ID_SIZE], got[JOB_ID_SIZE];
    submit(a, 50, j);
    claim(a, got);
    wait_past_lease();
    bo_error err;
    bo_error_clear(&err);
    size_t n_req = 9, n_fail = 9, n_canc = 9;
    CHECK_OK(job_store_requeue_expired(b, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 1);
    CHECK_EQ(n_fail, 0);
    claim(b, got);
    CHECK_STR_EQ(got, j);
    wait_past_lease();
    CHECK_OK(job_store_requeue_expired(a, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 0);
    CHECK_EQ(n_fail, 1);
    CHECK_EQ(n_canc, 0);
    job_record *r = get_rec(a, j);
    CHECK_EQ(r->state, JOB_STATE_FAILED);
    CHECK_STR_EQ(r->reason, "crash");
    CHECK_EQ(r->attempt, 2);
    CHECK_EQ(r->lease_until, 0);
    job_record_free(r);
    CHECK_EQ(job_store_finish(b, j, JOB_STATE_SUCCEEDED, NULL, NULL), BO_ERR_CONFLICT);

    submit(a, 50, k);
    claim(a, got);
    CHECK_STR_EQ(got, k);
    job_state now;
    CHECK_OK(job_store_cancel(b, k, &now, &err), &err);
    CHECK_EQ(now, JOB_STATE_CANCEL_REQUESTED);
    wait_past_lease();
    CHECK_OK(job_store_requeue_expired(b, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 0);
    CHECK_EQ(n_fail, 0);
    CHECK_EQ(n_canc, 1);
    CHECK_EQ(state_of(a, k), JOB_STATE_CANCELED);
    job_store_close(b);
    job_store_close(a);
}

/* renew_leases keeps every job of its owner from running out (and only its owner's): a
 * job of node b, which does not renew, is requeued meanwhile. */
static void test_lease_renew(void) {
    const char *loc = fresh_db();
    job_store *a = open_node(loc, "a", LEASE_MS, 3);
    job_store *b = open_node(loc, "b", LEASE_MS, 3);
    char j1[JOB_ID_SIZE], j2[JOB_ID_SIZE], j3[JOB_ID_SIZE], got[JOB_ID_SIZE];
    submit(a, 90, j1);
    submit(a, 80, j2);
    submit(a, 10, j3);
    claim(a, got);
    claim(a, got);
    claim(b, got);
    CHECK_STR_EQ(got, j3);
    bo_error err;
    bo_error_clear(&err);
    size_t requeued = 0;
    for (int i = 0; i < 3 * LEASE_MS / 100; ++i) { /* three leases long */
        sleep_ms(100);
        size_t n = 9, n_req = 9, n_fail = 9, n_canc = 9;
        CHECK_OK(job_store_renew_leases(a, &n, &err), &err);
        CHECK_EQ(n, 2);
        CHECK_OK(job_store_requeue_expired(b, &n_req, &n_fail, &n_canc, &err), &err);
        CHECK_EQ(n_fail + n_canc, 0);
        requeued += n_req;
    }
    CHECK_EQ(requeued, 1); /* j3 */
    CHECK_EQ(state_of(a, j1), JOB_STATE_RUNNING);
    CHECK_EQ(state_of(a, j2), JOB_STATE_RUNNING);
    CHECK_EQ(state_of(a, j3), JOB_STATE_QUEUED);
    wait_past_lease();
    size_t n_req = 9, n_fail = 9, n_canc = 9;
    CHECK_OK(job_store_requeue_expired(b, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 2);
    job_store_close(b);
    job_store_close(a);
}

/* Several daemons opening a new database at once: each open succeeds and the schema is
 * created once (PostgreSQL: under the schema lock; SQLite: BEGIN IMMEDIATE). */
#define N_OPENERS 6

typedef struct opener {
    const char *loc;
    bo_status st;
    char message[BO_ERROR_MESSAGE_MAX];
} opener;

static void *open_and_submit(void *arg) {
    opener *o = arg;
    (void)pthread_barrier_wait(&start_line);
    job_store *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    o->st = job_store_open(o->loc, NULL, &s, &err);
    if (o->st == BO_OK) {
        char id[JOB_ID_SIZE];
        o->st = job_store_submit(s, SPEC, 50, NULL, NULL, 0, id, NULL, &err);
    }
    (void)snprintf(o->message, sizeof o->message, "%s", err.message);
    job_store_close(s);
    return NULL;
}

static void test_concurrent_open(void) {
    const char *loc = fresh_db();
    static opener o[N_OPENERS];
    pthread_t th[N_OPENERS];
    CHECK_EQ(pthread_barrier_init(&start_line, NULL, N_OPENERS), 0);
    for (int t = 0; t < N_OPENERS; ++t) {
        o[t] = (opener){.loc = loc};
        CHECK_EQ(pthread_create(&th[t], NULL, open_and_submit, &o[t]), 0);
    }
    for (int t = 0; t < N_OPENERS; ++t) {
        CHECK_EQ(pthread_join(th[t], NULL), 0);
        if (o[t].st != BO_OK) {
            fprintf(stderr, "opener %d: %s\n", t, o[t].message);
        }
        CHECK_EQ(o[t].st, BO_OK);
    }
    CHECK_EQ(pthread_barrier_destroy(&start_line), 0);
    job_store *s = open_store(loc);
    CHECK_EQ(count_jobs(s, NULL), N_OPENERS);
    job_store_close(s);
    if (store_on_pg()) {
        CHECK_EQ(db_count("SELECT count(*) FROM bvhopt_schema"), 1);
    }
}

/* A failed open never shows the URI's password, however it was given (user info, a
 * parameter, or a malformed URI that libpq quotes back). Needs no server: the socket
 * folder does not exist. */
static void test_password_hidden(void) {
    const char *locs[] = {
        "postgresql://alice:s3cr3tpw@/bvhopt?host=/nonexistent-bo-test&port=1",
        "postgresql:///bvhopt?host=/nonexistent-bo-test&port=1&password=s3cr3tpw",
        "postgres://alice:s3cr3tpw%zz@/bvhopt?host=/nonexistent-bo-test",
        "postgresql://alice:s3cr3tpw@/bvhopt?host=/nonexistent-bo-test&bogus_option=1",
    };
    for (size_t i = 0; i < sizeof locs / sizeof locs[0]; ++i) {
        job_store *s = NULL;
        bo_error err;
        bo_error_clear(&err);
        CHECK(job_store_open(locs[i], NULL, &s, &err) != BO_OK);
        CHECK(s == NULL);
        CHECK(err.message[0] != '\0');
        if (strstr(err.message, "s3cr3tpw") != NULL) {
            fprintf(stderr, "password shown: %s\n", err.message);
            CHECK(false);
        }
#ifdef BO_TEST_HAVE_LIBPQ
        CHECK_CONTAINS(err.message, "***"); /* the location, masked */
#endif
    }
}

/* PostgreSQL: the version table, a newer schema refused, and a foreign jobs table. */
static void test_pg_schema(void) {
    const char *loc = fresh_db();
    job_store *s = open_store(loc);
    char id[JOB_ID_SIZE];
    submit(s, 50, id);
    CHECK_STR_EQ(job_store_backend_name(s), "postgresql");
    job_store_close(s);
    CHECK_EQ(db_count("SELECT count(*) FROM bvhopt_schema"), 1);
    CHECK_EQ(db_count("SELECT version FROM bvhopt_schema"), JOB_STORE_SCHEMA_VERSION);
    s = open_store(loc); /* an existing schema keeps its jobs */
    CHECK_EQ(state_of(s, id), JOB_STATE_QUEUED);
    job_store_close(s);

    CHECK(db_run("UPDATE bvhopt_schema SET version = 99", NULL));
    bo_error err;
    bo_error_clear(&err);
    s = NULL;
    CHECK_EQ(job_store_open(loc, NULL, &s, &err), BO_ERR_CONFLICT);
    CHECK(s == NULL);
    CHECK_CONTAINS(err.message, "99");

    CHECK(db_run("DROP TABLE bvhopt_schema", NULL));
    bo_error_clear(&err);
    CHECK_EQ(job_store_open(loc, NULL, &s, &err), BO_ERR_CONFLICT);
    CHECK(s == NULL);
    CHECK_CONTAINS(err.message, "not a bvhopt job store");
}

/* PostgreSQL: a connection the server dropped fails the statement in flight with the
 * server's message (BO_ERR_IO), and the next one runs on a new connection. */
static void test_pg_reconnect(void) {
    const char *loc = fresh_db();
    job_store *s = open_store(loc);
    char id[JOB_ID_SIZE];
    submit(s, 50, id);
    CHECK_EQ(db_count("SELECT count(pg_terminate_backend(pid)) FROM pg_stat_activity"
                      " WHERE datname = current_database() AND pid <> pg_backend_pid()"),
             1);
    sleep_ms(100); /* the server closes the session */
    job_record *r = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(job_store_get(s, id, &r, &err), BO_ERR_IO);
    CHECK(r == NULL);
    /* The server's own message when libpq read it before the socket closed. */
    CHECK(strstr(err.message, "terminating connection") != NULL ||
          strstr(err.message, "closed the connection") != NULL);
    bo_error_clear(&err);
    CHECK_EQ(state_of(s, id), JOB_STATE_QUEUED); /* reset, then read */
    char got[JOB_ID_SIZE];
    claim(s, got);
    CHECK_STR_EQ(got, id);
    job_store_close(s);
}

int main(int argc, char **argv) {
    int code = store_db_setup(&argc, argv);
    if (code >= 0) {
        return code;
    }
    /* The back-end-neutral cases, then each back end's own. */
    const bo_test_case neutral[] = {
        BO_TEST(test_submit_get),
        BO_TEST(test_state_machine),
        BO_TEST(test_claim_order),
        BO_TEST(test_concurrent_claim),
        BO_TEST(test_idempotency),
        BO_TEST(test_queue_depth),
        BO_TEST(test_bad_ids),
        BO_TEST(test_artifacts),
        BO_TEST(test_count_by_state),
        BO_TEST(test_list_pagination),
        BO_TEST(test_list_while_submitting),
        BO_TEST(test_recover_attempts),
        BO_TEST(test_finish_with_artifacts),
        BO_TEST(test_get_version),
        BO_TEST(test_batch),
        BO_TEST(test_lease_conflicts),
        BO_TEST(test_lease_recover_restarted_node),
        BO_TEST(test_lease_requeue_running_own),
        BO_TEST(test_lease_attempts_exhausted),
        BO_TEST(test_lease_renew),
        BO_TEST(test_concurrent_open),
        BO_TEST(test_password_hidden),
    };
    const bo_test_case sqlite_only[] = {
        BO_TEST(test_wal_and_schema),
        BO_TEST(test_migrate_v1),
    };
    const bo_test_case pg_only[] = {
        BO_TEST(test_pg_schema),
        BO_TEST(test_pg_reconnect),
    };
    enum { N_NEUTRAL = sizeof neutral / sizeof neutral[0] };
    bo_test_case cases[N_NEUTRAL + 4];
    size_t n = 0;
    for (size_t i = 0; i < N_NEUTRAL; ++i) {
        cases[n++] = neutral[i];
    }
    const bo_test_case *own = store_on_pg() ? pg_only : sqlite_only;
    size_t n_own = store_on_pg() ? sizeof pg_only / sizeof pg_only[0]
                                 : sizeof sqlite_only / sizeof sqlite_only[0];
    for (size_t i = 0; i < n_own && n < sizeof cases / sizeof cases[0]; ++i) {
        cases[n++] = own[i];
    }
    int rc = bo_test_run(argc, argv, cases, n);
    store_db_teardown();
    return rc != 0 || bo_test_failures != 0 ? 1 : 0;
}
