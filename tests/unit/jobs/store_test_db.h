/* The database the job store tests run on. Without options: a temp SQLite file per test
 * case. With --store-url-file FILE (the URI tests/harness/pg_cluster.py wrote): a
 * PostgreSQL database of this process's own in that cluster, created at the start, emptied
 * (every table dropped, so each case also creates the schema) before each case and dropped
 * at the end; a database per process keeps parallel test runs from seeing each other's jobs.
 * Every function is static inline: check.h's failure counter is per translation unit, and
 * each job store test (test_job_store*.c) is one translation unit that uses some of them. */
#ifndef BO_TEST_STORE_TEST_DB_H
#define BO_TEST_STORE_TEST_DB_H

#include "check.h"

#include <errno.h>
#include <sqlite3.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#ifdef BO_TEST_HAVE_LIBPQ
#include <libpq-fe.h>
#endif

static char db_path[256];       /* SQLite: the current case's file */
static char pg_url[1024];       /* PostgreSQL: this process's database; "" on SQLite */
static char pg_admin_url[1024]; /* PostgreSQL: the fixture's database (creates ours) */
#ifdef BO_TEST_HAVE_LIBPQ
static char pg_db_name[64]; /* this process's database in the cluster */
#endif

static inline bool store_on_pg(void) {
    return pg_url[0] != '\0';
}

/* Removes the database, its -wal and -shm files and its temp folder. */
static inline void drop_db_files(const char *path) {
    char buf[300];
    const char *suffix[] = {"", "-wal", "-shm"};
    for (int i = 0; i < 3; ++i) {
        (void)snprintf(buf, sizeof buf, "%s%s", path, suffix[i]);
        (void)unlink(buf);
    }
    (void)snprintf(buf, sizeof buf, "%s", path);
    char *slash = strrchr(buf, '/');
    if (slash) {
        *slash = '\0';
        (void)rmdir(buf);
    }
}

#ifdef BO_TEST_HAVE_LIBPQ
/* Runs sql (several statements allowed) on url; *value (may be NULL) gets the first column
 * of the first row of the last one (-1 without rows). Prints the server's error. */
static inline void pg_quiet(void *arg, const char *message) {
    (void)arg;
    (void)message; /* "table ... does not exist, skipping" from every fresh_db */
}

static inline bool pg_run(const char *url, const char *sql, long long *value) {
    PGconn *c = PQconnectdb(url);
    bool ok = PQstatus(c) == CONNECTION_OK;
    if (!ok) {
        fprintf(stderr, "store_test_db: cannot connect to %s: %s", url, PQerrorMessage(c));
    } else {
        (void)PQsetNoticeProcessor(c, pg_quiet, NULL);
    }
    PGresult *r = ok ? PQexec(c, sql) : NULL;
    if (ok && PQresultStatus(r) != PGRES_COMMAND_OK && PQresultStatus(r) != PGRES_TUPLES_OK) {
        fprintf(stderr, "store_test_db: %s: %s", sql, PQresultErrorMessage(r));
        ok = false;
    }
    if (ok && value) {
        *value = PQntuples(r) > 0 ? strtoll(PQgetvalue(r, 0, 0), NULL, 10) : -1;
    }
    PQclear(r);
    PQfinish(c);
    return ok;
}

