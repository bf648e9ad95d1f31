/* Suspended connections. The mutex is held across MHD_suspend_connection and every
 * MHD_resume_connection, and a waiter leaves the list when resumed: so a connection is
 * never resumed before it is suspended, nor twice (after a resume MHD may finish and
 * free it). */
#include "svc_waiters.h"

#include "jobs/job_store.h"
#include "svc_log.h"
#include "svc_query.h"

#include <errno.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define TICK_MS 100

typedef struct waiter {
    struct MHD_Connection *conn;
    char job_id[JOB_ID_SIZE];
    long long deadline_ms;
} waiter;

struct svc_waiters {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    pthread_t timer;
    bool timer_started, stop, closing;
    waiter *list;
    size_t n, cap;
    uint64_t seq; /* notifies so far */
};

/* Resumes list[i] and removes it (swap with the last); the caller holds mu. */
static void resume_at(svc_waiters *w, size_t i) {
    MHD_resume_connection(w->list[i].conn);
    w->list[i] = w->list[w->n - 1];
    w->n--;
}

static void *timer_main(void *arg) {
    svc_waiters *w = arg;
    pthread_mutex_lock(&w->mu);
    while (!w->stop) {
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        ts.tv_nsec += TICK_MS * 1000000L;
        if (ts.tv_nsec >= 1000000000L) {
            ts.tv_sec++;
            ts.tv_nsec -= 1000000000L;
        }
        (void)pthread_cond_timedwait(&w->cv, &w->mu, &ts);
        long long now = svc_mono_ms();
        for (size_t i = 0; i < w->n;) {
            if (w->list[i].deadline_ms <= now) {
                resume_at(w, i);
            } else {
                i++;
            }
        }
    }
    pthread_mutex_unlock(&w->mu);
    return NULL;
}

bo_status svc_waiters_create(svc_waiters **out, bo_error *err) {
    *out = NULL;
    svc_waiters *w = calloc(1, sizeof *w);
    if (w == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the waiter list");
    }
    if (pthread_mutex_init(&w->mu, NULL) != 0) {
        free(w);
        return bo_error_set(err, BO_ERR_INTERNAL, "pthread_mutex_init failed");
    }
    if (pthread_cond_init(&w->cv, NULL) != 0) {
        pthread_mutex_destroy(&w->mu);
        free(w);
        return bo_error_set(err, BO_ERR_INTERNAL, "pthread_cond_init failed");
    }
    int rc = pthread_create(&w->timer, NULL, timer_main, w);
    if (rc != 0) {
        svc_waiters_destroy(w);
        return bo_error_set(err, BO_ERR_INTERNAL, "cannot start the wait timer: %s", strerror(rc));
    }
    w->timer_started = true;
    *out = w;
    return BO_OK;
}

void svc_waiters_close(svc_waiters *w) {
    pthread_mutex_lock(&w->mu);
    w->closing = true;
    while (w->n > 0) {
        resume_at(w, w->n - 1);
    }
    pthread_mutex_unlock(&w->mu);
}

bool svc_waiters_closing(svc_waiters *w) {
    pthread_mutex_lock(&w->mu);
    bool c = w->closing;
    pthread_mutex_unlock(&w->mu);
    return c;
}

void svc_waiters_destroy(svc_waiters *w) {
    if (w == NULL) {
        return;
    }
    svc_waiters_close(w);
    if (w->timer_started) {
        pthread_mutex_lock(&w->mu);
        w->stop = true;
        pthread_cond_signal(&w->cv);
        pthread_mutex_unlock(&w->mu);
        pthread_join(w->timer, NULL);
    }
    pthread_cond_destroy(&w->cv);
    pthread_mutex_destroy(&w->mu);
    free(w->list);
    free(w);
}

uint64_t svc_waiters_seq(svc_waiters *w) {
    pthread_mutex_lock(&w->mu);
    uint64_t s = w->seq;
    pthread_mutex_unlock(&w->mu);
    return s;
}

svc_wait svc_waiters_suspend(svc_waiters *w, struct MHD_Connection *conn, const char *job_id,
                             long long deadline_ms, uint64_t seen_seq, bool retry_on_race) {
    pthread_mutex_lock(&w->mu);
    bool raced = w->seq != seen_seq;
    if (raced && retry_on_race) {
        pthread_mutex_unlock(&w->mu);
        return SVC_WAIT_RACED;
    }
    bool ok = !w->closing;
    if (ok && w->n == w->cap) {
        size_t cap = w->cap ? w->cap * 2 : 32;
        waiter *list = realloc(w->list, cap * sizeof *list);
        if (list == NULL) {
            ok = false; /* the caller answers now: a shorter wait, not an error */
        } else {
            w->list = list;
            w->cap = cap;
        }
    }
    if (ok) {
        waiter *x = &w->list[w->n++];
        x->conn = conn;
        svc_copy(x->job_id, sizeof x->job_id, job_id);
        x->deadline_ms = raced ? 0 : deadline_ms;
        MHD_suspend_connection(conn);
    }
    pthread_mutex_unlock(&w->mu);
    return ok ? SVC_WAIT_SUSPENDED : SVC_WAIT_REFUSED;
}

void svc_waiters_notify(svc_waiters *w, const char *job_id) {
    pthread_mutex_lock(&w->mu);
    w->seq++;
    for (size_t i = 0; i < w->n;) {
        if (strcmp(w->list[i].job_id, job_id) == 0) {
            resume_at(w, i);
        } else {
            i++;
        }
    }
    pthread_mutex_unlock(&w->mu);
}

size_t svc_waiters_count(svc_waiters *w) {
    pthread_mutex_lock(&w->mu);
    size_t n = w->n;
    pthread_mutex_unlock(&w->mu);
    return n;
}
