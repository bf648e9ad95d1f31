/* Private to the job store files (job_store.c, job_store_queue.c). */
#ifndef JOBS_JOB_STORE_INTERNAL_H
#define JOBS_JOB_STORE_INTERNAL_H

#include "jobs/job_store.h"

#include <sqlite3.h>

/* Prepared statements kept for the life of the connection, keyed by the address of their
 * SQL text (every statement of the store is a string literal or a static array entry, so
 * the address names the statement). Preparing costs more than running most of them. */
#define JOB__STMT_CACHE_SIZE 32

typedef struct job__stmt_slot {
    const char *sql; /* NULL: free slot */
    sqlite3_stmt *st;
    bool busy; /* handed out by job__store_prepare, not yet released */
} job__stmt_slot;

struct job_store {
    sqlite3 *db;
    job_store_options opts;
    job__stmt_slot cache[JOB__STMT_CACHE_SIZE];
};

/* The columns job__store_read_record expects, in order. */
#define JOB__RECORD_COLS                                                                           \
    "id, created_at, updated_at, priority, spec_json, state, reason, attempt, max_attempts, "      \
    "version, phase, progress, idempotency_key, body_hash, seq, artifacts_expired, batch_id"

/* The next submission's sequence number, as an SQL expression (inside the inserting
 * transaction, so two inserts never draw the same one: SQLite has one writer at a time). */
#define JOB__NEXT_SEQ "(SELECT coalesce(max(seq), 0) + 1 FROM jobs)"

/* BO_ERR_IO (BO_ERR_NOMEM for SQLITE_NOMEM) "job store: <op>: <sqlite message>". Returns
 * the status set. */
bo_status job__store_sql_fail(bo_error *err, sqlite3 *db, int rc, const char *op);

/* Runs sql (no rows expected, several statements allowed) with sqlite3_exec. */
bo_status job__store_exec(sqlite3 *db, const char *sql, const char *op, bo_error *err);

/* Runs a one-row, one-column statement (a PRAGMA) and copies its text result into buf. */
bo_status job__store_pragma_text(sqlite3 *db, const char *sql, char *buf, size_t size,
                                 bo_error *err);

/* Creates the schema in an empty database, or moves an older one forward to
 * JOB_STORE_SCHEMA_VERSION (job_store_schema.c); BO_ERR_CONFLICT for a newer one. */
bo_status job__store_schema_ensure(job_store *store, bo_error *err);

/* BEGIN IMMEDIATE / COMMIT / ROLLBACK. Rollback is best effort (used on error paths). */
bo_status job__store_begin(job_store *store, bo_error *err);
bo_status job__store_commit(job_store *store, bo_error *err);
void job__store_rollback(job_store *store);

/* A statement for sql on the store's connection, from the statement cache when it holds
 * one (reset, no bindings), else newly prepared (and kept when there is room). sql must
 * have static storage: its address is the cache key. On failure *out is NULL. Every
 * statement from here goes back through job__store_release, on all paths. */
bo_status job__store_prepare(job_store *store, const char *sql, sqlite3_stmt **out, bo_error *err);

/* Gives back a statement from job__store_prepare (NULL-safe): a cached one is reset and
 * its bindings cleared (so it holds no read transaction open), any other finalized. */
void job__store_release(job_store *store, sqlite3_stmt *st);

/* BO_ERR_INVALID_ARG unless job_id_is_valid(id); the message shows the id (truncated). */
bo_status job__store_check_id(const char *id, bo_error *err);

/* Milliseconds since the Unix epoch. */
int64_t job__store_now_ms(void);

/* Fills rec (zeroed first) from a row of JOB__RECORD_COLS starting at column 0. On
 * failure rec holds nothing to free. */
bo_status job__store_read_record(sqlite3_stmt *st, job_record *rec, bo_error *err);

/* JOB_ID_LEN hex characters from /dev/urandom (job and batch ids). */
bo_status job__store_random_id(char out[JOB_ID_SIZE], bo_error *err);

/* Inside a submit transaction: whether key is stored, by sql (bound ?1 = key, giving
 * one row of id and body hash). *found: out_id is the row's id, and BO_ERR_CONFLICT
 * (naming what and the id) when its hash is not hash. */
bo_status job__store_key_lookup(job_store *store, const char *sql, const char *what,
                                const char *key, const char *hash, bool *found,
                                char out_id[JOB_ID_SIZE], bo_error *err);

/* BO_ERR_LIMIT when max_depth > 0 and n_new more queued jobs would exceed it. */
bo_status job__store_check_depth(job_store *store, size_t max_depth, size_t n_new, bo_error *err);

/* Inserts a queued job with a fresh id (out_id) and the next sequence number, inside the
 * caller's transaction; retries a few times on an id collision. key, hash and batch_id
 * may be NULL; batch_pos is stored only with a batch_id. */
bo_status job__store_insert_job(job_store *store, const char *spec_json, int priority,
                               const char *key, const char *hash, const char *batch_id,
                               int64_t batch_pos, char out_id[JOB_ID_SIZE], bo_error *err);

/* Frees the strings of rec and zeroes it. */
void job__record_clear(job_record *rec);

/* Reads the state of job id into *out: BO_ERR_NOT_FOUND when it is not stored. */
bo_status job__store_state_of(job_store *store, const char *id, job_state *out, bo_error *err);

#endif
