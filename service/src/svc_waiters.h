/* svc_waiters: suspended HTTP connections (long-polls, idle SSE streams) waiting for a
 * job to change. MHD never times out a suspended connection, so a timer thread here
 * resumes each one at its deadline; a notify resumes those waiting on that job. */
#ifndef SERVICE_SVC_WAITERS_H
#define SERVICE_SVC_WAITERS_H

#include "core/status.h"

#include <microhttpd.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct svc_waiters svc_waiters;

/* Starts the timer thread. */
bo_status svc_waiters_create(svc_waiters **out /* out */, bo_error *err);
/* Resumes everything still waiting, then stops the timer thread. NULL-safe. */
void svc_waiters_destroy(svc_waiters *w);

/* The notify counter: take it before reading the state a wait depends on. */
uint64_t svc_waiters_seq(svc_waiters *w);

typedef enum svc_wait {
    SVC_WAIT_SUSPENDED, /* conn is suspended */
    SVC_WAIT_RACED,     /* a notify came after seen_seq: not suspended, read again */
    SVC_WAIT_REFUSED    /* closing (or out of memory): not suspended, answer now */
} svc_wait;

/* Suspends conn (call from the access handler or a content reader of conn) until
 * svc_waiters_notify(job_id) or deadline_ms (svc_mono_ms clock). When any notify came
 * after seen_seq was taken, a change between the caller's read and the suspension may
 * have been missed: with retry_on_race the call then suspends nothing and answers
 * SVC_WAIT_RACED (the caller reads again at once); without it the wait ends at the next
 * timer tick. */
svc_wait svc_waiters_suspend(svc_waiters *w, struct MHD_Connection *conn, const char *job_id,
                             long long deadline_ms, uint64_t seen_seq, bool retry_on_race);

/* Resumes every connection waiting on job_id. */
void svc_waiters_notify(svc_waiters *w, const char *job_id);

/* Resumes every connection and refuses new suspensions (before MHD_stop_daemon). */
void svc_waiters_close(svc_waiters *w);

/* True once svc_waiters_close ran. */
bool svc_waiters_closing(svc_waiters *w);

/* Connections suspended right now. */
size_t svc_waiters_count(svc_waiters *w);

#endif
