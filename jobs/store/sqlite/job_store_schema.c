/* The job store's schema and its migrations. A new database gets version 1 and then
 * every migration, in one transaction, so the path an old database takes forward is the
 * path every test database takes. */
#include "job_store_internal.h"

#include <stdio.h>
#include <stdlib.h>

/* Version 1: jobs and their artifacts. States are stored by name, checked by the table. */
static const char schema_v1[] =
    "CREATE TABLE jobs ("
    " id TEXT NOT NULL UNIQUE CHECK (length(id) = 16),"
    " created_at INTEGER NOT NULL,"
    " updated_at INTEGER NOT NULL,"
    " priority INTEGER NOT NULL DEFAULT 50 CHECK (priority BETWEEN 0 AND 100),"
    " spec_json TEXT NOT NULL,"
    " state TEXT NOT NULL DEFAULT 'queued' CHECK (state IN ('queued', 'running',"
    "   'cancel_requested', 'succeeded', 'failed', 'canceled')),"
    " reason TEXT,"
    " attempt INTEGER NOT NULL DEFAULT 1,"
    " max_attempts INTEGER NOT NULL DEFAULT 3,"
    " version INTEGER NOT NULL DEFAULT 1,"
    " phase TEXT,"
    " progress REAL NOT NULL DEFAULT 0,"
    " idempotency_key TEXT UNIQUE,"
    " body_hash TEXT"
    ");"
    "CREATE INDEX jobs_claim ON jobs (priority DESC, created_at) WHERE state = 'queued';"
    "CREATE INDEX jobs_list ON jobs (created_at, id);"
    "CREATE INDEX jobs_state_list ON jobs (state, created_at, id);"
    "CREATE TABLE artifacts ("
    " job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,"
    " name TEXT NOT NULL,"
    " path TEXT NOT NULL,"
    " bytes INTEGER NOT NULL CHECK (bytes >= 0),"
    " sha256 TEXT NOT NULL CHECK (length(sha256) = 64),"
    " created_at INTEGER NOT NULL,"
    " PRIMARY KEY (job_id, name)"
    ");"
    "PRAGMA user_version = 1;";

/* Version 2:
 * - jobs.seq, the submission sequence: listing, cursors and the claim order follow it,
 *   not (created_at, random id), so jobs accepted in the same millisecond keep their
 *   order and a clock stepped back cannot reorder them. Existing jobs are numbered in
 *   insertion (rowid) order, the order they were accepted in.
 * - jobs.artifacts_expired: retention removed the job's files; the row stays.
 * - batches, and jobs.batch_id / batch_pos: a batch and its jobs are one transaction. */
static const char migrate_v2[] =
    "ALTER TABLE jobs ADD COLUMN seq INTEGER;"
    "ALTER TABLE jobs ADD COLUMN artifacts_expired INTEGER NOT NULL DEFAULT 0;"
    "ALTER TABLE jobs ADD COLUMN batch_id TEXT;"
    "ALTER TABLE jobs ADD COLUMN batch_pos INTEGER;"
    "UPDATE jobs SET seq = m.n FROM"
    " (SELECT rowid AS r, row_number() OVER (ORDER BY rowid) AS n FROM jobs) AS m"
    " WHERE jobs.rowid = m.r;"
    "CREATE UNIQUE INDEX jobs_seq ON jobs (seq);"
    "DROP INDEX jobs_claim;"
    "CREATE INDEX jobs_claim ON jobs (priority DESC, seq) WHERE state = 'queued';"
    "DROP INDEX jobs_list;"
    "DROP INDEX jobs_state_list;"
    "CREATE INDEX jobs_state_seq ON jobs (state, seq);"
    "CREATE INDEX jobs_batch ON jobs (batch_id, batch_pos) WHERE batch_id IS NOT NULL;"
    "CREATE INDEX jobs_ended ON jobs (updated_at)"
    " WHERE state IN ('succeeded', 'failed', 'canceled') AND artifacts_expired = 0;"
    "CREATE TABLE batches ("
    " id TEXT NOT NULL UNIQUE CHECK (length(id) = 16),"
    " seq INTEGER NOT NULL UNIQUE,"
    " created_at INTEGER NOT NULL,"
    " record_json TEXT NOT NULL,"
    " idempotency_key TEXT UNIQUE,"
    " body_hash TEXT"
    ");"
    "PRAGMA user_version = 2;";

/* Version 3: leases. A claim writes its owner ("NODE/INSTANCE") and when its lease runs
 * out; a job whose lease ran out is requeued by any daemon of the queue. The owner stays
 * on an ended job: it says who ran it. */
static const char migrate_v3[] =
    "ALTER TABLE jobs ADD COLUMN owner TEXT;"
    "ALTER TABLE jobs ADD COLUMN lease_until INTEGER NOT NULL DEFAULT 0;"
    "CREATE INDEX jobs_lease ON jobs (lease_until)"
    " WHERE state IN ('running', 'cancel_requested');"
    "PRAGMA user_version = 3;";

/* migrations[v - 1] takes a database from version v to v + 1. */
static const char *const migrations[] = {migrate_v2, migrate_v3};
_Static_assert(sizeof migrations / sizeof migrations[0] == JOB_STORE_SCHEMA_VERSION - 1,
               "one migration per schema version after the first");

bo_status job__store_schema_ensure(job_store *store, bo_error *err) {
    char buf[32];
    bo_status st = job__store_begin(store, err);
    if (st == BO_OK) {
        st = job__store_pragma_text(JOB__SQ(store)->db, "PRAGMA user_version", buf, sizeof buf, err);
    }
    long version = st == BO_OK ? strtol(buf, NULL, 10) : 0;
    if (st == BO_OK && version == 0) {
        st = job__store_exec(JOB__SQ(store)->db, schema_v1, "create schema", err);
        version = 1;
    }
    if (st == BO_OK && (version < 1 || version > JOB_STORE_SCHEMA_VERSION)) {
        st = bo_error_set(err, BO_ERR_CONFLICT,
                          "job store: database schema version %ld, this build reads 1-%d", version,
                          JOB_STORE_SCHEMA_VERSION);
    }
    for (; st == BO_OK && version < JOB_STORE_SCHEMA_VERSION; ++version) {
        char op[48];
        (void)snprintf(op, sizeof op, "migrate schema to version %ld", version + 1);
        st = job__store_exec(JOB__SQ(store)->db, migrations[version - 1], op, err);
    }
    if (st == BO_OK) {
        st = job__store_commit(store, err);
    }
    if (st != BO_OK) {
        job__store_rollback(store);
    }
    return st;
}

bo_status job__store_pragma_text(sqlite3 *db, const char *sql, char *buf, size_t size,
                                 bo_error *err) {
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(db, sql, -1, &st, NULL);
    if (rc == SQLITE_OK) {
        rc = sqlite3_step(st);
    }
    bo_status status = BO_OK;
    if (rc == SQLITE_ROW) {
        const unsigned char *t = sqlite3_column_text(st, 0);
        (void)snprintf(buf, size, "%s", t ? (const char *)t : "");
    } else {
        status = job__store_sql_fail(err, db, rc, sql);
    }
    sqlite3_finalize(st);
    return status;
}
