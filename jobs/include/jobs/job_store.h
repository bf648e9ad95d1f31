/* job_store: the durable job queue of bvhoptd, over one of two back ends with the same
 * semantics: SQLite in WAL mode (the embedded default: one daemon per database file) or
 * PostgreSQL (one queue shared by several daemons on several machines).
 *
 * One job_store is one database connection: use it from one thread at a time, and open
 * one store per thread (the daemon's HTTP handlers and each worker) on the same database.
 * Every change runs in a short transaction; two connections never claim the same job.
 *
 * Leases. A claim is a lease held by the claiming process's owner ("NODE/INSTANCE": the
 * node name of the options, and an instance id drawn once per process) until
 * lease_until; heartbeats (job_store_heartbeat, job_store_renew_leases) move it on by
 * lease_ms. Progress and finish are accepted only from the lease's owner: a process
 * whose lease expired and whose job another one claimed gets BO_ERR_CONFLICT and must
 * drop its result, so a job succeeds exactly once. job_store_requeue_expired puts jobs
 * whose lease ran out back in the queue (attempt + 1), as recovery does after a crash.
 *
 * States (the only ones):
 *   queued            waiting for a worker (after submit, recovery or drain)
 *   running           claimed by a worker
 *   cancel_requested  running, and the user asked to cancel; the worker should stop
 *   succeeded         finished with a result                         (terminal)
 *   failed            finished without one; `reason` says why        (terminal)
 *                     (timeout, parse_error, limit, crash, ...)
 *   canceled          canceled by the user                           (terminal)
 *
 * Transitions: submit -> queued; claim: queued -> running; cancel: queued -> canceled,
 * running -> cancel_requested (cancel_requested stays, idempotent), terminal -> CONFLICT;
 * finish: running|cancel_requested -> succeeded|failed|canceled; recover (start-up) and
 * requeue_expired (a lease ran out): running -> queued with attempt + 1, or failed/"crash"
 * when attempts are used up, cancel_requested -> canceled; requeue_running (drain):
 * running|cancel_requested -> queued, attempt unchanged, for this owner's jobs only.
 * Every change increments `version` (ETags, long-poll); heartbeats do not.
 *
 * Job ids are JOB_ID_LEN lowercase hex characters from /dev/urandom. Every function taking
 * an id rejects anything else with BO_ERR_INVALID_ARG before touching the database, and
 * answers BO_ERR_NOT_FOUND for a well-formed id that is not stored. */
#ifndef JOBS_JOB_STORE_H
#define JOBS_JOB_STORE_H

#include "core/status.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define JOB_ID_LEN           16
#define JOB_ID_SIZE          (JOB_ID_LEN + 1)
#define JOB_PRIORITY_MIN     0
#define JOB_PRIORITY_MAX     100
#define JOB_PRIORITY_DEFAULT 50
/* A list cursor is the decimal sequence number of the last job of a page; this buffer
 * holds any of them. */
#define JOB_CURSOR_SIZE 48
/* The schema version this build creates (PRAGMA user_version); older ones are moved
 * forward when opened. */
#define JOB_STORE_SCHEMA_VERSION 3
/* A node name: 1-63 characters of [A-Za-z0-9._-]. */
#define JOB_OWNER_SIZE 64
/* How long a claim holds without a heartbeat (bvhoptd --lease-seconds). */
#define JOB_LEASE_MS_DEFAULT 30000

typedef struct job_store job_store;

typedef enum job_state {
    JOB_STATE_QUEUED,
    JOB_STATE_RUNNING,
    JOB_STATE_CANCEL_REQUESTED,
    JOB_STATE_SUCCEEDED,
    JOB_STATE_FAILED,
    JOB_STATE_CANCELED,
    JOB_STATE_COUNT
} job_state;

/* "queued", "running", ...; "?" for a value out of range. */
const char *job_state_name(job_state state);
/* Parses a state name exactly as job_state_name spells it; BO_ERR_INVALID_ARG otherwise. */
bo_status job_state_parse(const char *name, job_state *out /* out */, bo_error *err);
/* succeeded, failed, canceled. */
bool job_state_is_terminal(job_state state);

/* True when id is exactly JOB_ID_LEN characters of [0-9a-f]. NULL-safe (false). */
bool job_id_is_valid(const char *id);

/* True when node is a node name job_store_options.node takes: 1 to JOB_OWNER_SIZE - 1
 * characters of [A-Za-z0-9._-], not starting with '.'. NULL-safe (false). */
