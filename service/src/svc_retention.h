/* svc_retention: --retain-days and --max-disk. A sweep removes the files of ended jobs,
 * oldest first (the job row stays, marked artifacts_expired), and uploaded scenes that no
 * kept job names: those older than the retention time, and, while DATA is over the disk
 * cap, as many more as it takes (jobs first, then scenes). A sweep runs at start-up and
 * then every interval on a thread of its own, with its own store connection. */
#ifndef SERVICE_SVC_RETENTION_H
#define SERVICE_SVC_RETENTION_H

#include "core/status.h"
#include "jobs/job_store.h"

#include <pthread.h>
#include <stdint.h>

typedef struct svc_retention_config {
    const char *db_path;
    job_store_options store_opts;
    const char *jobs_root;   /* DATA/jobs: one folder per job id */
    const char *scenes_root; /* DATA/scenes: one folder per uploaded scene id */
    uint32_t retain_days;    /* 0: no age limit */
    uint64_t max_disk;       /* bytes under jobs_root and scenes_root; 0: no cap */
    double interval_seconds; /* between sweeps */
    /* Held for writing while a scene is checked and removed; submissions hold it for
     * reading from the scene's lookup to the job's insert, so that a scene a job was
     * just accepted for is never removed under it. */
    pthread_rwlock_t *scene_lock;
} svc_retention_config;

typedef struct svc_retention_stats {
    uint64_t jobs_expired;
    uint64_t scenes_removed;
    uint64_t bytes_freed;
    uint64_t bytes_used; /* after the sweep (measured only with a disk cap) */
} svc_retention_stats;

typedef struct svc_retention svc_retention;

/* One sweep now, on the caller's store connection. */
bo_status svc_retention_sweep(const svc_retention_config *cfg, job_store *store,
                              svc_retention_stats *out /* out */, bo_error *err);

/* Expires ended job id's artifacts and removes its folder under jobs_root (*bytes, may be
 * NULL: what was freed). BO_ERR_CONFLICT (*state) while the job has not ended. */
bo_status svc_retention_expire_job(job_store *store, const char *jobs_root, const char *id,
                                   job_state *state /* out */, uint64_t *bytes /* out */,
                                   bo_error *err);

/* Starts the sweeper thread (none when neither limit is set: *out NULL, BO_OK). cfg's
 * strings must outlive it. */
bo_status svc_retention_start(const svc_retention_config *cfg, svc_retention **out /* out */,
                              bo_error *err);

/* Stops and joins the thread (a sweep in progress finishes first). NULL-safe. */
void svc_retention_stop(svc_retention *r);

#endif
