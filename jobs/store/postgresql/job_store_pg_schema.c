/* The job store's PostgreSQL schema: the tables and columns of SQLite's version 3 (jobs with
 * their sequence, leases, batches and artifacts), and a one-row table holding the version.
 * Created in one transaction under an advisory lock, so several daemons starting at once
 * against an empty database create it once and all see it whole. */
#include "job_store_pg_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define JOB__PG_STR_(x) #x
#define JOB__PG_STR(x)  JOB__PG_STR_(x)

/* Version 3, as a whole (no PostgreSQL database ever had an older one). Times are BIGINT
 * milliseconds since the epoch; states are stored by name, checked by the table. */
static const char schema_v3[] =
    "CREATE TABLE jobs ("
    " id TEXT PRIMARY KEY CHECK (length(id) = 16),"
    " created_at BIGINT NOT NULL,"
    " updated_at BIGINT NOT NULL,"
    " priority INTEGER NOT NULL DEFAULT 50 CHECK (priority BETWEEN 0 AND 100),"
    " spec_json TEXT NOT NULL,"
    " state TEXT NOT NULL DEFAULT 'queued' CHECK (state IN ('queued', 'running',"
    "   'cancel_requested', 'succeeded', 'failed', 'canceled')),"
    " reason TEXT,"
    " attempt INTEGER NOT NULL DEFAULT 1,"
    " max_attempts INTEGER NOT NULL DEFAULT 3,"
    " version BIGINT NOT NULL DEFAULT 1,"
    " phase TEXT,"
    " progress DOUBLE PRECISION NOT NULL DEFAULT 0,"
    " idempotency_key TEXT UNIQUE,"
    " body_hash TEXT,"
    /* The submission sequence: listing, cursors and the claim order follow it. */
    " seq BIGINT NOT NULL UNIQUE,"
    " artifacts_expired BOOLEAN NOT NULL DEFAULT false,"
    " batch_id TEXT,"
    " batch_pos BIGINT,"
    /* The lease: who claimed it ("NODE/INSTANCE", kept after the end: who ran it) and until
     * when (0 unless running). */
    " owner TEXT,"
    " lease_until BIGINT NOT NULL DEFAULT 0"
    ");"
    "CREATE INDEX jobs_claim ON jobs (priority DESC, seq) WHERE state = 'queued';"
    "CREATE INDEX jobs_state_seq ON jobs (state, seq);"
    "CREATE INDEX jobs_batch ON jobs (batch_id, batch_pos) WHERE batch_id IS NOT NULL;"
    "CREATE INDEX jobs_ended ON jobs (updated_at)"
    " WHERE state IN ('succeeded', 'failed', 'canceled') AND NOT artifacts_expired;"
    "CREATE INDEX jobs_lease ON jobs (lease_until)"
    " WHERE state IN ('running', 'cancel_requested');"
    "CREATE TABLE artifacts ("
    " job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,"
    " name TEXT NOT NULL,"
    " path TEXT NOT NULL,"
    " bytes BIGINT NOT NULL CHECK (bytes >= 0),"
    " sha256 TEXT NOT NULL CHECK (length(sha256) = 64),"
    " created_at BIGINT NOT NULL,"
    " PRIMARY KEY (job_id, name)"
    ");"
    "CREATE TABLE batches ("
    " id TEXT PRIMARY KEY CHECK (length(id) = 16),"
    " seq BIGINT NOT NULL UNIQUE,"
    " created_at BIGINT NOT NULL,"
    " record_json TEXT NOT NULL,"
    " idempotency_key TEXT UNIQUE,"
    " body_hash TEXT"
    ");"
    "CREATE TABLE bvhopt_schema (version INTEGER NOT NULL);"
    "INSERT INTO bvhopt_schema (version) VALUES (" JOB__PG_STR(JOB_STORE_SCHEMA_VERSION) ");";

/* migrations[v - JOB__PG_FIRST_VERSION] would take a database from version v to v + 1:
 * none yet. A future version appends its statements here and updates bvhopt_schema. */
_Static_assert(JOB_STORE_SCHEMA_VERSION == JOB__PG_FIRST_VERSION,
               "a new schema version needs a PostgreSQL migration in job_store_pg_schema.c");

/* One text value of a one-row query without parameters into buf. */
static bo_status query_text(job_store *store, const char *sql, char *buf, size_t size,
                            const char *op, bo_error *err) {
    PGresult *res = NULL;
    bo_status st = job__pg_run(store, sql, &(job__pg_params){0}, &res, op, err);
    buf[0] = '\0';
    if (st == BO_OK && PQntuples(res) > 0 && !PQgetisnull(res, 0, 0)) {
        (void)snprintf(buf, size, "%s", PQgetvalue(res, 0, 0));
    }
    PQclear(res);
    return st;
}

bo_status job__pg_schema_ensure(job_store *store, bo_error *err) {
    char buf[32];
    bo_status st = job__pg_begin(store, false, err);
    if (st == BO_OK) {
        /* Held until commit: a second daemon waits here and then finds the schema made. */
        st = job__pg_run(store, "SELECT pg_advisory_xact_lock(" JOB__PG_LOCK_SCHEMA ")", NULL, NULL,
                         "take the schema lock", err);
    }
    if (st == BO_OK) {
        st = query_text(store, "SELECT to_regclass('bvhopt_schema') IS NOT NULL", buf, sizeof buf,
                        "look for the schema", err);
    }
    bool have = st == BO_OK && buf[0] == 't';
    if (st == BO_OK && !have) {
        st = query_text(store, "SELECT to_regclass('jobs') IS NOT NULL", buf, sizeof buf,
                        "look for a jobs table", err);
        if (st == BO_OK && buf[0] == 't') {
            /* Someone else's table: creating ours around it would mix their rows in. */
            st = bo_error_set(err, BO_ERR_CONFLICT,
                              "job store: the database has a table 'jobs' but no "
                              "'bvhopt_schema': not a bvhopt job store");
        }
        if (st == BO_OK) {
            st = job__pg_run(store, schema_v3, NULL, NULL, "create schema", err);
        }
    } else if (st == BO_OK) {
        st = query_text(store, "SELECT max(version) FROM bvhopt_schema", buf, sizeof buf,
                        "read the schema version", err);
        long version = st == BO_OK ? strtol(buf, NULL, 10) : 0;
        if (st == BO_OK &&
            (version < JOB__PG_FIRST_VERSION || version > JOB_STORE_SCHEMA_VERSION)) {
            st = bo_error_set(err, BO_ERR_CONFLICT,
                              "job store: database schema version %ld, this build reads %d-%d",
                              version, JOB__PG_FIRST_VERSION, JOB_STORE_SCHEMA_VERSION);
        }
    }
    if (st == BO_OK) {
        st = job__pg_commit(store, err);
    }
    if (st != BO_OK) {
        job__pg_rollback(store);
    }
    return st;
}
