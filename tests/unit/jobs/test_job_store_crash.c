/* Job store recovery after a crash: a child process opens the store, claims jobs and is
 * killed with SIGKILL while holding claims, while inside a write transaction, or at an
 * arbitrary point of a submit/claim loop. The parent reopens, recovers, and checks that
 * every accepted job is present, none is lost, and running ones are requeued with the
 * attempt counted. */
#include "check.h"
#include "jobs/job_store.h"
#include "store_test_db.h" /* fresh_db, store_db_teardown: a temp SQLite file per case */
#include "store_test_util.h"

#include <errno.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

/* Submits n jobs into a fresh database and closes it (no connection crosses fork). */
static void seed(const char *path, int n) {
    job_store *s = open_store(path);
    for (int i = 0; i < n; ++i) {
        char id[JOB_ID_SIZE];
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(job_store_submit(s, SPEC, i % 5 * 20, NULL, NULL, 0, id, NULL, &err), &err);
    }
    job_store_close(s);
}

/* Counts of jobs per state and per attempt (attempt 1, 2, other), over a full listing. */
typedef struct census {
    size_t by_state[JOB_STATE_COUNT];
    size_t attempt1, attempt2, total;
} census;

static census take_census(job_store *s) {
    census c;
    memset(&c, 0, sizeof c);
    char cursor[JOB_CURSOR_SIZE] = "";
    do {
        job_record *recs = NULL;
        size_t n = 0;
        char next[JOB_CURSOR_SIZE];
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(job_store_list(s, NULL, 50, cursor, &recs, &n, next, &err), &err);
        for (size_t i = 0; i < n; ++i) {
            c.by_state[recs[i].state]++;
            c.attempt1 += recs[i].attempt == 1;
            c.attempt2 += recs[i].attempt == 2;
            c.total++;
        }
        job_record_array_free(recs, n);
        memcpy(cursor, next, sizeof cursor);
    } while (cursor[0]);
    return c;
}

/* Child side: claims n jobs through the API and reports progress on each; 0 on success. */
static int child_claim(job_store *s, int n) {
    for (int i = 0; i < n; ++i) {
        job_record *r = NULL;
        if (job_store_claim(s, &r, NULL) != BO_OK ||
            job_store_set_progress(s, r->id, "rendering", 0.5, NULL) != BO_OK) {
            job_record_free(r);
            return 1;
        }
        job_record_free(r);
    }
    return 0;
}

/* Child side: opens a second, raw connection and leaves a large write transaction open
 * (spilled to the WAL by a tiny cache) that changes and deletes every job. 0 on success. */
static int child_open_write_txn(const char *path) {
    sqlite3 *db = NULL;
    if (sqlite3_open(path, &db) != SQLITE_OK) {
        return 1;
    }
    const char *sql = "PRAGMA cache_size = 8; BEGIN IMMEDIATE;"
                      "UPDATE jobs SET state = 'succeeded', version = version + 100;"
                      "INSERT INTO jobs (id, created_at, updated_at, spec_json)"
                      " SELECT printf('%016x', value), 1, 1, hex(randomblob(2000))"
                      " FROM generate_series(1, 2000);"
                      "DELETE FROM jobs WHERE rowid % 2 = 0;";
    /* generate_series is not always compiled in; fall back to a recursive CTE. */
    if (sqlite3_exec(db, sql, NULL, NULL, NULL) != SQLITE_OK) {
        (void)sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
        sql = "PRAGMA cache_size = 8; BEGIN IMMEDIATE;"
              "UPDATE jobs SET state = 'succeeded', version = version + 100;"
              "WITH RECURSIVE n(v) AS (SELECT 1 UNION ALL SELECT v + 1 FROM n WHERE v < 2000)"
              " INSERT INTO jobs (id, created_at, updated_at, spec_json)"
              " SELECT printf('%016x', v), 1, 1, hex(randomblob(2000)) FROM n;"
              "DELETE FROM jobs WHERE rowid % 2 = 0;";
        if (sqlite3_exec(db, sql, NULL, NULL, NULL) != SQLITE_OK) {
            return 1;
        }
    }
    return 0; /* db deliberately left open, inside its transaction */
}

enum { MODE_HOLD_CLAIMS, MODE_WRITE_TXN };

/* Forks a child that opens the store, claims n_claim jobs, optionally opens a write
 * transaction, writes 'R' to the pipe and waits to be killed. The parent kills it with
 * SIGKILL once it is ready. Returns true when the child got there and died by SIGKILL. */
static bool run_and_kill(const char *path, int n_claim, int mode) {
    int fds[2];
    if (pipe(fds) != 0) {
        return false;
    }
    pid_t pid = fork();
    if (pid == 0) {
        close(fds[0]);
        job_store *s = NULL;
        int bad = job_store_open(path, NULL, &s, NULL) != BO_OK || child_claim(s, n_claim);
        if (!bad && mode == MODE_WRITE_TXN) {
            bad = child_open_write_txn(path);
        }
        char c = bad ? 'E' : 'R';
        (void)!write(fds[1], &c, 1);
        for (;;) {
            pause();
        }
    }
    close(fds[1]);
    if (pid < 0) {
        close(fds[0]);
        return false;
    }
    char c = 0;
    ssize_t n = read(fds[0], &c, 1);
    close(fds[0]);
    CHECK(kill(pid, SIGKILL) == 0);
    int status = 0;
    CHECK_EQ(waitpid(pid, &status, 0), pid);
    CHECK(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
    CHECK_EQ(n, 1);
    CHECK_EQ(c, 'R');
    return n == 1 && c == 'R' && WIFSIGNALED(status);
}

static void check_integrity(const char *path) {
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    CHECK_EQ(sqlite3_open(path, &db), SQLITE_OK);
    CHECK_EQ(sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, NULL), SQLITE_OK);
    CHECK_EQ(sqlite3_step(st), SQLITE_ROW);
    CHECK_STR_EQ((const char *)sqlite3_column_text(st, 0), "ok");
    CHECK_EQ(sqlite3_finalize(st), SQLITE_OK);
    CHECK_EQ(sqlite3_close(db), SQLITE_OK);
}

