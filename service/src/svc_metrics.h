/* svc_metrics: the daemon's counters and the Prometheus text format (0.0.4). The
 * counters are shared by the HTTP threads and the workers (one mutex); rendering is a
 * pure function of a snapshot, so tests can check the text exactly. */
#ifndef SERVICE_SVC_METRICS_H
#define SERVICE_SVC_METRICS_H

#include "jobs/job_store.h"

#include <stddef.h>
#include <stdint.h>

#define SVC_METRICS_BUCKETS 12

typedef struct svc_metrics svc_metrics;

typedef struct svc_metrics_snapshot {
    uint64_t requests_by_code[600];                 /* index = HTTP status */
    uint64_t duration_buckets[SVC_METRICS_BUCKETS]; /* cumulative counts per le bound */
    double duration_sum;
    uint64_t duration_count;
    uint64_t header_timeouts;           /* connections cut by the header deadline */
    uint64_t finished[JOB_STATE_COUNT]; /* jobs this process finished, by final state */
    /* Filled by the caller at scrape time. */
    uint64_t jobs[JOB_STATE_COUNT]; /* jobs in the store by state */
    unsigned workers, workers_busy;
    int draining;
} svc_metrics_snapshot;

/* The upper bounds of the duration histogram, in seconds (the +Inf bucket is the count). */
extern const double svc_metrics_bounds[SVC_METRICS_BUCKETS];

svc_metrics *svc_metrics_create(void);
void svc_metrics_destroy(svc_metrics *m);

/* One finished request: its status and duration. */
void svc_metrics_observe_request(svc_metrics *m, unsigned status, double seconds);
/* One connection closed because its request headers missed the deadline. */
void svc_metrics_observe_header_timeout(svc_metrics *m);
/* One job finished by a worker of this process. */
void svc_metrics_observe_job(svc_metrics *m, job_state final);

/* Copies the counters (the caller fills jobs, workers and draining). */
void svc_metrics_snapshot_take(svc_metrics *m, svc_metrics_snapshot *out /* out */);

/* The exposition text (malloc'd; NULL when out of memory). */
char *svc_metrics_render(const svc_metrics_snapshot *s);

#endif
