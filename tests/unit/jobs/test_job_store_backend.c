/* What each job store back end (jobs/job_store.h) does on its own. SQLite (without
 * options, on a temp file): WAL mode, the schema version in user_version, a newer one
 * refused, and the migration of a version-1 file. PostgreSQL (with --store-url-file FILE,
 * on the database that FILE names, store_test_db.h): the schema table, a newer schema and a
 * foreign jobs table refused, a connection the server dropped, the session's timeouts, and a
 * COMMIT whose reply never came. On both: a failed open never shows the location's password,
 * a misspelt postgresql:// location is refused rather than taken for a file, and libpq's
 * connect timeout (a default, or the URI's) ends a connect to a server that never answers. */
#include "check.h"
#include "jobs/job_store.h"
#include "store_test_db.h"
#include "store_test_util.h"

#ifdef BO_TEST_HAVE_LIBPQ
/* White-box: the PostgreSQL back end's connection (session settings, a lost COMMIT). */
#include "job_store_pg_internal.h"
#endif

#include <sqlite3.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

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
    /* Each location, and how the message names it: from what libpq parsed (host, port,
     * database, user; ":***" for a password), or not at all when it cannot parse it. */
    static const char unparsed[] = "'(unparseable postgresql location)'";
    const char *const cases[][2] = {
        {"postgresql://alice:s3cr3tpw@/bvhopt?host=/nonexistent-bo-test&port=1",
         "'postgresql://alice:***@/bvhopt?host=/nonexistent-bo-test&port=1'"},
        {"postgresql:///bvhopt?host=/nonexistent-bo-test&port=1&password=s3cr3tpw",
         "'postgresql://:***@/bvhopt?host=/nonexistent-bo-test&port=1'"},
        {"postgres://alice:s3cr3tpw%zz@/bvhopt?host=/nonexistent-bo-test", unparsed},
        {"postgresql://alice:s3cr3tpw@/bvhopt?host=/nonexistent-bo-test&bogus_option=1", unparsed},
        /* libpq takes the last of two, and decodes %-escapes in keys as in values. */
        {"postgresql:///bvhopt?host=/nonexistent-bo-test&port=1&password=x&password=s3cr3tpw",
         "'postgresql://:***@/bvhopt?host=/nonexistent-bo-test&port=1'"},
        {"postgresql://bob@/bvhopt?host=/nonexistent-bo-test&port=1&pass%77ord=s3cr3tpw",
         "'postgresql://bob:***@/bvhopt?host=/nonexistent-bo-test&port=1'"},
        {"postgresql:///bvhopt?host=/nonexistent-bo-test&port=1&%70assword=s3cr3tpw&x=%zz",
         unparsed},
        {"postgresql://carol:s3cr3tpw@127.0.0.1:1/bvhopt?connect_timeout=2",
         "'postgresql://carol:***@127.0.0.1:1/bvhopt'"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        const char *loc = cases[i][0];
        job_store *s = NULL;
        bo_error err;
        bo_error_clear(&err);
        CHECK(job_store_open(loc, NULL, &s, &err) != BO_OK);
        CHECK(s == NULL);
        CHECK(err.message[0] != '\0');
        if (strstr(err.message, "s3cr3tpw") != NULL) {
            fprintf(stderr, "password shown: %s\n", err.message);
            CHECK(false);
        }
#ifdef BO_TEST_HAVE_LIBPQ
        bool named = strncmp(err.message, cases[i][1], strlen(cases[i][1])) == 0;
        if (!named) {
            fprintf(stderr, "case %zu: want the message to start %s: %s\n", i, cases[i][1],
                    err.message);
        }
        CHECK(named);
#endif
    }
    /* Nor does a refusal of the open's other arguments. */
    job_store_options opts;
    job_store_options_defaults(&opts);
    opts.max_attempts = 0;
    job_store *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(job_store_open(cases[0][0], &opts, &s, &err), BO_ERR_INVALID_ARG);
    CHECK(s == NULL);
    CHECK_CONTAINS(err.message, "max_attempts 0");
    CHECK(strstr(err.message, "s3cr3tpw") == NULL);
}

/* A location that names PostgreSQL's scheme in any other way than postgresql:// or
 * postgres:// is refused naming both, not opened as an SQLite file of that name; a file
 * whose name merely starts with "postgres" is still one. */