/* Shared after-crash checks: n jobs present, n_claimed running; recovery requeues exactly
 * those with attempt 2, and everything is queued afterwards. */
static void check_recovered(const char *path, size_t n, size_t n_claimed) {
    check_integrity(path);
    job_store *s = open_store(path);
    census before = take_census(s);
    CHECK_EQ(before.total, n);
    CHECK_EQ(before.by_state[JOB_STATE_RUNNING], n_claimed);
    CHECK_EQ(before.by_state[JOB_STATE_QUEUED], n - n_claimed);
    size_t n_req = 0, n_fail = 9, n_canc = 9;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_recover(s, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, n_claimed);
    CHECK_EQ(n_fail + n_canc, 0);
    census after = take_census(s);
    CHECK_EQ(after.total, n);
    CHECK_EQ(after.by_state[JOB_STATE_QUEUED], n);
    CHECK_EQ(after.attempt2, n_claimed);
    CHECK_EQ(after.attempt1, n - n_claimed);
    /* The recovered jobs can be claimed again, each once. */
    size_t n_claims = 0;
    job_record *r = NULL;
    while (job_store_claim(s, &r, NULL) == BO_OK && n_claims <= n) {
        ++n_claims;
        job_record_free(r);
        r = NULL;
    }
    CHECK_EQ(n_claims, n);
    job_store_close(s);
}

static void test_kill_holding_claims(void) {
    const char *path = fresh_db();
    seed(path, 20);
    CHECK(run_and_kill(path, 5, MODE_HOLD_CLAIMS));
    check_recovered(path, 20, 5);
}

static void test_kill_inside_write_txn(void) {
    const char *path = fresh_db();
    seed(path, 20);
    CHECK(run_and_kill(path, 3, MODE_WRITE_TXN));
    check_recovered(path, 20, 3);
}

/* The child submits and claims in a loop, writing each accepted id to the pipe; the
 * parent kills it after reading `after` ids, wherever it is (often mid-transaction). */
static void kill_during_loop(int after) {
    const char *path = fresh_db();
    seed(path, 1); /* create the schema before the race */
    int fds[2];
    CHECK_EQ(pipe(fds), 0);
    pid_t pid = fork();
    if (pid == 0) {
        close(fds[0]);
        job_store *s = NULL;
        if (job_store_open(path, NULL, &s, NULL) != BO_OK) {
            _exit(1);
        }
        for (int i = 0; i < 100000; ++i) {
            char line[JOB_ID_SIZE + 1];
            if (job_store_submit(s, SPEC, i % 101, NULL, NULL, 0, line, NULL, NULL) != BO_OK) {
                _exit(1);
            }
            line[JOB_ID_LEN] = '\n';
            if (write(fds[1], line, sizeof line) != (ssize_t)sizeof line) {
                _exit(1);
            }
            job_record *r = NULL;
            if (i % 3 == 0 && job_store_claim(s, &r, NULL) != BO_OK) {
                _exit(1);
            }
            job_record_free(r);
        }
        _exit(0);
    }
    close(fds[1]);
    static char ids[4096][JOB_ID_SIZE];
    int n_ids = 0;
    char line[JOB_ID_SIZE + 1];
    while (n_ids < 4096 && read(fds[0], line, sizeof line) == (ssize_t)sizeof line) {
        memcpy(ids[n_ids], line, JOB_ID_LEN);
        ids[n_ids++][JOB_ID_LEN] = '\0';
        if (n_ids == after) {
            CHECK(kill(pid, SIGKILL) == 0);
        }
    }
    close(fds[0]);
    int status = 0;
    CHECK_EQ(waitpid(pid, &status, 0), pid);
    CHECK(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
    CHECK_GE(n_ids, after);

    check_integrity(path);
    job_store *s = open_store(path);
    size_t n_req = 0;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_recover(s, &n_req, NULL, NULL, &err), &err);
    for (int i = 0; i < n_ids; ++i) {
        job_record *r = NULL;
        CHECK_EQ(job_store_get(s, ids[i], &r, NULL), BO_OK); /* every accepted job kept */
        job_record_free(r);
    }
    census c = take_census(s);
    CHECK_GE(c.total, (size_t)n_ids + 1);
    CHECK_LE(c.total, (size_t)n_ids + 2); /* at most the one being submitted at the kill */
    CHECK_EQ(c.by_state[JOB_STATE_RUNNING], 0);
    CHECK_EQ(c.by_state[JOB_STATE_CANCEL_REQUESTED], 0);
    CHECK_EQ(c.attempt2, n_req);
    CHECK_GE(n_req, (size_t)after / 3);
    job_store_close(s);
}

static void test_kill_during_loop(void) {
    const int afters[] = {7, 60, 250};
    for (size_t i = 0; i < sizeof afters / sizeof afters[0]; ++i) {
        kill_during_loop(afters[i]);
    }
}

int main(int argc, char **argv) {
    const bo_test_case cases[] = {
        BO_TEST(test_kill_holding_claims),
        BO_TEST(test_kill_inside_write_txn),
        BO_TEST(test_kill_during_loop),
    };
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    store_db_teardown();
    return rc;
}
