/* The job store's back-end interface, private to jobs/store/. job_store.c checks every
 * argument and then calls the back end through this table, so each back end (sqlite/,
 * postgresql/) implements the same semantics on arguments already known to be valid:
 * ids well formed, states in range, names and hashes checked, progress in 0-1. */
#ifndef JOBS_STORE_BACKEND_H
#define JOBS_STORE_BACKEND_H

#include "jobs/job_store.h"
#include "jobs/job_store_batch.h"
#include "jobs/job_store_retention.h"

/* The columns every back end's job table has, in the order the record readers expect. */
#define JOB__RECORD_COLS                                                                           \
    "id, created_at, updated_at, priority, spec_json, state, reason, attempt, max_attempts, "      \
    "version, phase, progress, idempotency_key, body_hash, seq, artifacts_expired, batch_id, "     \
    "owner, lease_until"

typedef struct job_store_backend {
    const char *name; /* "sqlite", "postgresql" */
    void (*close)(job_store *store);
    bo_status (*submit)(job_store *store, const char *spec_json, int priority, const char *key,
                        const char *hash, size_t max_depth, char out_id[JOB_ID_SIZE],
                        bool *replayed, bo_error *err);
    bo_status (*get)(job_store *store, const char *id, job_record **out, bo_error *err);
    bo_status (*claim)(job_store *store, job_record **out, bo_error *err);
    bo_status (*set_progress)(job_store *store, const char *id, const char *phase,
                              double progress, bo_error *err);
    bo_status (*heartbeat)(job_store *store, const char *id, job_state *state, bo_error *err);
    bo_status (*renew_leases)(job_store *store, size_t *n_renewed, bo_error *err);
    bo_status (*finish_with_artifacts)(job_store *store, const char *id, job_state final,
                                       const char *reason, const job_artifact_record *arts,
                                       size_t n_arts, bo_error *err);
    bo_status (*cancel)(job_store *store, const char *id, job_state *out_state, bo_error *err);
    bo_status (*recover)(job_store *store, bool expired_only, size_t *n_requeued,
                         size_t *n_failed, size_t *n_canceled, bo_error *err);
    bo_status (*requeue_running)(job_store *store, size_t *n_requeued, bo_error *err);
    bo_status (*list)(job_store *store, const job_state *state, size_t limit, int64_t after_seq,
                      job_record **out, size_t *n_out, char next_cursor[JOB_CURSOR_SIZE],
                      bo_error *err);
    bo_status (*add_artifact)(job_store *store, const char *id, const char *name,
                              const char *path, int64_t bytes, const char *sha256, bo_error *err);
    bo_status (*list_artifacts)(job_store *store, const char *id, job_artifact **out,
                                size_t *n_out, bo_error *err);
    bo_status (*count_by_state)(job_store *store, uint64_t counts[JOB_STATE_COUNT],
                                bo_error *err);
    bo_status (*get_version)(job_store *store, const char *id, int64_t *version,
                             job_state *state, bo_error *err);
    bo_status (*get_artifact)(job_store *store, const char *id, const char *name,
                              job_artifact *out, bo_error *err);
    bo_status (*submit_batch)(job_store *store, const char *record_json, job_store_batch_job *jobs,
                              size_t n, const char *key, const char *hash, size_t max_depth,
                              char batch_id[JOB_ID_SIZE], bool *replayed, bo_error *err);
    bo_status (*get_batch)(job_store *store, const char *id, job_batch_record *out,
                           bo_error *err);
    bo_status (*list_expirable)(job_store *store, int64_t ended_before, size_t limit,
                                job_record **out, size_t *n_out, bo_error *err);
    bo_status (*expire_artifacts)(job_store *store, const char *id, job_state *state,
                                  bo_error *err);
    bo_status (*is_expired)(job_store *store, const char *id, bool *expired, bo_error *err);
    bo_status (*scene_in_use)(job_store *store, const char *scene, bool *in_use, bo_error *err);
    /* job_store_lock_node for node (the name alone, valid): BO_ERR_CONFLICT (with the
     * message of JOB__NODE_LOCK_HELD) when another connection holds it. */
    bo_status (*lock_node)(job_store *store, const char *node, bo_error *err);
} job_store_backend;

/* A claim this connection made: the job and the attempt it was claimed at. */
typedef struct job__claim {
    char id[JOB_ID_SIZE];
    int attempt;
} job__claim;

/* What every connection holds; impl is the back end's own state. */
struct job_store {
    const job_store_backend *be;
    job_store_options opts;
    /* "NODE/INSTANCE": the owner written on the jobs this process claims. */
    char owner[JOB_OWNER_SIZE + 20];
    /* "NODE/": the prefix of every owner this node ever had (start-up recovery). */
    char owner_prefix[JOB_OWNER_SIZE + 2];
    /* The jobs this connection claimed and has not finished. A lease is one claim, not
     * one owner: a daemon may claim a job again after its own lease on it ran out (a
     * stalled worker, a pause), and the stale run must then be refused, so progress,
     * heartbeats, artifacts and finish from this connection also match the attempt. */
    job__claim *claims;
    size_t n_claims, cap_claims;
    void *impl;
};

/* The attempt this connection claimed job id at, or 0 when it did not claim it (another
 * connection of the same owner may then act for it: tools, tests, the drain). Back ends
 * add "attempt = this" to their ownership checks when it is not 0. */
int job__store_claimed_attempt(const job_store *store, const char *id);

/* Each back end's open: location is what follows "sqlite:" (a path) or the whole
 * "postgresql://" URL. Fills store->impl and store->be on success. */
bo_status job__sqlite_open(job_store *store, const char *location, bo_error *err);
bo_status job__pg_open(job_store *store, const char *location, bo_error *err);

/* The message of a node lock another connection holds (printf format, the node name). */
#define JOB__NODE_LOCK_HELD                                                                        \
    "another bvhoptd runs as node %s on this queue (give each daemon its own --node)"

/* Milliseconds since the Unix epoch. */
int64_t job__store_now_ms(void);

/* JOB_ID_LEN hex characters from /dev/urandom (job and batch ids). */
bo_status job__store_random_id(char out[JOB_ID_SIZE], bo_error *err);

/* Frees the strings of rec and zeroes it. */
void job__record_clear(job_record *rec);

/* BO_ERR_INVALID_ARG unless job_id_is_valid(id); the message shows the id (truncated). */
bo_status job__store_check_id(const char *id, bo_error *err);

/* A byte-wise copy of n bytes of s with a terminator (NULL when out of memory). */
char *job__store_strndup(const char *s, size_t n);

#endif
