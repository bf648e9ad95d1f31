/* Submission-time scene checks, and scene errors without server paths. */
#include "svc_scene_check.h"

#include "jobs/job_pipeline.h"

#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

struct svc_scene_checks {
    pthread_mutex_t mu;
    uint64_t *keys; /* 0 = empty slot */
    size_t n_slots, next;
};

bo_status svc_scene_checks_create(size_t slots, svc_scene_checks **out, bo_error *err) {
    *out = NULL;
    svc_scene_checks *c = calloc(1, sizeof *c);
    uint64_t *keys = slots > 0 ? calloc(slots, sizeof *keys) : NULL;
    if (c == NULL || keys == NULL) {
        free(c);
        free(keys);
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the scene checks");
    }
    c->keys = keys;
    c->n_slots = slots;
    (void)pthread_mutex_init(&c->mu, NULL);
    *out = c;
    return BO_OK;
}

void svc_scene_checks_destroy(svc_scene_checks *c) {
    if (c == NULL) {
        return;
    }
    (void)pthread_mutex_destroy(&c->mu);
    free(c->keys);
    free(c);
}

/* FNV-1a over the path, then the file's size and modification time: a scene edited in
 * place (a bundled one, during development) is checked again. 0 when it cannot be
 * stat'ed (never remembered). */
static uint64_t scene_key(const char *path) {
    struct stat sb;
    if (stat(path, &sb) != 0) {
        return 0;
    }
    uint64_t h = UINT64_C(1469598103934665603);
    for (const unsigned char *p = (const unsigned char *)path; *p != '\0'; ++p) {
        h = (h ^ *p) * UINT64_C(1099511628211);
    }
    uint64_t parts[3] = {(uint64_t)sb.st_size, (uint64_t)sb.st_mtim.tv_sec,
                         (uint64_t)sb.st_mtim.tv_nsec};
    for (size_t i = 0; i < 3; ++i) {
        h = (h ^ parts[i]) * UINT64_C(1099511628211);
    }
    return h != 0 ? h : 1;
}

static bool remembered(svc_scene_checks *c, uint64_t key) {
    bool found = false;
    (void)pthread_mutex_lock(&c->mu);
    for (size_t i = 0; i < c->n_slots && !found; ++i) {
        found = c->keys[i] == key;
    }
    (void)pthread_mutex_unlock(&c->mu);
    return found;
}

static void remember(svc_scene_checks *c, uint64_t key) {
    (void)pthread_mutex_lock(&c->mu);
    c->keys[c->next] = key;
    c->next = (c->next + 1) % c->n_slots;
    (void)pthread_mutex_unlock(&c->mu);
}

bo_status svc_scene_check(svc_scene_checks *c, const char *scene_path, bo_error *err) {
    uint64_t key = c != NULL ? scene_key(scene_path) : 0;
    if (key != 0 && remembered(c, key)) {
        return BO_OK;
    }
    bo_error local;
    bo_error_clear(&local);
    bo_status st = job_pipeline_check_scene(scene_path, true, &local);
    if (st == BO_OK) {
        if (key != 0) {
            remember(c, key);
        }
        return BO_OK;
    }
    svc_scene_error_relativize(&local, scene_path);
    if (err != NULL && err->status == BO_OK) {
        *err = local;
    }
    return st;
}

/* Removes every occurrence of prefix (n bytes) from text. */
static void strip_all(char *text, const char *prefix, size_t n) {
    for (char *hit = strstr(text, prefix); hit != NULL; hit = strstr(hit, prefix)) {
        memmove(hit, hit + n, strlen(hit + n) + 1);
    }
}

void svc_scene_error_relativize(bo_error *err, const char *scene_path) {
    const char *slash = strrchr(scene_path, '/');
    if (slash == NULL) {
        return;
    }
    size_t n = (size_t)(slash - scene_path) + 1; /* the folder with its '/' */
    char dir[4096];
    if (n >= sizeof dir) {
        return;
    }
    memcpy(dir, scene_path, n);
    dir[n] = '\0';
    if (strncmp(err->file, dir, n) == 0) {
        memmove(err->file, err->file + n, strlen(err->file + n) + 1);
    }
    /* The message quotes the path too ("DIR/scene.pov:2:46: ..."); so may a message
     * that names the folder itself, without its '/'. */
    strip_all(err->message, dir, n);
    dir[n - 1] = '\0';
    if (n > 1 && strstr(err->message, dir) != NULL) {
        char *hit;
        while ((hit = strstr(err->message, dir)) != NULL) {
            /* "the scene folder 'DIR'" -> "the scene folder '.'" */
            hit[0] = '.';
            memmove(hit + 1, hit + n - 1, strlen(hit + n - 1) + 1);
        }
    }
}