bool job_store_node_is_valid(const char *node);

typedef struct job_store_options {
    /* How long a statement waits for another connection's lock (PostgreSQL: the
     * session's lock_timeout; 0 leaves the server's default). */
    int busy_timeout_ms;
    int max_attempts;    /* attempts per job before a crash fails it, >= 1 */
    /* true: synchronous=FULL, a commit is on disk when it returns (survives power loss);
     * false: NORMAL, survives a crash of the process but may lose the last commits to a
     * power loss (faster: no fsync per commit). PostgreSQL: false turns synchronous_commit
     * off for the connection; true keeps the server's setting. */
    bool sync_full;
    /* The node name written on claimed jobs (with this process's instance id); "" means
     * the host name. Daemons sharing a queue need different names (bvhoptd --node). */
    char node[JOB_OWNER_SIZE];
    int lease_ms; /* a claim's lease, > 0 */
} job_store_options;

/* busy_timeout_ms 5000, max_attempts 3, sync_full true (SQLite), node "", lease_ms
 * JOB_LEASE_MS_DEFAULT. */
void job_store_options_defaults(job_store_options *opts);

/* A job as stored. Strings are owned by the record; NULL where the field is unset. */
typedef struct job_record {
    char id[JOB_ID_SIZE];
    int64_t created_at; /* milliseconds since the Unix epoch */
    int64_t updated_at;
    int priority; /* 0-100, higher first */
    char *spec_json;
    job_state state;
    char *reason; /* why it failed ("timeout", "crash", ...), or NULL */
    int attempt;  /* 1-based; recovery after a crash counts one more */
    int max_attempts;
    int64_t version; /* 1 at submit, +1 on every change */
    char *phase;     /* "parsing", "rendering", ... or NULL */
    double progress; /* 0-1 */
    char *idempotency_key;
    char *body_hash;
    int64_t seq;            /* submission order: 1, 2, 3, ... in the order jobs were accepted */
    bool artifacts_expired; /* retention removed its files (the record stays) */
    char *batch_id;         /* the batch it was submitted in, or NULL */
    char *owner;            /* "NODE/INSTANCE" of the last claim, or NULL: who ran it */
    int64_t lease_until;    /* while running: when the lease runs out (ms), else 0 */
} job_record;

/* Frees one record from job_store_get or job_store_claim. NULL-safe. */
void job_record_free(job_record *rec);
/* Frees an array from job_store_list. NULL-safe. */
void job_record_array_free(job_record *recs, size_t n);

typedef struct job_artifact {
    char name[64];
    char *path;
    int64_t bytes;
    char sha256[65];
    int64_t created_at;
} job_artifact;

/* Frees the strings of an artifact from job_store_get_artifact. NULL-safe. */
void job_artifact_clear(job_artifact *art);

/* Opens the store at location, creating its schema if needed or migrating an older one
 * forward in one transaction (BO_ERR_CONFLICT for a schema newer than
 * JOB_STORE_SCHEMA_VERSION):
 *   PATH or sqlite:PATH          an SQLite file: WAL journal, synchronous=FULL (a commit
 *                                is on disk when it returns; NORMAL when !opts->sync_full),
 *                                busy_timeout, foreign keys on;
 *   postgresql://... postgres://...  a PostgreSQL database (a libpq connection URI; a
 *                                Unix socket folder goes in ?host=/path). libpq's timeouts
 *                                default to connect_timeout=10, keepalives=1,
 *                                keepalives_idle=10, keepalives_interval=5,
 *                                keepalives_count=3, tcp_user_timeout=30000 (ms), so that a
 *                                silent network fails a statement within about 30 s; the
 *                                URI's own values win. The session gets statement_timeout
 *                                60 s (2 x busy_timeout_ms when longer) and the server's
 *                                tcp_keepalives_* 10/5/3, each only where neither the server,
 *                                the role, the database nor the URI (options=-c ...) set it.
 * Any other location whose scheme starts with "postgres" ("postgresql:/db") is
 * BO_ERR_INVALID_ARG, not an SQLite file of that name.
 * opts NULL means defaults; it is copied. On failure *out is NULL and err names the
 * location (a PostgreSQL one by host, port, database and user only: never a password) and
 * the database's error. */
bo_status job_store_open(const char *location, const job_store_options *opts,
                         job_store **out /* out */, bo_error *err);

/* "sqlite" or "postgresql". */
const char *job_store_backend_name(const job_store *store);

