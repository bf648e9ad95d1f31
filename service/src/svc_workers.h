/* svc_workers: the daemon's job runners. Each worker is a thread with its own job_store
 * connection: it claims the next queued job, runs job_pipeline_run with hooks (phase ->
 * job_store_set_progress, throttled; sample -> svc_events; cancel -> the DELETE flag,
 * the drain flag and a periodic store read), records the artifacts and finishes the job.
 * A job interrupted by svc_workers_stop is not finished: the caller requeues it
 * (job_store_requeue_running) once every worker has stopped. */
#ifndef SERVICE_SVC_WORKERS_H
#define SERVICE_SVC_WORKERS_H

#include "jobs/job_pipeline.h"
#include "jobs/job_store.h"
#include "svc_events.h"
#include "svc_metrics.h"
#include "svc_waiters.h"

#include <stdbool.h>

typedef struct svc_workers svc_workers;

/* What the workers borrow from the server; everything must outlive the workers. */
typedef struct svc_worker_env {
    const char *db_path;
    job_store_options store_opts;
    const char *scenes_root; /* DATA/scenes (scene_store) */
    const char *bundled_dir; /* --scenes */
    const char *jobs_root;   /* DATA/jobs: artifacts go to DATA/jobs/<id>/ */
    const char *povray;      /* NULL = "povray" on PATH */
    job_pipeline_limits limits;
    svc_events *events;
    svc_waiters *waiters;
    svc_metrics *metrics;
} svc_worker_env;

/* Opens one store per worker and starts n threads. */
bo_status svc_workers_start(const svc_worker_env *env, unsigned n, svc_workers **out /* out */,
                            bo_error *err);

/* A job was queued: wake an idle worker now instead of at its next poll. */
void svc_workers_wake(svc_workers *w);

/* Asks the worker running job_id (if any) to stop it as canceled. True if one runs it. */
bool svc_workers_cancel(svc_workers *w, const char *job_id);

unsigned svc_workers_count(const svc_workers *w);
unsigned svc_workers_busy(svc_workers *w);

/* Drain: stops taking jobs, interrupts running pipelines, and joins the threads that
 * stop within timeout_ms (a phase that polls no cancel hook, such as rendering, may
 * take longer). Jobs interrupted this way stay running in the store. True when every
 * thread was joined; false leaves the others running (the process should then requeue
 * and exit without freeing what they use). Idempotent. */
bool svc_workers_stop(svc_workers *w, long timeout_ms);

/* Stops (if needed) and frees; when a thread could not be joined, frees nothing (it
 * still uses the structures) and leaves it to process exit. NULL-safe. */
void svc_workers_destroy(svc_workers *w);

#endif
