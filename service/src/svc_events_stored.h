/* svc_events_stored: the events of an ended job whose in-memory log is gone (it ran
 * before SVC_EVENTS_MAX_JOBS newer jobs, or before the daemon restarted), rebuilt from
 * what the job stored, so that GET /v1/jobs/{id}/events tells the same story for a job
 * of last week as for the one that just finished. */
#ifndef SERVICE_SVC_EVENTS_STORED_H
#define SERVICE_SVC_EVENTS_STORED_H

#include "jobs/job_store.h"

#include <jansson.h>

/* A new JSON array: a `phase` event for every phase report.json lists as run (t = the
 * seconds of the phases run before it), right after the optimizing one a `sample` event
 * for every point of convergence.json (t = that phase's start + the point's seconds),
 * then the `state` event of the stored record. A job without those artifacts (queued,
 * canceled, failed before its report) gets the state event alone. NULL when out of
 * memory. */
json_t *svc_events_from_store(job_store *store, const job_record *rec);

/* The `state` event made from a stored record (t = 0: its time is not known here). */
json_t *svc_events_state_of(const job_record *rec);

#endif
