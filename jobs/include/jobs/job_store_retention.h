/* Retention in the job store: which ended jobs still hold files, oldest first, and the
 * mark that their files are gone. The job row itself stays (state, reason, spec, times);
 * only its artifacts go. The files are the caller's: the store names no folder. */
#ifndef JOBS_JOB_STORE_RETENTION_H
#define JOBS_JOB_STORE_RETENTION_H

#include "jobs/job_store.h"

/* Up to limit (1-1000) ended jobs (succeeded, failed, canceled) not yet expired whose
 * last change was before ended_before (ms since the epoch; INT64_MAX: any), the oldest
 * first (by that change, then submission order). *out as for job_store_list. */
bo_status job_store_list_expirable(job_store *store, int64_t ended_before, size_t limit,
                                   job_record **out /* out */, size_t *n_out /* out */,
                                   bo_error *err);

/* Marks ended job id's artifacts as removed (artifacts_expired, version + 1) and forgets
 * their records; its updated_at stays. BO_ERR_CONFLICT (with *state, may be NULL) while
 * the job has not ended; BO_ERR_NOT_FOUND for no such job. Marking an expired job again
 * is BO_OK. Call it before removing the files: a crash in between leaves files of an
 * expired job, which job_store_expired_ids finds, never records of missing files. */
bo_status job_store_expire_artifacts(job_store *store, const char *id, job_state *state /* out */,
                                     bo_error *err);

/* Whether job id's artifacts were expired (false, BO_ERR_NOT_FOUND for no such job). */
bo_status job_store_is_expired(job_store *store, const char *id, bool *expired /* out */,
                               bo_error *err);

/* Whether a job whose files are kept (not expired: queued, running, or ended and
 * retained) names scene (an uploaded scene's id) in its spec. */
bo_status job_store_scene_in_use(job_store *store, const char *scene, bool *in_use /* out */,
                                 bo_error *err);

#endif
