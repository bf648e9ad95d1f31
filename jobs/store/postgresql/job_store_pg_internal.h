/* Private to the PostgreSQL back end of the job store (the files of jobs/store/postgresql/).
 * Every statement goes through job__pg_run with text parameters (PQexecParams), so no user
 * value is ever part of the SQL text. Times are BIGINT milliseconds, as in SQLite. */
#ifndef JOBS_JOB_STORE_PG_INTERNAL_H
#define JOBS_JOB_STORE_PG_INTERNAL_H

#include "store_backend.h"

#include <libpq-fe.h>

/* The first schema version this back end has known: PostgreSQL support came with leases
 * (version 3), so there is no older PostgreSQL schema to move forward. */
#define JOB__PG_FIRST_VERSION 3

/* Advisory lock keys (pg_advisory_xact_lock, one 64-bit name space per database that other
 * applications share): "bvho" in the high half makes a clash with theirs unlikely. */
#define JOB__PG_LOCK_SCHEMA "7094973088919453697" /* 0x6276686f00000001 */
#define JOB__PG_LOCK_SUBMIT "7094973088919453698" /* 0x6276686f00000002 */

/* The most parameters any statement of the back end takes. */
#define JOB__PG_MAX_PARAMS 12

/* The back end's state behind job_store.impl. */
typedef struct job__pg {
    PGconn *conn;
    /* Inside BEGIN ... COMMIT: a connection lost now lost the transaction too, so it is
     * not reset under the caller's feet (the next statement outside one may reset). */
    bool in_txn;
    /* SQLSTATE of the last failed statement ("" when it succeeded or never reached the
     * server): callers tell a unique violation (an id collision) from other errors. */
    char sqlstate[6];
    /* The location for messages (job__pg_describe_location: never a password). */
    char where[256];
    /* The node whose lock this session holds (job_store_lock_node), or "". */
    char node[JOB_OWNER_SIZE];
} job__pg;

#define JOB__PG(store) ((job__pg *)(store)->impl)

/* Text parameters for one statement: strings are borrowed, numbers are formatted into the
 * struct's own buffers. NULL is SQL NULL. */
typedef struct job__pg_params {
    const char *v[JOB__PG_MAX_PARAMS];
    char buf[JOB__PG_MAX_PARAMS][32];
    int n;
} job__pg_params;

/* The location as messages may show it: postgresql://USER[:***]@HOST:PORT/DBNAME (a socket
 * folder in ?host=), from what libpq parsed, so never a password however the URI spelt it;
 * "(unparseable postgresql location)" when libpq cannot parse it. */
void job__pg_describe_location(const char *location, char *out, size_t size);

/* Copies a libpq message into dst (size bytes) with every occurrence of a password (as
 * location writes them, every one of them; and as libpq decoded it: pass, may be NULL)
 * replaced by "***", and the trailing newline dropped. libpq does not print passwords,
 * but it does quote the part of a URI it cannot parse, which may be one. */
void job__pg_scrub(char *dst, size_t size, const char *src, const char *location, const char *pass);

void job__pg_param_text(job__pg_params *p, const char *s);
void job__pg_param_i64(job__pg_params *p, int64_t v);
void job__pg_param_f64(job__pg_params *p, double v);

/* Runs sql with the parameters (p may be NULL for none). On success *out (when out is not
 * NULL) holds the result, which the caller PQclear()s; without out the result is cleared
 * here. Before a statement outside a transaction, a connection found broken is reset once.
 * A failure is BO_ERR_IO "job store: <op>: <server message>" (BO_ERR_NOMEM when libpq ran
 * out of memory), and store's sqlstate says which error it was. */
bo_status job__pg_run(job_store *store, const char *sql, const job__pg_params *p,
                      PGresult **out /* out */, const char *op, bo_error *err);

/* Like job__pg_run for a statement without rows; *n_changed (may be NULL) gets the number of
 * rows it changed. */
bo_status job__pg_exec_count(job_store *store, const char *sql, const job__pg_params *p,
                             size_t *n_changed /* out */, const char *op, bo_error *err);

/* BEGIN (snapshot: REPEATABLE READ, READ ONLY, for reads that must see one state of
 * several tables), COMMIT, ROLLBACK. Rollback is best effort, for error paths, and safe to
 * call when no transaction is open. */
bo_status job__pg_begin(job_store *store, bool snapshot, bo_error *err);
bo_status job__pg_commit(job_store *store, bo_error *err);
void job__pg_rollback(job_store *store);

/* True when the last failure was one a retry of the whole transaction can cure (deadlock,
 * serialization failure). */
bool job__pg_retryable(const job_store *store);

/* Column helpers: text (NULL for SQL NULL; *ok false when out of memory), integers and
 * doubles (0 for NULL), booleans ("t"). */
char *job__pg_dup(const PGresult *res, int row, int col, bool *ok);
int64_t job__pg_i64(const PGresult *res, int row, int col);
double job__pg_f64(const PGresult *res, int row, int col);
bool job__pg_bool(const PGresult *res, int row, int col);

/* Fills rec (zeroed first) from row of a result of JOB__RECORD_COLS. On failure rec holds
 * nothing to free. */
bo_status job__pg_read_record(const PGresult *res, int row, job_record *rec, bo_error *err);

