/* What each job store back end (jobs/job_store.h) does on its own. SQLite (without
 * options, on a temp file): WAL mode, the schema version in user_version, a newer one
 * refused, and the migration of a version-1 file. PostgreSQL (with --store-url-file FILE,
 * on the database that FILE names, store_test_db.h): the schema table, a newer schema and a
 * foreign jobs table refused, and a connection the server dropped. On both: a failed open
 * never shows the location's password. */
#include "check.h"
#include "jobs/job_store.h"
#include "store_test_db.h"
#include "store_test_util.h"

#include <sqlite3.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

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
    CHECK_EQ(sqlite3_exec(db, "UPDATE jobs SET created_at = 1800000000000 - rowid * 1000", NULL,
                          NULL, NULL),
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
    CHECK_EQ(sqlite3_prepare_v2(db, "SELECT body_hash FROM jobs WHERE idempotency_key = 'k1'", -1,
                                &st, NULL),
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
    static const bo_test_case neutral[] = {
        BO_TEST(test_password_hidden),
    };
    static const bo_test_case sqlite_only[] = {
        BO_TEST(test_wal_and_schema),
        BO_TEST(test_migrate_v1),
    };
    static const bo_test_case pg_only[] = {
        BO_TEST(test_pg_schema),
        BO_TEST(test_pg_reconnect),
    };
    return store_test_main(argc, argv, neutral, sizeof neutral / sizeof neutral[0], sqlite_only,
                           sizeof sqlite_only / sizeof sqlite_only[0], pg_only,
                           sizeof pg_only / sizeof pg_only[0]);
}
