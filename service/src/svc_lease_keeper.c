/* The lease keeper thread: renew ours, requeue the expired. */
#include "svc_lease_keeper.h"

#include "svc_log.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

struct svc_lease_keeper {
    job_store *store;
    svc_workers *workers;
    long lease_ms;
    pthread_t thread;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    bool stopping; /* under mu */
};

/* Waits ms or until stopped; true when stopping. */
static bool sleep_or_stop(svc_lease_keeper *k, long ms) {
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    ts.tv_sec += ms / 1000;
    ts.tv_nsec += (ms % 1000) * 1000000L;
    if (ts.tv_nsec >= 1000000000L) {
        ts.tv_sec++;
        ts.tv_nsec -= 1000000000L;
    }
    pthread_mutex_lock(&k->mu);
    if (!k->stopping) {
        (void)pthread_cond_timedwait(&k->cv, &k->mu, &ts);
    }
    bool stop = k->stopping;
    pthread_mutex_unlock(&k->mu);
    return stop;
}

static void requeue_expired(svc_lease_keeper *k) {
    size_t requeued = 0, failed = 0, canceled = 0;
    bo_error err;
    bo_error_clear(&err);
    if (job_store_requeue_expired(k->store, &requeued, &failed, &canceled, &err) != BO_OK) {
        svc_log("warn", "lease_requeue_failed", json_pack("{s:s}", "error", err.message));
        return;
    }
    if (requeued + failed + canceled > 0) {
        svc_log("info", "leases_expired",
                json_pack("{s:I, s:I, s:I}", "requeued", (json_int_t)requeued, "failed",
                          (json_int_t)failed, "canceled", (json_int_t)canceled));
        if (k->workers != NULL && requeued > 0) {
            svc_workers_wake(k->workers);
        }
    }
}

static void *keeper_main(void *arg) {
    svc_lease_keeper *k = arg;
    long renew_every = k->lease_ms / 3 > 50 ? k->lease_ms / 3 : 50;
    long long next_requeue = 0;
    do {
        bo_error err;
        bo_error_clear(&err);
        if (job_store_renew_leases(k->store, NULL, &err) != BO_OK) {
            svc_log("warn", "lease_renew_failed", json_pack("{s:s}", "error", err.message));
        }
        long long now = svc_mono_ms();
        if (now >= next_requeue) {
            requeue_expired(k);
            next_requeue = now + k->lease_ms / 2;
        }
    } while (!sleep_or_stop(k, renew_every));
    return NULL;
}

bo_status svc_lease_keeper_start(const char *location, const job_store_options *opts,
                                 svc_workers *workers, svc_lease_keeper **out, bo_error *err) {
    *out = NULL;
    svc_lease_keeper *k = calloc(1, sizeof *k);
    if (k == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the lease keeper");
    }
    k->workers = workers;
    k->lease_ms = opts->lease_ms;
    bo_status st = job_store_open(location, opts, &k->store, err);
    if (st != BO_OK) {
        free(k);
        return st;
    }
    pthread_mutex_init(&k->mu, NULL);
    pthread_cond_init(&k->cv, NULL);
    int rc = pthread_create(&k->thread, NULL, keeper_main, k);
    if (rc != 0) {
        job_store_close(k->store);
        pthread_cond_destroy(&k->cv);
        pthread_mutex_destroy(&k->mu);
        free(k);
        return bo_error_set(err, BO_ERR_INTERNAL, "cannot start the lease keeper: %s",
                            strerror(rc));
    }
    *out = k;
    return BO_OK;
}

void svc_lease_keeper_stop(svc_lease_keeper *k) {
    if (k == NULL) {
        return;
    }
    pthread_mutex_lock(&k->mu);
    k->stopping = true;
    pthread_cond_broadcast(&k->cv);
    pthread_mutex_unlock(&k->mu);
    pthread_join(k->thread, NULL);
    job_store_close(k->store);
    pthread_cond_destroy(&k->cv);
    pthread_mutex_destroy(&k->mu);
    free(k);
}
