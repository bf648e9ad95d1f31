/* The worker structs, shared by svc_workers.c (threads) and svc_worker_run.c (one job). */
#ifndef SERVICE_SVC_WORKERS_INTERNAL_H
#define SERVICE_SVC_WORKERS_INTERNAL_H

#include "svc_workers.h"

#include <pthread.h>
#include <stdatomic.h>

typedef struct svc_worker {
    struct svc_workers *pool;
    unsigned idx;
    pthread_t thread;
    bool started, exited; /* exited: under pool->mu */
    job_store *store;
    char job_id[JOB_ID_SIZE]; /* the job running, "" when idle; under pool->mu */
    atomic_bool cancel;       /* set by svc_workers_cancel (DELETE) */
    bool lease_lost;          /* the store gave the running job to another daemon */
    /* Hook state of the running job (worker thread only). */
    char phase[24];
    long long last_progress_ms, last_notify_ms, last_store_check_ms;
    long long last_lease_ok_ms; /* the last heartbeat the store accepted */
    double best_cost; /* lowest sample cost of the running job */
} svc_worker;

struct svc_workers {
    svc_worker_env env;
    pthread_mutex_t mu;
    pthread_cond_t cv;      /* wakes idle workers */
    pthread_cond_t exit_cv; /* a worker thread ended */
    unsigned wake_seq;
    bool abandoned; /* a thread outlived svc_workers_stop */
    atomic_bool stopping;
    atomic_uint busy;
    svc_worker *w;
    unsigned n;
};

/* Runs one claimed job to its end (or to a drain interruption). */
void svc_worker__run(svc_worker *wk, const job_record *rec);

#endif