static void test_location_scheme(void) {
    char dir[] = "/tmp/bo_store_scheme_XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    char here[1024];
    CHECK(getcwd(here, sizeof here) != NULL);
    CHECK_EQ(chdir(dir), 0); /* a wrongly made file would land here */
    const char *bad[] = {"postgresql:/db", "postgres:db",  "postgresql:db?host=/tmp",
                         "POSTGRESQL://x", "Postgres://x", "postgresql+psycopg://x"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        job_store *s = NULL;
        bo_error err;
        bo_error_clear(&err);
        CHECK_EQ(job_store_open(bad[i], NULL, &s, &err), BO_ERR_INVALID_ARG);
        CHECK(s == NULL);
        CHECK_CONTAINS(err.message, "postgresql://");
        CHECK_CONTAINS(err.message, "postgres://");
        job_store_close(s);
    }
    CHECK(access("postgres:db", F_OK) != 0);
    CHECK(access("postgresql:db?host=", F_OK) != 0);
    job_store *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_open("postgres.db", NULL, &s, &err), &err);
    CHECK_STR_EQ(s ? job_store_backend_name(s) : "", "sqlite");
    job_store_close(s);
    drop_db_files("postgres.db");
    (void)rmdir("postgres:db"); /* whatever a failure left */
    (void)unlink("postgres:db");
    CHECK_EQ(chdir(here), 0);
    CHECK_EQ(rmdir(dir), 0);
}