/* The owner this connection writes on the jobs it claims ("NODE/INSTANCE"). */
const char *job_store_owner(const job_store *store);

/* Closes the connection. NULL-safe. */
void job_store_close(job_store *store);

/* Queues a job. spec_json is stored as given (non-empty). priority in 0-100.
 * idempotency_key may be NULL; when given, body_hash is required: if the key is stored
 * with the same hash, *out_id is that job, nothing is added and *replayed (may be NULL)
 * is true (false whenever this call inserted the job); with another hash the
 * result is BO_ERR_CONFLICT and *out_id names the job holding the key (on every other
 * failure *out_id is ""). A replay is answered even when the queue is full. max_queue_depth > 0
 * caps the number of queued jobs (BO_ERR_LIMIT when reached); 0 means no cap. */
bo_status job_store_submit(job_store *store, const char *spec_json, int priority,
                           const char *idempotency_key, const char *body_hash,
                           size_t max_queue_depth, char out_id[JOB_ID_SIZE] /* out */,
                           bool *replayed /* out */, bo_error *err);

/* Reads one job into a new record (*out, freed with job_record_free; NULL on failure). */
bo_status job_store_get(job_store *store, const char *id, job_record **out /* out */,
                        bo_error *err);

/* Atomically moves the next queued job (highest priority, then first submitted) to
 * running under a lease of this connection's owner for opts.lease_ms, and returns it in
 * *out (freed with job_record_free). BO_ERR_NOT_FOUND when nothing is queued. */
bo_status job_store_claim(job_store *store, job_record **out /* out */, bo_error *err);

/* Renews the lease on job id for opts.lease_ms and reports its state (running or
 * cancel_requested) in *state (may be NULL). BO_ERR_CONFLICT when the lease is not ours
 * any more (it expired and the job was requeued or claimed elsewhere, or the job ended):
 * the caller stops the job and drops its result. */
bo_status job_store_heartbeat(job_store *store, const char *id, job_state *state /* out */,
                              bo_error *err);

/* Renews, in one statement, the lease of every running or cancel_requested job this
 * owner holds; *n_renewed (may be NULL) counts them. */
bo_status job_store_renew_leases(job_store *store, size_t *n_renewed /* out */, bo_error *err);

/* Requeues every job whose lease ran out (attempt + 1, or failed/"crash" when attempts
 * are used up; cancel_requested -> canceled), in one transaction. Safe to call from any
 * number of daemons at once. Counts as for job_store_recover. */
bo_status job_store_requeue_expired(job_store *store, size_t *n_requeued /* out */,
                                    size_t *n_failed /* out */, size_t *n_canceled /* out */,
                                    bo_error *err);

/* Records the phase (NULL clears it) and progress (0-1) of a running or
 * cancel_requested job this owner holds, and renews its lease; BO_ERR_CONFLICT in any
 * other state or when the lease is another owner's. */
bo_status job_store_set_progress(job_store *store, const char *id, const char *phase,
                                 double progress, bo_error *err);

/* Ends a running or cancel_requested job this owner holds as final (succeeded, failed or
 * canceled; anything else is BO_ERR_INVALID_ARG) with reason (required for failed, else
 * may be NULL). From any other state, or when the lease is another owner's:
 * BO_ERR_CONFLICT naming the current state. */
bo_status job_store_finish(job_store *store, const char *id, job_state final, const char *reason,
                           bo_error *err);

/* An artifact to record: strings borrowed for the call; rules as job_store_add_artifact. */
typedef struct job_artifact_record {
    const char *name;
    const char *path;
    int64_t bytes;
    const char *sha256;
} job_artifact_record;

/* job_store_finish and the records of n_arts artifacts (arts may be NULL when n_arts is 0)
 * in one transaction: all of it is stored, or nothing (a bad record is BO_ERR_INVALID_ARG
 * and a job that cannot finish BO_ERR_CONFLICT, before anything changes). The version
 * goes up by one. Record only files already written whole (temp, fsync, rename). */
bo_status job_store_finish_with_artifacts(job_store *store, const char *id, job_state final,
                                          const char *reason, const job_artifact_record *arts,
                                          size_t n_arts, bo_error *err);

/* Cancels: queued -> canceled, running -> cancel_requested, cancel_requested stays.
 * *out_state (may be NULL) is the state after the call. A terminal job is
 * BO_ERR_CONFLICT, and *out_state is its state. */