/* Appends s to out percent-encoded (everything but [A-Za-z0-9/._-]). */
static inline void url_append_encoded(char *out, size_t size, const char *s) {
    size_t n = strlen(out);
    for (; *s && n + 4 < size; ++s) {
        unsigned char ch = (unsigned char)*s;
        if ((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
            ch == '/' || ch == '.' || ch == '_' || ch == '-') {
            out[n++] = (char)ch;
        } else {
            n += (size_t)snprintf(out + n, size - n, "%%%02X", ch);
        }
    }
    out[n] = '\0';
}

/* The URI of database name on the server of url: the same host, port, user, password. */
static inline bool pg_url_for(const char *url, const char *name, char *out, size_t size) {
    char *errmsg = NULL;
    PQconninfoOption *opts = PQconninfoParse(url, &errmsg);
    if (opts == NULL) {
        fprintf(stderr, "store_test_db: cannot parse %s: %s", url, errmsg ? errmsg : "?");
        PQfreemem(errmsg);
        return false;
    }
    (void)snprintf(out, size, "postgresql:///%s?", name);
    const char *keys[] = {"host", "port", "user", "password"};
    bool first = true;
    for (size_t k = 0; k < sizeof keys / sizeof keys[0]; ++k) {
        for (PQconninfoOption *o = opts; o->keyword; ++o) {
            if (strcmp(o->keyword, keys[k]) == 0 && o->val && *o->val) {
                size_t n = strlen(out);
                (void)snprintf(out + n, size - n, "%s%s=", first ? "" : "&", keys[k]);
                url_append_encoded(out, size, o->val);
                first = false;
            }
        }
    }
    PQconninfoFree(opts);
    return true;
}
#endif

/* Empties the current database (or makes a new SQLite file) and returns its location. */
static inline const char *fresh_db(void) {
#ifdef BO_TEST_HAVE_LIBPQ
    if (store_on_pg()) {
        /* No table at all: the next open creates the schema, as on a new server. */
        CHECK(pg_run(pg_url,
                     "DROP TABLE IF EXISTS artifacts, jobs, batches, bvhopt_schema CASCADE;"
                     "DROP FUNCTION IF EXISTS bo_test_third_fails() CASCADE",
                     NULL));
        return pg_url;
    }
#endif
    if (db_path[0]) {
        drop_db_files(db_path); /* the previous case closed its stores */
    }
    char tmpl[] = "/tmp/bo_job_store_XXXXXX";
    if (!mkdtemp(tmpl)) {
        fprintf(stderr, "mkdtemp: %s\n", strerror(errno));
        abort();
    }
    snprintf(db_path, sizeof db_path, "%s/jobs.db", tmpl);
    return db_path;
}

/* Runs sql on the current database (several statements allowed); *value (may be NULL)
 * gets the first column of the first row (-1 without rows). False (printed) on failure. */
static inline bool db_run(const char *sql, long long *value) {
#ifdef BO_TEST_HAVE_LIBPQ
    if (store_on_pg()) {
        return pg_run(pg_url, sql, value);
    }
#endif
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    const char *tail = sql;
    bool ok = sqlite3_open(db_path, &db) == SQLITE_OK;
    while (ok && tail && *tail) {
        ok = sqlite3_prepare_v2(db, tail, -1, &st, &tail) == SQLITE_OK;
        int rc = ok && st ? sqlite3_step(st) : SQLITE_DONE;
        ok = ok && (rc == SQLITE_ROW || rc == SQLITE_DONE);
        if (ok && value) {
            *value = rc == SQLITE_ROW ? sqlite3_column_int64(st, 0) : -1;
        }
        sqlite3_finalize(st);
        st = NULL;
    }
    if (!ok) {
        fprintf(stderr, "store_test_db: %s: %s\n", sql, sqlite3_errmsg(db));
    }
    sqlite3_close(db);
    return ok;
}

/* The count a one-row query gives on the current database, or -1. */
static inline long long db_count(const char *sql) {
    long long v = -1;
    return db_run(sql, &v) ? v : -1;
}

/* Takes --store-url-file FILE out of argv (*argc shrinks) and, when given, creates this
 * process's database. Returns -1 to go on, else the exit code: 77 (skip: no fixture, or no
 * libpq in this build) unless CI=true (1), 1 on a failure, 2 on a usage error. */
static inline int store_db_setup(int *argc, char **argv) {
    const char *file = NULL;
    for (int i = 1; i < *argc; ++i) {
        if (strcmp(argv[i], "--store-url-file") == 0) {
            if (i + 1 >= *argc) {
                fprintf(stderr, "usage: %s [--store-url-file FILE] [test_case]\n", argv[0]);
                return 2;
            }
            file = argv[i + 1];
            for (int j = i; j + 2 <= *argc; ++j) {
                argv[j] = argv[j + 2];
            }
            *argc -= 2;
            break;
        }
    }
    if (file == NULL) {
        return -1;
    }
    const char *ci = getenv("CI");
    int skip = ci && strcmp(ci, "true") == 0 ? 1 : BO_TEST_SKIP;
    FILE *f = fopen(file, "r");
    if (f == NULL) {
        fprintf(stderr,
                "SKIP: no PostgreSQL cluster: cannot open %s (%s; the pg_cluster_start "
                "fixture writes it)\n",
                file, strerror(errno));
        return skip;
    }
    bool got = fgets(pg_admin_url, sizeof pg_admin_url, f) != NULL;
    (void)fclose(f);
    pg_admin_url[strcspn(pg_admin_url, "\r\n")] = '\0';
    if (!got || !pg_admin_url[0]) {
        fprintf(stderr, "store_test_db: %s is empty\n", file);
        return 1;
    }
#ifdef BO_TEST_HAVE_LIBPQ
    (void)snprintf(pg_db_name, sizeof pg_db_name, "bo_store_test_%ld", (long)getpid());
    char sql[200];
    (void)snprintf(sql, sizeof sql, "DROP DATABASE IF EXISTS %s WITH (FORCE)", pg_db_name);
    bool ok = pg_run(pg_admin_url, sql, NULL);
    (void)snprintf(sql, sizeof sql, "CREATE DATABASE %s", pg_db_name);
    ok = ok && pg_run(pg_admin_url, sql, NULL);
    ok = ok && pg_url_for(pg_admin_url, pg_db_name, pg_url, sizeof pg_url);
    if (!ok) {
        pg_url[0] = '\0';
        return 1;
    }
    fprintf(stderr, "store tests on PostgreSQL: %s\n", pg_url);
    return -1;
#else
    fprintf(stderr, "SKIP: this build has no libpq: cannot test the PostgreSQL job store\n");
    return skip;
#endif
}

/* Removes what store_db_setup and fresh_db made. */
static inline void store_db_teardown(void) {
#ifdef BO_TEST_HAVE_LIBPQ
    if (store_on_pg()) {
        char sql[200];
        (void)snprintf(sql, sizeof sql, "DROP DATABASE IF EXISTS %s WITH (FORCE)", pg_db_name);
        CHECK(pg_run(pg_admin_url, sql, NULL));
        return;
    }
#endif
    if (db_path[0]) {
        drop_db_files(db_path);
    }
}

/* The main() of a job store test: store_db_setup, the back-end-neutral cases and then the
 * current back end's own (sqlite_only or pg_only; NULL with a count of 0 when none), or
 * only the case that argv names, then store_db_teardown. Returns the exit code. */
static inline int store_test_main(int argc, char **argv, const bo_test_case *neutral,
                                  size_t n_neutral, const bo_test_case *sqlite_only,
                                  size_t n_sqlite, const bo_test_case *pg_only, size_t n_pg) {
    int code = store_db_setup(&argc, argv);
    if (code >= 0) {
        return code;
    }
    const bo_test_case *own = store_on_pg() ? pg_only : sqlite_only;
    size_t n_own = store_on_pg() ? n_pg : n_sqlite;
    bo_test_case *cases = malloc((n_neutral + n_own + 1) * sizeof *cases);
    if (cases == NULL) {
        fprintf(stderr, "store_test_db: out of memory\n");
        store_db_teardown();
        return 1;
    }
    size_t n = 0;
    for (size_t i = 0; i < n_neutral; ++i) {
        cases[n++] = neutral[i];
    }
    for (size_t i = 0; i < n_own; ++i) {
        cases[n++] = own[i];
    }
    int rc = bo_test_run(argc, argv, cases, n);
    free(cases);
    store_db_teardown();
    return rc != 0 || bo_test_failures != 0 ? 1 : 0;
}

#endif
