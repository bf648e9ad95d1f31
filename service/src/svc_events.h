/* svc_events: the in-memory event log of recent jobs (phase changes, convergence
 * samples, state changes), shared by workers (writers) and HTTP handlers (readers).
 * Append-only per job, so a reader resumes from an index (SSE). Samples are decimated:
 * the stride doubles every SVC_EVENTS_SAMPLE_STEP kept samples, and at most
 * SVC_EVENTS_MAX_SAMPLES are kept. The oldest ended job is forgotten when the table of
 * SVC_EVENTS_MAX_JOBS is full. */
#ifndef SERVICE_SVC_EVENTS_H
#define SERVICE_SVC_EVENTS_H

#include "jobs/job_store.h"

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define SVC_EVENTS_MAX_JOBS    128
#define SVC_EVENTS_SAMPLE_STEP 2048
#define SVC_EVENTS_MAX_SAMPLES 16384

typedef struct svc_events svc_events;

svc_events *svc_events_create(void);
void svc_events_destroy(svc_events *ev);

/* Starts (or restarts) the log of a job; t is counted from here. */
void svc_events_begin(svc_events *ev, const char *job_id);
void svc_events_phase(svc_events *ev, const char *job_id, const char *phase, double progress);
void svc_events_sample(svc_events *ev, const char *job_id, double seconds, uint32_t batch,
                       double cost, double best_cost);
/* A state change; a terminal state ends the log. reason may be NULL. */
void svc_events_state(svc_events *ev, const char *job_id, job_state state, const char *reason);

/* Drops the log of a job this daemon no longer runs (its lease was lost: another daemon
 * runs it now), so that readers go to the store, which has the job as it is. */
void svc_events_forget(svc_events *ev, const char *job_id);

/* Seconds since svc_events_begin of a job whose log is here and not ended. */
bool svc_events_elapsed(svc_events *ev, const char *job_id, double *seconds /* out */);

/* The events of a job from index `from` as a new JSON array (*out, NULL when the job is
 * not known here or out of memory). *next is the index after the last one returned,
 * *ended whether a terminal state was logged. False when the job is not known. */
bool svc_events_read(svc_events *ev, const char *job_id, size_t from, json_t **out /* out */,
                     size_t *next /* out */, bool *ended /* out */);

#endif
