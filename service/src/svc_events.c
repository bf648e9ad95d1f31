/* Event log of recent jobs. One mutex for the whole table: writers append a small
 * struct, readers copy a slice out as JSON, both short. */
#include "svc_events.h"

#include "svc_log.h"
#include "svc_query.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

typedef enum ev_type { EV_PHASE, EV_SAMPLE, EV_STATE } ev_type;

typedef struct ev_item {
    ev_type type;
    double t;
    char text[24]; /* phase name or state name */
    char reason[40];
    double progress, seconds, cost, best_cost;
    uint32_t batch;
} ev_item;

typedef struct ev_job {
    char id[JOB_ID_SIZE];
    double t0;
    ev_item *items;
    size_t n, cap;
    size_t n_samples_seen, n_samples_kept, stride;
    bool ended;
    uint64_t touched; /* a sequence number, for evicting the oldest */
} ev_job;

struct svc_events {
    pthread_mutex_t mu;
    ev_job jobs[SVC_EVENTS_MAX_JOBS];
    uint64_t seq;
};

svc_events *svc_events_create(void) {
    svc_events *ev = calloc(1, sizeof *ev);
    if (ev != NULL && pthread_mutex_init(&ev->mu, NULL) != 0) {
        free(ev);
        ev = NULL;
    }
    return ev;
}

void svc_events_destroy(svc_events *ev) {
    if (ev == NULL) {
        return;
    }
    for (size_t i = 0; i < SVC_EVENTS_MAX_JOBS; i++) {
        free(ev->jobs[i].items);
    }
    pthread_mutex_destroy(&ev->mu);
    free(ev);
}

static ev_job *find(svc_events *ev, const char *id) {
    for (size_t i = 0; i < SVC_EVENTS_MAX_JOBS; i++) {
        if (ev->jobs[i].id[0] != '\0' && strcmp(ev->jobs[i].id, id) == 0) {
            return &ev->jobs[i];
        }
    }
    return NULL;
}

/* A free slot, else the least recently touched ended job, else the least recently
 * touched of all (a table full of running jobs means more workers than slots). */
static ev_job *slot_for_new(svc_events *ev) {
    ev_job *best = NULL;
    for (size_t i = 0; i < SVC_EVENTS_MAX_JOBS; i++) {
        ev_job *j = &ev->jobs[i];
        if (j->id[0] == '\0') {
            return j;
        }
        if (best == NULL || (j->ended && !best->ended) ||
            (j->ended == best->ended && j->touched < best->touched)) {
            best = j;
        }
    }
    return best;
}

void svc_events_begin(svc_events *ev, const char *job_id) {
    pthread_mutex_lock(&ev->mu);
    ev_job *j = find(ev, job_id);
    if (j == NULL) {
        j = slot_for_new(ev);
    }
    free(j->items);
    memset(j, 0, sizeof *j);
    svc_copy(j->id, sizeof j->id, job_id);
    j->t0 = svc_mono_seconds();
    j->stride = 1;
    j->touched = ++ev->seq;
    pthread_mutex_unlock(&ev->mu);
}

void svc_events_forget(svc_events *ev, const char *job_id) {
    pthread_mutex_lock(&ev->mu);
    ev_job *j = find(ev, job_id);
    if (j != NULL) {
        free(j->items);
        memset(j, 0, sizeof *j);
    }
    pthread_mutex_unlock(&ev->mu);
}

/* Appends an item stamped with t; the caller holds the lock. */
static ev_item *append(ev_job *j) {
    if (j->n == j->cap) {
        size_t cap = j->cap ? j->cap * 2 : 64;
        ev_item *items = realloc(j->items, cap * sizeof *items);
        if (items == NULL) {
            return NULL; /* an event lost to memory pressure is acceptable */
        }
        j->items = items;
        j->cap = cap;
    }
    ev_item *it = &j->items[j->n++];
    memset(it, 0, sizeof *it);
    it->t = svc_mono_seconds() - j->t0;
    return it;
}

static void copy_text(char *dst, size_t size, const char *src) {
    if (src == NULL) {
        dst[0] = '\0';
        return;
    }
    size_t n = strlen(src);
    if (n >= size) {
        n = size - 1;
    }
    memcpy(dst, src, n);
    dst[n] = '\0';
}

