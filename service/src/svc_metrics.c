/* Counters and the Prometheus text. Labels are small closed sets (HTTP codes, job
 * states): no job id ever becomes a label, so the series count stays bounded. */
#include "svc_metrics.h"

#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const double svc_metrics_bounds[SVC_METRICS_BUCKETS] = {0.001, 0.005, 0.01, 0.025, 0.05, 0.1,
                                                        0.25,  0.5,   1.0,  2.5,   5.0,  10.0};

struct svc_metrics {
    pthread_mutex_t mu;
    svc_metrics_snapshot s;
};

svc_metrics *svc_metrics_create(void) {
    svc_metrics *m = calloc(1, sizeof *m);
    if (m != NULL && pthread_mutex_init(&m->mu, NULL) != 0) {
        free(m);
        m = NULL;
    }
    return m;
}

void svc_metrics_destroy(svc_metrics *m) {
    if (m == NULL) {
        return;
    }
    pthread_mutex_destroy(&m->mu);
    free(m);
}

void svc_metrics_observe_request(svc_metrics *m, unsigned status, double seconds) {
    pthread_mutex_lock(&m->mu);
    if (status < 600) {
        m->s.requests_by_code[status]++;
    }
    for (size_t i = 0; i < SVC_METRICS_BUCKETS; i++) {
        if (seconds <= svc_metrics_bounds[i]) {
            m->s.duration_buckets[i]++;
        }
    }
    m->s.duration_sum += seconds;
    m->s.duration_count++;
    pthread_mutex_unlock(&m->mu);
}

void svc_metrics_observe_header_timeout(svc_metrics *m) {
    pthread_mutex_lock(&m->mu);
    m->s.header_timeouts++;
    pthread_mutex_unlock(&m->mu);
}

void svc_metrics_observe_job(svc_metrics *m, job_state final) {
    pthread_mutex_lock(&m->mu);
    if ((unsigned) final < JOB_STATE_COUNT) {
        m->s.finished[final]++;
    }
    pthread_mutex_unlock(&m->mu);
}

void svc_metrics_snapshot_take(svc_metrics *m, svc_metrics_snapshot *out) {
    pthread_mutex_lock(&m->mu);
    *out = m->s;
    pthread_mutex_unlock(&m->mu);
}

/* A growing text buffer; the first failure sticks and render returns NULL. */
typedef struct text_buf {
    char *p;
    size_t n, cap;
    int failed;
} text_buf;

#if defined(__GNUC__)
__attribute__((format(printf, 2, 3)))
#endif
static void
put(text_buf *b, const char *fmt, ...) {
    if (b->failed) {
        return;
    }
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int k = vsnprintf(b->p + b->n, b->cap - b->n, fmt, ap);
        va_end(ap);
        if (k < 0) {
            b->failed = 1;
            return;
        }
        if ((size_t)k < b->cap - b->n) {
            b->n += (size_t)k;
            return;
        }
        size_t cap = b->cap * 2 + (size_t)k;
        char *p = realloc(b->p, cap);
        if (p == NULL) {
            b->failed = 1;
            return;
        }
        b->p = p;
        b->cap = cap;
    }
}

static void render_jobs(text_buf *b, const svc_metrics_snapshot *s) {
    put(b, "# HELP bvhoptd_jobs Jobs in the store, by state.\n# TYPE bvhoptd_jobs gauge\n");
    for (int st = 0; st < JOB_STATE_COUNT; st++) {
        put(b, "bvhoptd_jobs{state=\"%s\"} %llu\n", job_state_name((job_state)st),
            (unsigned long long)s->jobs[st]);
    }
    put(b, "# HELP bvhoptd_jobs_finished_total Jobs finished by this process, by final "
           "state.\n# TYPE bvhoptd_jobs_finished_total counter\n");
    for (int st = JOB_STATE_SUCCEEDED; st < JOB_STATE_COUNT; st++) {
        put(b, "bvhoptd_jobs_finished_total{state=\"%s\"} %llu\n", job_state_name((job_state)st),
            (unsigned long long)s->finished[st]);
    }
    put(b,
        "# HELP bvhoptd_workers Worker threads.\n# TYPE bvhoptd_workers gauge\n"
        "bvhoptd_workers %u\n",
        s->workers);
    put(b,
        "# HELP bvhoptd_workers_busy Workers running a job.\n"
        "# TYPE bvhoptd_workers_busy gauge\nbvhoptd_workers_busy %u\n",
        s->workers_busy);
    put(b,
        "# HELP bvhoptd_draining 1 while the daemon drains for shutdown.\n"
        "# TYPE bvhoptd_draining gauge\nbvhoptd_draining %d\n",
        s->draining);
}

static void render_http(text_buf *b, const svc_metrics_snapshot *s) {
    put(b, "# HELP bvhoptd_http_requests_total HTTP requests answered, by status code.\n"
           "# TYPE bvhoptd_http_requests_total counter\n");
    for (unsigned code = 100; code < 600; code++) {
        if (s->requests_by_code[code] != 0) {
            put(b, "bvhoptd_http_requests_total{code=\"%u\"} %llu\n", code,
                (unsigned long long)s->requests_by_code[code]);
        }
    }
    put(b, "# HELP bvhoptd_http_request_duration_seconds Time from request to response end.\n"
           "# TYPE bvhoptd_http_request_duration_seconds histogram\n");
    for (size_t i = 0; i < SVC_METRICS_BUCKETS; i++) {
        put(b, "bvhoptd_http_request_duration_seconds_bucket{le=\"%g\"} %llu\n",
            svc_metrics_bounds[i], (unsigned long long)s->duration_buckets[i]);
    }
    put(b, "bvhoptd_http_request_duration_seconds_bucket{le=\"+Inf\"} %llu\n",
        (unsigned long long)s->duration_count);
    put(b, "bvhoptd_http_request_duration_seconds_sum %.6f\n", s->duration_sum);
    put(b, "bvhoptd_http_request_duration_seconds_count %llu\n",
        (unsigned long long)s->duration_count);
    put(b,
        "# HELP bvhoptd_http_header_timeouts_total Connections closed because their request "
        "headers did not arrive within --header-timeout.\n"
        "# TYPE bvhoptd_http_header_timeouts_total counter\n"
        "bvhoptd_http_header_timeouts_total %llu\n",
        (unsigned long long)s->header_timeouts);
}

char *svc_metrics_render(const svc_metrics_snapshot *s) {
    text_buf b = {malloc(4096), 0, 4096, 0};
    if (b.p == NULL) {
        return NULL;
    }
    render_jobs(&b, s);
    render_http(&b, s);
    if (b.failed) {
        free(b.p);
        return NULL;
    }
    return b.p;
}