/* The records of every row of res, in a new array (*out, *n_out; job_record_array_free). */
bo_status job__pg_read_records(const PGresult *res, job_record **out, size_t *n_out, bo_error *err);

/* Reads the state of job id into *out: BO_ERR_NOT_FOUND when it is not stored. With lock,
 * the row is locked (FOR UPDATE) until the caller's transaction ends. */
bo_status job__pg_state_of(job_store *store, const char *id, bool lock, job_state *out,
                           bo_error *err);

/* Inside a submit transaction: whether key is stored, by sql ($1 = key; one row of id and
 * body hash). *found: out_id is that row's id, and BO_ERR_CONFLICT (naming what and the
 * id) when its hash is not hash. */
bo_status job__pg_key_lookup(job_store *store, const char *sql, const char *what, const char *key,
                             const char *hash, bool *found, char out_id[JOB_ID_SIZE],
                             bo_error *err);

/* The first statement of a submit transaction: waits for the submits of every other
 * connection to commit. With it, max(seq) + 1 is drawn in commit order, so a listing by seq
 * never passes a number that a transaction still open would fill in later. */
bo_status job__pg_lock_submit(job_store *store, bo_error *err);

/* BO_ERR_LIMIT when max_depth > 0 and n_new more queued jobs would exceed it. */
bo_status job__pg_check_depth(job_store *store, size_t max_depth, size_t n_new, bo_error *err);

/* Inside a submit transaction holding the submit lock (job__pg_lock_submit): inserts a
 * queued job with a fresh id (out_id) and the next sequence number; draws another id on a
 * collision (ON CONFLICT DO NOTHING, so that the transaction survives it). key, hash and
 * batch_id may be NULL; batch_pos is stored only with a batch_id. */
bo_status job__pg_insert_job(job_store *store, const char *spec_json, int priority, const char *key,
                             const char *hash, const char *batch_id, int64_t batch_pos,
                             char out_id[JOB_ID_SIZE], bo_error *err);

/* Creates the schema when the database has none; BO_ERR_CONFLICT for a version this build
 * does not read (job_store_pg_schema.c). */
bo_status job__pg_schema_ensure(job_store *store, bo_error *err);

/* The back end's operations (store_backend.h has their contracts). */
extern const job_store_backend job__pg_backend;
void job__pg_close(job_store *store);
bo_status job__pg_submit(job_store *store, const char *spec_json, int priority, const char *key,
                         const char *hash, size_t max_depth, char out_id[JOB_ID_SIZE],
                         bool *replayed, bo_error *err);
bo_status job__pg_get(job_store *store, const char *id, job_record **out, bo_error *err);
bo_status job__pg_claim(job_store *store, job_record **out, bo_error *err);
bo_status job__pg_set_progress(job_store *store, const char *id, const char *phase, double progress,
                               bo_error *err);
bo_status job__pg_heartbeat(job_store *store, const char *id, job_state *state, bo_error *err);
bo_status job__pg_renew_leases(job_store *store, size_t *n_renewed, bo_error *err);
bo_status job__pg_finish_with_artifacts(job_store *store, const char *id, job_state final,
                                        const char *reason, const job_artifact_record *arts,
                                        size_t n_arts, bo_error *err);
bo_status job__pg_cancel(job_store *store, const char *id, job_state *out_state, bo_error *err);
bo_status job__pg_recover(job_store *store, bool expired_only, size_t *n_requeued, size_t *n_failed,
                          size_t *n_canceled, bo_error *err);
bo_status job__pg_requeue_running(job_store *store, size_t *n_requeued, bo_error *err);
bo_status job__pg_list(job_store *store, const job_state *state, size_t limit, int64_t after_seq,
                       job_record **out, size_t *n_out, char next_cursor[JOB_CURSOR_SIZE],
                       bo_error *err);
bo_status job__pg_add_artifact(job_store *store, const char *id, const char *name, const char *path,
                               int64_t bytes, const char *sha256, bo_error *err);
bo_status job__pg_list_artifacts(job_store *store, const char *id, job_artifact **out,
                                 size_t *n_out, bo_error *err);
bo_status job__pg_count_by_state(job_store *store, uint64_t counts[JOB_STATE_COUNT], bo_error *err);
bo_status job__pg_get_version(job_store *store, const char *id, int64_t *version, job_state *state,
                              bo_error *err);
bo_status job__pg_get_artifact(job_store *store, const char *id, const char *name,
                               job_artifact *out, bo_error *err);
bo_status job__pg_submit_batch(job_store *store, const char *record_json, job_store_batch_job *jobs,
                               size_t n, const char *key, const char *hash, size_t max_depth,
                               char batch_id[JOB_ID_SIZE], bool *replayed, bo_error *err);
bo_status job__pg_get_batch(job_store *store, const char *id, job_batch_record *out, bo_error *err);
bo_status job__pg_list_expirable(job_store *store, int64_t ended_before, size_t limit,
                                 job_record **out, size_t *n_out, bo_error *err);
bo_status job__pg_expire_artifacts(job_store *store, const char *id, job_state *state,
                                   bo_error *err);
bo_status job__pg_is_expired(job_store *store, const char *id, bool *expired, bo_error *err);
bo_status job__pg_scene_in_use(job_store *store, const char *scene, bool *in_use, bo_error *err);
bo_status job__pg_lock_node(job_store *store, const char *node, bo_error *err);

#endif