void svc_events_phase(svc_events *ev, const char *job_id, const char *phase, double progress) {
    pthread_mutex_lock(&ev->mu);
    ev_job *j = find(ev, job_id);
    ev_item *it = j ? append(j) : NULL;
    if (it != NULL) {
        it->type = EV_PHASE;
        copy_text(it->text, sizeof it->text, phase);
        it->progress = progress;
        j->touched = ++ev->seq;
    }
    pthread_mutex_unlock(&ev->mu);
}

void svc_events_sample(svc_events *ev, const char *job_id, double seconds, uint32_t batch,
                       double cost, double best_cost) {
    pthread_mutex_lock(&ev->mu);
    ev_job *j = find(ev, job_id);
    if (j != NULL && j->n_samples_seen++ % j->stride == 0 &&
        j->n_samples_kept < SVC_EVENTS_MAX_SAMPLES) {
        ev_item *it = append(j);
        if (it != NULL) {
            it->type = EV_SAMPLE;
            it->seconds = seconds;
            it->batch = batch;
            it->cost = cost;
            it->best_cost = best_cost;
            if (++j->n_samples_kept % SVC_EVENTS_SAMPLE_STEP == 0) {
                j->stride *= 2;
            }
        }
    }
    pthread_mutex_unlock(&ev->mu);
}

void svc_events_state(svc_events *ev, const char *job_id, job_state state, const char *reason) {
    pthread_mutex_lock(&ev->mu);
    ev_job *j = find(ev, job_id);
    ev_item *it = j ? append(j) : NULL;
    if (it != NULL) {
        it->type = EV_STATE;
        copy_text(it->text, sizeof it->text, job_state_name(state));
        copy_text(it->reason, sizeof it->reason, reason);
        j->touched = ++ev->seq;
    }
    if (j != NULL && job_state_is_terminal(state)) {
        j->ended = true;
    }
    pthread_mutex_unlock(&ev->mu);
}

/* JSON has no NaN or infinity (json_real refuses them): those become null. */
static json_t *num(double x) {
    json_t *v = isfinite(x) ? json_real(x) : NULL;
    return v ? v : json_null();
}

static json_t *item_json(const ev_item *it) {
    static const char *const names[] = {"phase", "sample", "state"};
    json_t *o = json_object();
    if (o == NULL) {
        return NULL;
    }
    int rc = json_object_set_new(o, "type", json_string(names[it->type]));
    rc |= json_object_set_new(o, "t", num(it->t));
    if (it->type == EV_PHASE) {
        rc |= json_object_set_new(o, "phase", json_string(it->text));
        rc |= json_object_set_new(o, "progress", num(it->progress));
    } else if (it->type == EV_SAMPLE) {
        rc |= json_object_set_new(o, "seconds", num(it->seconds));
        rc |= json_object_set_new(o, "batch", json_integer(it->batch));
        rc |= json_object_set_new(o, "cost", num(it->cost));
        rc |= json_object_set_new(o, "best_cost", num(it->best_cost));
    } else {
        rc |= json_object_set_new(o, "state", json_string(it->text));
        rc |=
            json_object_set_new(o, "reason", it->reason[0] ? json_string(it->reason) : json_null());
    }
    if (rc != 0) {
        json_decref(o);
        return NULL;
    }
    return o;
}

bool svc_events_read(svc_events *ev, const char *job_id, size_t from, json_t **out, size_t *next,
                     bool *ended) {
    *out = NULL;
    *next = from;
    *ended = false;
    pthread_mutex_lock(&ev->mu);
    ev_job *j = find(ev, job_id);
    if (j == NULL) {
        pthread_mutex_unlock(&ev->mu);
        return false;
    }
    json_t *arr = json_array();
    for (size_t i = from; arr != NULL && i < j->n; i++) {
        if (json_array_append_new(arr, item_json(&j->items[i])) != 0) {
            json_decref(arr);
            arr = NULL;
        }
    }
    *out = arr;
    *next = j->n > from ? j->n : from;
    *ended = j->ended;
    pthread_mutex_unlock(&ev->mu);
    return true;
}

bool svc_events_elapsed(svc_events *ev, const char *job_id, double *seconds) {
    pthread_mutex_lock(&ev->mu);
    ev_job *j = find(ev, job_id);
    bool ok = j != NULL && !j->ended;
    if (ok) {
        *seconds = svc_mono_seconds() - j->t0;
    }
    pthread_mutex_unlock(&ev->mu);
    return ok;
}
