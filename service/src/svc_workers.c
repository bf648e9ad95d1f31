/* Worker threads: claim, run, record, finish. The run itself is svc_worker_run.c. */
#include "svc_workers.h"

#include "svc_log.h"
#include "svc_workers_internal.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>

/* CLOCK_REALTIME ms from now, as pthread_cond_timedwait wants it. */
static void deadline_after_ms(long ms, struct timespec *ts) {
    clock_gettime(CLOCK_REALTIME, ts);
    ts->tv_sec += ms / 1000;
    ts->tv_nsec += (ms % 1000) * 1000000L;
    if (ts->tv_nsec >= 1000000000L) {
        ts->tv_sec++;
        ts->tv_nsec -= 1000000000L;
    }
}

static void timed_wait(svc_workers *p, unsigned seen_seq, long ms) {
    struct timespec ts;
    deadline_after_ms(ms, &ts);
    pthread_mutex_lock(&p->mu);
    /* The sequence number catches a wake that came between the claim and here. */
    if (!atomic_load(&p->stopping) && p->wake_seq == seen_seq) {
        (void)pthread_cond_timedwait(&p->cv, &p->mu, &ts);
    }
    pthread_mutex_unlock(&p->mu);
}

static void *worker_main(void *arg) {
    svc_worker *wk = arg;
    svc_workers *p = wk->pool;
    while (!atomic_load(&p->stopping)) {
        pthread_mutex_lock(&p->mu);
        unsigned seq = p->wake_seq;
        pthread_mutex_unlock(&p->mu);
        job_record *rec = NULL;
        bo_error err;
        bo_error_clear(&err);
        bo_status st = job_store_claim(wk->store, &rec, &err);
        if (st == BO_ERR_NOT_FOUND) {
            timed_wait(p, seq, 1000);
            continue;
        }
        if (st != BO_OK) {
            json_t *f =
                json_pack("{s:I, s:s}", "worker", (json_int_t)wk->idx, "error", err.message);
            svc_log("error", "claim_failed", f);
            timed_wait(p, seq, 1000);
            continue;
        }
        svc_worker__run(wk, rec);
        job_record_free(rec);
    }
    pthread_mutex_lock(&p->mu);
    wk->exited = true;
    pthread_cond_broadcast(&p->exit_cv);
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

bo_status svc_workers_start(const svc_worker_env *env, unsigned n, svc_workers **out,
                            bo_error *err) {
    *out = NULL;
    svc_workers *p = calloc(1, sizeof *p);
    svc_worker *ws = calloc(n, sizeof *ws);
    if (p == NULL || ws == NULL) {
        free(p);
        free(ws);
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for %u workers", n);
    }
    p->env = *env;
    p->w = ws;
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->cv, NULL);
    pthread_cond_init(&p->exit_cv, NULL);
    atomic_init(&p->stopping, false);
    atomic_init(&p->busy, 0u);
    bo_status st = BO_OK;
    for (unsigned i = 0; i < n && st == BO_OK; i++) {
        svc_worker *wk = &ws[i];
        wk->pool = p;
        wk->idx = i;
        atomic_init(&wk->cancel, false);
        st = job_store_open(env->db_path, &env->store_opts, &wk->store, err);
        if (st == BO_OK) {
            int rc = pthread_create(&wk->thread, NULL, worker_main, wk);
            if (rc != 0) {
                st = bo_error_set(err, BO_ERR_INTERNAL, "cannot start worker %u: %s", i,
                                  strerror(rc));
            } else {
                wk->started = true;
            }
        }
        p->n = i + 1;
    }
    if (st != BO_OK) {
        svc_workers_destroy(p);
        return st;
    }
    *out = p;
    return BO_OK;
}

void svc_workers_wake(svc_workers *w) {
    pthread_mutex_lock(&w->mu);
    w->wake_seq++;
    pthread_cond_signal(&w->cv);
    pthread_mutex_unlock(&w->mu);
}

bool svc_workers_cancel(svc_workers *w, const char *job_id) {
    bool found = false;
    pthread_mutex_lock(&w->mu);
    for (unsigned i = 0; i < w->n; i++) {
        if (strcmp(w->w[i].job_id, job_id) == 0) {
            atomic_store(&w->w[i].cancel, true);
            found = true;
        }
    }
    pthread_mutex_unlock(&w->mu);
    return found;
}

unsigned svc_workers_count(const svc_workers *w) {
    return w->n;
}

unsigned svc_workers_busy(svc_workers *w) {
    return atomic_load(&w->busy);
}

static bool all_exited(const svc_workers *w) {
    for (unsigned i = 0; i < w->n; i++) {
        if (w->w[i].started && !w->w[i].exited) {
            return false;
        }
    }
    return true;
}

bool svc_workers_stop(svc_workers *w, long timeout_ms) {
    struct timespec ts;
    deadline_after_ms(timeout_ms, &ts);
    pthread_mutex_lock(&w->mu);
    atomic_store(&w->stopping, true);
    pthread_cond_broadcast(&w->cv);
    int rc = 0;
    while (!all_exited(w) && rc == 0) {
        rc = pthread_cond_timedwait(&w->exit_cv, &w->mu, &ts);
    }
    bool done = all_exited(w);
    pthread_mutex_unlock(&w->mu);
    /* Joining only the threads that exited never blocks. */
    for (unsigned i = 0; i < w->n; i++) {
        if (w->w[i].started && w->w[i].exited) {
            pthread_join(w->w[i].thread, NULL);
            w->w[i].started = false;
        }
    }
    w->abandoned = !done;
    return done;
}

void svc_workers_destroy(svc_workers *w) {
    if (w == NULL) {
        return;
    }
    if (w->abandoned || !svc_workers_stop(w, 30000)) {
        return; /* a thread still runs a pipeline on these structures */
    }
    for (unsigned i = 0; i < w->n; i++) {
        job_store_close(w->w[i].store);
    }
    pthread_cond_destroy(&w->exit_cv);
    pthread_cond_destroy(&w->cv);
    pthread_mutex_destroy(&w->mu);
    free(w->w);
    free(w);
}
