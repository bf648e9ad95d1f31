/* The job resource cache: direct-mapped slots, each under one of a few mutexes. */
#include "svc_job_cache.h"

#include "jobs/job_store.h"

#include <pthread.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#define N_LOCKS 16

typedef struct slot {
    char id[JOB_ID_SIZE]; /* "" when empty */
    int64_t version;
    char *body;
    size_t n;
} slot;

struct svc_job_cache {
    pthread_mutex_t locks[N_LOCKS];
    slot *slots;
    size_t n_slots;
};

/* Job ids are random hex: their first 8 characters spread the slots well enough. */
static size_t slot_of(const svc_job_cache *c, const char *id) {
    uint32_t h = 2166136261u; /* FNV-1a over the id */
    for (size_t i = 0; i < JOB_ID_LEN && id[i] != '\0'; i++) {
        h = (h ^ (unsigned char)id[i]) * 16777619u;
    }
    return h % c->n_slots;
}

bo_status svc_job_cache_create(size_t n_slots, svc_job_cache **out, bo_error *err) {
    *out = NULL;
    svc_job_cache *c = calloc(1, sizeof *c);
    slot *slots = n_slots > 0 ? calloc(n_slots, sizeof *slots) : NULL;
    if (c == NULL || slots == NULL) {
        free(c);
        free(slots);
        return bo_error_set(err, n_slots ? BO_ERR_NOMEM : BO_ERR_INVALID_ARG,
                            "cannot make a job cache of %zu slots", n_slots);
    }
    for (size_t i = 0; i < N_LOCKS; i++) {
        pthread_mutex_init(&c->locks[i], NULL);
    }
    c->slots = slots;
    c->n_slots = n_slots;
    *out = c;
    return BO_OK;
}

void svc_job_cache_destroy(svc_job_cache *c) {
    if (c == NULL) {
        return;
    }
    for (size_t i = 0; i < c->n_slots; i++) {
        free(c->slots[i].body);
    }
    for (size_t i = 0; i < N_LOCKS; i++) {
        pthread_mutex_destroy(&c->locks[i]);
    }
    free(c->slots);
    free(c);
}

bool svc_job_cache_get(svc_job_cache *c, const char *id, int64_t version, char **body, size_t *n) {
    *body = NULL;
    *n = 0;
    size_t i = slot_of(c, id);
    pthread_mutex_t *mu = &c->locks[i % N_LOCKS];
    pthread_mutex_lock(mu);
    const slot *s = &c->slots[i];
    if (s->body != NULL && s->version == version && strcmp(s->id, id) == 0) {
        *body = malloc(s->n);
        if (*body != NULL) {
            memcpy(*body, s->body, s->n);
            *n = s->n;
        }
    }
    pthread_mutex_unlock(mu);
    return *body != NULL;
}

void svc_job_cache_put(svc_job_cache *c, const char *id, int64_t version, const char *body,
                       size_t n) {
    if (strlen(id) != JOB_ID_LEN || n == 0) {
        return;
    }
    char *copy = malloc(n);
    if (copy == NULL) {
        return;
    }
    memcpy(copy, body, n);
    size_t i = slot_of(c, id);
    pthread_mutex_t *mu = &c->locks[i % N_LOCKS];
    pthread_mutex_lock(mu);
    slot *s = &c->slots[i];
    /* An older copy of a newer version (a slow renderer finishing late) must not win. */
    bool same_job = strcmp(s->id, id) == 0;
    if (same_job && s->body != NULL && s->version > version) {
        pthread_mutex_unlock(mu);
        free(copy);
        return;
    }
    char *old = s->body;
    memcpy(s->id, id, JOB_ID_SIZE);
    s->version = version;
    s->body = copy;
    s->n = n;
    pthread_mutex_unlock(mu);
    free(old);
}