static int64_t mono_ms(void) {
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

/* Opens loc with default options in a child process, which is killed after limit_s (a
 * hang must not stop the test), and returns the status it got (-1: killed); *ms is how
 * long it took. */
static int open_in_child(const char *loc, unsigned limit_s, int64_t *ms) {
    int64_t t0 = mono_ms();
    pid_t pid = fork();
    CHECK(pid >= 0);
    if (pid == 0) {
        alarm(limit_s);
        job_store *s = NULL;
        bo_status st = job_store_open(loc, NULL, &s, NULL);
        job_store_close(s);
        _exit((int)st);
    }
    int status = 0;
    CHECK_EQ(waitpid(pid, &status, 0), pid);
    *ms = mono_ms() - t0;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/* libpq's connect timeout: a server that accepts the connection but never answers (a
 * socket nobody accepts on: the kernel completes the connect, nothing replies) ends the
 * open after the default 10 s, and a URI's own connect_timeout wins over that default.
 * Needs no server. */
static void test_pg_connect_timeout(void) {
#ifdef BO_TEST_HAVE_LIBPQ
    char dir[] = "/tmp/bo_pg_mute_XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    struct sockaddr_un addr;
    memset(&addr, 0, sizeof addr);
    addr.sun_family = AF_UNIX;
    (void)snprintf(addr.sun_path, sizeof addr.sun_path, "%s/.s.PGSQL.5432", dir);
    int fd = socket(AF_UNIX, SOCK_STREAM, 0);
    CHECK(fd >= 0);
    CHECK_EQ(bind(fd, (const struct sockaddr *)&addr, sizeof addr), 0);
    CHECK_EQ(listen(fd, 8), 0);
    char loc[256];
    int64_t ms = 0;
    /* libpq waits at least 2 s whatever the URI says. */
    (void)snprintf(loc, sizeof loc, "postgresql:///bvhopt?host=%s&connect_timeout=1", dir);
    CHECK_EQ(open_in_child(loc, 40, &ms), (int)BO_ERR_IO);
    CHECK_GE(ms, 1500);
    CHECK_LT(ms, 6000);
    (void)snprintf(loc, sizeof loc, "postgresql:///bvhopt?host=%s", dir);
    CHECK_EQ(open_in_child(loc, 40, &ms), (int)BO_ERR_IO);
    CHECK_GE(ms, 9000);
    CHECK_LT(ms, 20000);
    CHECK_EQ(close(fd), 0);
    CHECK_EQ(unlink(addr.sun_path), 0);
    CHECK_EQ(rmdir(dir), 0);
#else
    fprintf(stderr, "(no libpq in this build: nothing to time)\n");
#endif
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

#ifdef BO_TEST_HAVE_LIBPQ
/* The value of a connection option libpq uses for the store's connection ("" if unset). */
static void conn_option(job_store *s, const char *key, char *out, size_t size) {
    out[0] = '\0';
    PQconninfoOption *opts = PQconninfo(JOB__PG(s)->conn);
    for (PQconninfoOption *o = opts; o && o->keyword; ++o) {
        if (strcmp(o->keyword, key) == 0 && o->val) {
            (void)snprintf(out, size, "%s", o->val);
        }
    }
    PQconninfoFree(opts);
}

/* One value a query on the store's own session gives ("" on failure, printed). */
static void session_value(job_store *s, const char *sql, char *out, size_t size) {
    out[0] = '\0';
    PGresult *r = PQexec(JOB__PG(s)->conn, sql);
    if (PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) == 1) {
        (void)snprintf(out, size, "%s", PQgetvalue(r, 0, 0));
    } else {
        fprintf(stderr, "%s: %s", sql, PQresultErrorMessage(r));
    }
    PQclear(r);
}
#endif

/* PostgreSQL: a store's connection has libpq's timeouts and keepalives (defaults that the
 * URI may override), and its session a statement_timeout and the server's keepalives, unless
 * the URI (or the server, the role, the database) set them. */
static void test_pg_session_settings(void) {
#ifdef BO_TEST_HAVE_LIBPQ
    const char *loc = fresh_db();
    job_store *s = open_store(loc);
    char v[64];
    const char *const want[][2] = {
        {"connect_timeout", "10"},    {"keepalives", "1"},       {"keepalives_idle", "10"},
        {"keepalives_interval", "5"}, {"keepalives_count", "3"}, {"tcp_user_timeout", "30000"},
    };
    for (size_t i = 0; i < sizeof want / sizeof want[0]; ++i) {
        conn_option(s, want[i][0], v, sizeof v);
        CHECK_STR_EQ(v, want[i][1]);
    }
    session_value(s, "SHOW statement_timeout", v, sizeof v);
    CHECK_STR_EQ(v, "1min");
    session_value(s, "SELECT source FROM pg_settings WHERE name = 'tcp_keepalives_idle'", v,
                  sizeof v);
    CHECK_STR_EQ(v, "session"); /* reads 0 on a Unix socket, but it was set */
    job_store_close(s);

    char url[1400];
    (void)snprintf(url, sizeof url,
                   "%s&connect_timeout=3&keepalives_idle=42&options=-c%%20statement_timeout%%3D5s",
                   loc);
    s = open_store(url);
    conn_option(s, "connect_timeout", v, sizeof v);
    CHECK_STR_EQ(v, "3");
    conn_option(s, "keepalives_idle", v, sizeof v);
    CHECK_STR_EQ(v, "42");
    conn_option(s, "keepalives_count", v, sizeof v);
    CHECK_STR_EQ(v, "3"); /* the defaults the URI did not name stay */
    session_value(s, "SHOW statement_timeout", v, sizeof v);
    CHECK_STR_EQ(v, "5s");
    job_store_close(s);
#endif
}

/* PostgreSQL: a COMMIT whose reply never came (here: libpq refused to send it, as it does
 * in pipeline mode) leaves the transaction open on the server; the rollback every caller
 * runs on a failed commit must then end it, or the session's next statements would run
 * inside it, holding its locks. */
static void test_pg_commit_reply_lost(void) {
#if defined(BO_TEST_HAVE_LIBPQ) && defined(LIBPQ_HAS_PIPELINING)
    const char *loc = fresh_db();
    job_store *s = open_store(loc);
    PGconn *conn = JOB__PG(s)->conn;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job__pg_begin(s, false, &err), &err);
    CHECK_OK(job__pg_run(s, "SELECT pg_advisory_xact_lock(4242)", NULL, NULL, "lock", &err), &err);
    CHECK_EQ(PQenterPipelineMode(conn), 1);
    CHECK_EQ(job__pg_commit(s, &err), BO_ERR_IO);
    CHECK_EQ(PQexitPipelineMode(conn), 1);
    CHECK_EQ(PQtransactionStatus(conn), PQTRANS_INTRANS);
    job__pg_rollback(s);
    CHECK_EQ(PQtransactionStatus(conn), PQTRANS_IDLE);
    CHECK_EQ(db_count("SELECT pg_try_advisory_lock(4242)::int"), 1); /* its lock is gone */
    char id[JOB_ID_SIZE];
    submit(s, 50, id);
    CHECK_EQ(db_count("SELECT count(*) FROM jobs"), 1);
    job_store_close(s);
#endif
}

int main(int argc, char **argv) {
    static const bo_test_case neutral[] = {
        BO_TEST(test_password_hidden),
        BO_TEST(test_location_scheme),
        BO_TEST(test_pg_connect_timeout),
    };
    static const bo_test_case sqlite_only[] = {
        BO_TEST(test_wal_and_schema),
        BO_TEST(test_migrate_v1),
    };
    static const bo_test_case pg_only[] = {
        BO_TEST(test_pg_schema),
        BO_TEST(test_pg_reconnect),
        BO_TEST(test_pg_session_settings),
        BO_TEST(test_pg_commit_reply_lost),
    };
    return store_test_main(argc, argv, neutral, sizeof neutral / sizeof neutral[0], sqlite_only,
                           sizeof sqlite_only / sizeof sqlite_only[0], pg_only,
                           sizeof pg_only / sizeof pg_only[0]);
}
