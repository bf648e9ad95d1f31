/* svc_files: the daemon's file chores: path joins that refuse to truncate, folders,
 * atomic writes (temp, fsync, rename, fsync dir), start-up cleanup of *.tmp files. */
#ifndef SERVICE_SVC_FILES_H
#define SERVICE_SVC_FILES_H

#include "core/status.h"

#include <stdbool.h>
#include <stddef.h>

/* buf = a "/" b; BO_ERR_LIMIT when it does not fit. */
bo_status svc_path_join(char *buf, size_t size, const char *a, const char *b, bo_error *err);

/* Creates path (one level) unless it exists as a folder. */
bo_status svc_mkdir(const char *path, bo_error *err);

/* Writes data to path atomically (path.tmp, fsync, rename, fsync of the folder). */
bo_status svc_write_atomic(const char *path, const void *data, size_t n, bo_error *err);

/* The folder of one run of a job: DATA/jobs/ID for its first attempt, DATA/jobs/ID/attempt-N
 * for attempt N >= 2. A run whose lease was lost (a stalled or cut-off daemon) may still
 * be writing when the next attempt runs; in folders of their own, the stale run can never
 * replace a file the live one recorded. Creates DATA/jobs/ID for N >= 2, so that the
 * caller's svc_mkdir of buf succeeds. */
bo_status svc_job_run_dir(char *buf, size_t size, const char *jobs_root, const char *job_id,
                          int attempt, bo_error *err);

/* Whether name is the folder of a later attempt ("attempt-N") inside a job folder. */
bool svc_is_attempt_dir(const char *name);

/* Calls fn on job_dir, then on each of its later attempts' folders (svc_job_run_dir):
 * every folder a run of the job may have written. */
void svc_for_each_run_dir(const char *job_dir, void (*fn)(const char *run_dir, void *ctx),
                          void *ctx);

/* Which job folders another daemon may be writing now (a queue shared by daemons on one
 * data folder): a start-up sweep leaves them alone. */
typedef struct svc_job_filter {
    bool (*in_use)(void *ctx, const char *job_id);
    void *ctx;
    /* Files younger than this many seconds are left alone (an upload in progress
     * elsewhere); 0: any age. */
    long min_age_seconds;
} svc_job_filter;

/* Removes every *.tmp file in each folder directly under root (job folders), and every
 * file in uploads (stale upload bodies), except what filter (may be NULL) keeps.
 * *n_removed may be NULL. */
bo_status svc_remove_stale_tmp(const char *jobs_root, const char *uploads,
                               const svc_job_filter *filter, size_t *n_removed, bo_error *err);

/* Reads a whole small file (at most max bytes) into a NUL-terminated malloc'd buffer. */
bo_status svc_read_file(const char *path, size_t max, char **out /* out */, size_t *n /* out */,
                        bo_error *err);

#endif