bo_status job_store_cancel(job_store *store, const char *id, job_state *out_state /* out */,
                           bo_error *err);

/* Claims this connection's node name (opts.node, or the host name) on the queue while the
 * connection stays open: start-up recovery (job_store_recover) takes every running job of
 * "NODE/...", so a daemon takes the claim on a connection it keeps for its lifetime, before it
 * recovers, and a second daemon started under the same name is refused instead of taking
 * the first one's live jobs. BO_ERR_CONFLICT "another bvhoptd runs as node NAME on this
 * queue (give each daemon its own --node)" while another connection holds it, in this
 * process or another; BO_OK again on the connection that holds it. The claim ends with
 * job_store_close or with the process, however it ends:
 *   SQLite      an exclusive flock on "DBFILE.node-NAME.lock" beside the database file (the
 *               file stays; the lock goes with the descriptor, which children do not
 *               inherit); a temporary or in-memory database has nothing to claim;
 *   PostgreSQL  a session advisory lock on the name in this database. The server frees it
 *               when it ends the session: a moment after the connection closes (poll for
 *               it after a restart), and within about 25 s of losing a daemon's machine
 *               (the session's keepalives, see job_store_open). A session the server ended
 *               is reset by the connection's next statement, which takes the claim again or
 *               fails with BO_ERR_CONFLICT. */
bo_status job_store_lock_node(job_store *store, bo_error *err);

/* Start-up recovery, in one transaction, of the jobs an earlier process of this node left
 * (their owner starts with "NODE/") and of every job whose lease ran out: a running one
 * is requeued with attempt + 1, or failed with reason "crash" when attempt has reached
 * max_attempts; a cancel_requested one becomes canceled. Counts go to the out parameters
 * (each may be NULL). Call it before this process claims anything. */
bo_status job_store_recover(job_store *store, size_t *n_requeued /* out */,
                            size_t *n_failed /* out */, size_t *n_canceled /* out */,
                            bo_error *err);

/* Graceful drain: every running job this owner holds goes back to queued without
 * counting an attempt (a cancel_requested one becomes canceled). *n_requeued may be NULL. */
bo_status job_store_requeue_running(job_store *store, size_t *n_requeued /* out */, bo_error *err);

/* Lists jobs in submission order (seq), optionally only those in *state (NULL: all), at
 * most limit (1-1000) after cursor (NULL or "" for the start; a malformed cursor is
 * BO_ERR_INVALID_ARG). *out is a new array of *n_out records (job_record_array_free);
 * next_cursor is "" when this page reached the end, else the cursor of the next page. */
bo_status job_store_list(job_store *store, const job_state *state, size_t limit, const char *cursor,
                         job_record **out /* out */, size_t *n_out /* out */,
                         char next_cursor[JOB_CURSOR_SIZE] /* out */, bo_error *err);

/* Records an artifact of a job, after its file was written atomically. name is 1-63
 * characters of [A-Za-z0-9._-] not starting with '.'; sha256 is 64 lowercase hex
 * characters; bytes >= 0. Recording a name again replaces it. Bumps the job's version. */
bo_status job_store_add_artifact(job_store *store, const char *id, const char *name,
                                 const char *path, int64_t bytes, const char *sha256,
                                 bo_error *err);

/* Every artifact of a job, oldest first: *out is a new array of *n_out records
 * (job_artifact_array_free). BO_ERR_NOT_FOUND when the job is not stored. */
bo_status job_store_list_artifacts(job_store *store, const char *id, job_artifact **out /* out */,
                                   size_t *n_out /* out */, bo_error *err);

/* Frees an array from job_store_list_artifacts. NULL-safe. */
void job_artifact_array_free(job_artifact *arts, size_t n);

/* The number of jobs in each state, indexed by job_state, in one query. */
bo_status job_store_count_by_state(job_store *store, uint64_t counts[JOB_STATE_COUNT] /* out */,
                                   bo_error *err);

/* The version and state of one job, without reading the rest of the row: a cheap check
 * whether a copy made at some version is still current. */
bo_status job_store_get_version(job_store *store, const char *id, int64_t *version /* out */,
                                job_state *state /* out */, bo_error *err);

/* Reads one artifact record into *out (job_artifact_clear frees its strings).
 * BO_ERR_NOT_FOUND when the job or the artifact is not stored. */
bo_status job_store_get_artifact(job_store *store, const char *id, const char *name,
                                 job_artifact *out /* out */, bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
