/* Batches in the job store: a batch and all its jobs are written in one transaction, so
 * a crash or a refusal leaves either the whole batch or nothing. The record (names,
 * thresholds, baseline: whatever the caller keeps as JSON) is stored as given; the jobs
 * are ordinary jobs that also carry the batch id and their position in it. */
#ifndef JOBS_JOB_STORE_BATCH_H
#define JOBS_JOB_STORE_BATCH_H

#include "jobs/job_store.h"

/* One job of a new batch: what job_store_submit takes, and the id it was given. */
typedef struct job_store_batch_job {
    const char *spec_json;
    int priority;
    char id[JOB_ID_SIZE]; /* out */
} job_store_batch_job;

/* Queues jobs[0..n) (n >= 1, positions 0..n-1) and the batch row holding record_json
 * (non-empty), in one transaction; the new batch's id goes to batch_id. An
 * idempotency_key (may be NULL; then body_hash is required) works as for job_store_submit,
 * in its own name space: a stored key with the same hash answers that batch (batch_id,
 * every jobs[i].id, *replayed true, nothing added), with another hash BO_ERR_CONFLICT.
 * max_queue_depth > 0: BO_ERR_LIMIT when the n jobs would not all fit; then nothing is
 * queued. */
bo_status job_store_submit_batch(job_store *store, const char *record_json,
                                 job_store_batch_job *jobs, size_t n, const char *idempotency_key,
                                 const char *body_hash, size_t max_queue_depth,
                                 char batch_id[JOB_ID_SIZE] /* out */, bool *replayed /* out */,
                                 bo_error *err);

/* A stored batch. */
typedef struct job_batch_record {
    char id[JOB_ID_SIZE];
    int64_t seq;        /* batches are numbered in the order they were accepted */
    int64_t created_at; /* ms since the Unix epoch */
    char *record_json;
    size_t n_jobs;
    char (*job_ids)[JOB_ID_SIZE]; /* in batch order */
} job_batch_record;

/* Reads batch id into *out (release with job_batch_record_clear). BO_ERR_NOT_FOUND when
 * no batch has that id, BO_ERR_INVALID_ARG for a malformed id. */
bo_status job_store_get_batch(job_store *store, const char *id, job_batch_record *out,
                              bo_error *err);

/* Frees what job_store_get_batch filled and zeroes it. NULL-safe. */
void job_batch_record_clear(job_batch_record *rec);

#endif
