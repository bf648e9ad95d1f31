/* svc_lease_keeper: one thread per daemon that keeps this daemon's claims alive and
 * returns other daemons' dead claims to the queue. Every lease/3 it renews the lease of
 * every job this daemon runs (one statement), so a phase that checks no hook for a while
 * (a long POV-Ray render) does not lose its job; every lease/2 it requeues the jobs whose
 * lease ran out (a daemon that was killed or cut off), and wakes the workers. */
#ifndef SERVICE_SVC_LEASE_KEEPER_H
#define SERVICE_SVC_LEASE_KEEPER_H

#include "jobs/job_store.h"
#include "svc_workers.h"

typedef struct svc_lease_keeper svc_lease_keeper;

/* Opens its own store connection at location and starts the thread. workers may be NULL
 * (nothing to wake). */
bo_status svc_lease_keeper_start(const char *location, const job_store_options *opts,
                                 svc_workers *workers, svc_lease_keeper **out /* out */,
                                 bo_error *err);

/* Stops the thread, closes its connection and frees. NULL-safe. */
void svc_lease_keeper_stop(svc_lease_keeper *k);

#endif
