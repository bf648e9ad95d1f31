/* Private to the SQLite back end of the job store (the files of jobs/store/sqlite/). */
#ifndef JOBS_JOB_STORE_INTERNAL_H
#define JOBS_JOB_STORE_INTERNAL_H

#include "store_backend.h"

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

/* The back end's state behind job_store.impl. */
typedef struct job__sqlite {
    sqlite3 *db;
    job__stmt_slot cache[JOB__STMT_CACHE_SIZE];
    int node_lock_fd; /* the flocked node lock file (job_store_lock_node), or -1 */
} job__sqlite;

#define JOB__SQ(store) ((job__sqlite *)(store)->impl)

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


/* Fills rec (zeroed first) from a row of JOB__RECORD_COLS starting at column 0. On
 * failure rec holds nothing to free. */
bo_status job__store_read_record(sqlite3_stmt *st, job_record *rec, bo_error *err);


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


/* The back end's operations (store_backend.h has their contracts), in the files of this
 * folder; job_store.c holds the table. */
extern const job_store_backend job__sqlite_backend;
void job__sq_close(job_store *store);
bo_status job__sq_submit(job_store *store, const char *spec_json, int priority, const char *key,
                         const char *hash, size_t max_depth, char out_id[JOB_ID_SIZE],
                         bool *replayed, bo_error *err);
bo_status job__sq_get(job_store *store, const char *id, job_record **out, bo_error *err);
bo_status job__sq_claim(job_store *store, job_record **out, bo_error *err);
bo_status job__sq_set_progress(job_store *store, const char *id, const char *phase,
                               double progress, bo_error *err);
bo_status job__sq_heartbeat(job_store *store, const char *id, job_state *state, bo_error *err);
bo_status job__sq_renew_leases(job_store *store, size_t *n_renewed, bo_error *err);
bo_status job__sq_finish_with_artifacts(job_store *store, const char *id, job_state final,
                                        const char *reason, const job_artifact_record *arts,
                                        size_t n_arts, bo_error *err);
bo_status job__sq_cancel(job_store *store, const char *id, job_state *out_state, bo_error *err);
bo_status job__sq_recover(job_store *store, bool expired_only, size_t *n_requeued,
                          size_t *n_failed, size_t *n_canceled, bo_error *err);
bo_status job__sq_requeue_running(job_store *store, size_t *n_requeued, bo_error *err);
bo_status job__sq_list(job_store *store, const job_state *state, size_t limit, int64_t after_seq,
                       job_record **out, size_t *n_out, char next_cursor[JOB_CURSOR_SIZE],
                       bo_error *err);
bo_status job__sq_add_artifact(job_store *store, const char *id, const char *name,
                               const char *path, int64_t bytes, const char *sha256,
                               bo_error *err);
bo_status job__sq_list_artifacts(job_store *store, const char *id, job_artifact **out,
                                 size_t *n_out, bo_error *err);
bo_status job__sq_count_by_state(job_store *store, uint64_t counts[JOB_STATE_COUNT],
                                 bo_error *err);
bo_status job__sq_get_version(job_store *store, const char *id, int64_t *version,
                              job_state *state, bo_error *err);
bo_status job__sq_get_artifact(job_store *store, const char *id, const char *name,
                               job_artifact *out, bo_error *err);
bo_status job__sq_submit_batch(job_store *store, const char *record_json,
                               job_store_batch_job *jobs, size_t n, const char *key,
                               const char *hash, size_t max_depth, char batch_id[JOB_ID_SIZE],
                               bool *replayed, bo_error *err);
bo_status job__sq_get_batch(job_store *store, const char *id, job_batch_record *out,
                            bo_error *err);
bo_status job__sq_list_expirable(job_store *store, int64_t ended_before, size_t limit,
                                 job_record **out, size_t *n_out, bo_error *err);
bo_status job__sq_expire_artifacts(job_store *store, const char *id, job_state *state,
                                   bo_error *err);
bo_status job__sq_is_expired(job_store *store, const char *id, bool *expired, bo_error *err);
bo_status job__sq_scene_in_use(job_store *store, const char *scene, bool *in_use,
                               bo_error *err);
bo_status job__sq_lock_node(job_store *store, const char *node, bo_error *err);

/* Reads the state of job id into *out: BO_ERR_NOT_FOUND when it is not stored. */
bo_status job__store_state_of(job_store *store, const char *id, job_state *out, bo_error *err);

#endif
