/* Retention sweeps: ended jobs' folders, then unused uploaded scenes. */
#define _XOPEN_SOURCE 700 /* nftw */
#include "svc_retention.h"

#include "jobs/job_spec.h"
#include "jobs/job_store_retention.h"
#include "jobs/scene_store.h"
#include "svc_files.h"
#include "svc_log.h"

#include <dirent.h>
#include <errno.h>
#include <ftw.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define MS_PER_DAY (86400LL * 1000LL)
#define BATCH      64   /* ended jobs read per query */
#define PATH_SIZE  4096

/* nftw keeps no user pointer: the running total lives here, one walk at a time. */
static _Thread_local uint64_t walk_bytes;

static int add_size(const char *path, const struct stat *sb, int type, struct FTW *ftw) {
    (void)path;
    (void)ftw;
    if (type == FTW_F) {
        walk_bytes += (uint64_t)sb->st_blocks * 512u; /* what the file takes on disk */
    }
    return 0;
}

static int remove_entry(const char *path, const struct stat *sb, int type, struct FTW *ftw) {
    (void)sb;
    (void)ftw;
    if (type == FTW_F || type == FTW_SL || type == FTW_SLN) {
        walk_bytes += (uint64_t)sb->st_blocks * 512u;
    }
    (void)(type == FTW_DP ? rmdir(path) : unlink(path));
    return 0;
}

/* Bytes on disk under path (0 when it does not exist). */
static uint64_t tree_bytes(const char *path) {
    walk_bytes = 0;
    (void)nftw(path, add_size, 16, FTW_PHYS);
    return walk_bytes;
}

/* Removes the tree at path, not following links; *bytes what it held. A missing path
 * is not an error. */
static bo_status remove_tree(const char *path, uint64_t *bytes, bo_error *err) {
    walk_bytes = 0;
    int rc = nftw(path, remove_entry, 16, FTW_PHYS | FTW_DEPTH);
    *bytes = walk_bytes;
    struct stat sb;
    if (rc != 0 && errno != ENOENT) {
        return bo_error_set(err, BO_ERR_IO, "remove %s: %s", path, strerror(errno));
    }
    if (lstat(path, &sb) == 0) {
        return bo_error_set(err, BO_ERR_IO, "remove %s: some of it could not be removed", path);
    }
    return BO_OK;
}

bo_status svc_retention_expire_job(job_store *store, const char *jobs_root, const char *id,
                                   job_state *state, uint64_t *bytes, bo_error *err) {
    uint64_t freed = 0;
    if (bytes != NULL) {
        *bytes = 0;
    }
    /* The mark first: a crash before the removal leaves files that the next sweep
     * removes, never artifact records naming files that are gone. */
    bo_status st = job_store_expire_artifacts(store, id, state, err);
    char dir[PATH_SIZE];
    if (st == BO_OK) {
        st = svc_path_join(dir, sizeof dir, jobs_root, id, err);
    }
    if (st == BO_OK) {
        st = remove_tree(dir, &freed, err);
    }
    if (bytes != NULL) {
        *bytes = freed;
    }
    return st;
}

static int64_t now_ms(void) {
    return (int64_t)svc_now_ms();
}

/* Expires up to `want` ended jobs changed before `before`, oldest first; stops early
 * once a disk cap is met (*used tracks the bytes in use). */
static bo_status expire_jobs(const svc_retention_config *cfg, job_store *store, int64_t before,
                             uint64_t *used, svc_retention_stats *stats, bo_error *err) {
    for (;;) {
        if (before == INT64_MAX && *used <= cfg->max_disk) {
            return BO_OK; /* under the cap */
        }
        job_record *recs = NULL;
        size_t n = 0;
        bo_status st = job_store_list_expirable(store, before, BATCH, &recs, &n, err);
        if (st != BO_OK) {
            return st;
        }
        for (size_t i = 0; st == BO_OK && i < n; i++) {
            if (before == INT64_MAX && *used <= cfg->max_disk) {
                break;
            }
            uint64_t freed = 0;
            st = svc_retention_expire_job(store, cfg->jobs_root, recs[i].id, NULL, &freed, err);
            if (st == BO_OK) {
                stats->jobs_expired++;
                stats->bytes_freed += freed;
                *used = *used > freed ? *used - freed : 0;
            }
        }
        job_record_array_free(recs, n);
        if (st != BO_OK || n < BATCH) {
            return st;
        }
    }
}

typedef struct scene_entry {
    char id[SCENE_ID_SIZE];
    int64_t mtime_ms;
} scene_entry;

static int by_age(const void *a, const void *b) {
    int64_t x = ((const scene_entry *)a)->mtime_ms, y = ((const scene_entry *)b)->mtime_ms;
    return x < y ? -1 : x > y;
}

/* The stored scenes, oldest upload first. */
static bo_status list_scenes(const char *root, scene_entry **out, size_t *n, bo_error *err) {
    *out = NULL;
    *n = 0;
    DIR *d = opendir(root);
    if (d == NULL) {
        return errno == ENOENT ? BO_OK
                               : bo_error_set(err, BO_ERR_IO, "opendir %s: %s", root,
                                              strerror(errno));
    }
    size_t cap = 0;
    bo_status st = BO_OK;
    struct dirent *e;
    while (st == BO_OK && (e = readdir(d)) != NULL) {
        char path[PATH_SIZE];
        struct stat sb;
        if (!job_spec_scene_is_id(e->d_name) ||
            svc_path_join(path, sizeof path, root, e->d_name, NULL) != BO_OK ||
            lstat(path, &sb) != 0 || !S_ISDIR(sb.st_mode)) {
            continue;
        }
        if (*n == cap) {
            cap = cap ? 2 * cap : 64;
            scene_entry *grown = realloc(*out, cap * sizeof *grown);
            if (grown == NULL) {
                st = bo_error_set(err, BO_ERR_NOMEM, "out of memory listing scenes");
                break;
            }
            *out = grown;
        }
        memcpy((*out)[*n].id, e->d_name, SCENE_ID_SIZE); /* an id: SCENE_ID_LEN + NUL */
        (*out)[*n].mtime_ms =
            (int64_t)sb.st_mtim.tv_sec * 1000 + (int64_t)(sb.st_mtim.tv_nsec / 1000000);
        ++*n;
    }
    closedir(d);
    if (st == BO_OK && *n > 1) {
        qsort(*out, *n, sizeof **out, by_age);
    }
    return st;
}

/* Removes scenes no kept job names: those uploaded before `before`, and then, while over
 * the disk cap, older ones of the rest too. */
static bo_status remove_scenes(const svc_retention_config *cfg, job_store *store, int64_t before,
                               uint64_t *used, svc_retention_stats *stats, bo_error *err) {
    scene_entry *scenes = NULL;
    size_t n = 0;
    bo_status st = list_scenes(cfg->scenes_root, &scenes, &n, err);
    for (size_t i = 0; st == BO_OK && i < n; i++) {
        bool old = scenes[i].mtime_ms < before;
        bool over = cfg->max_disk > 0 && *used > cfg->max_disk;
        if (!old && !over) {
            continue;
        }
        pthread_rwlock_wrlock(cfg->scene_lock);
        /* Again under the lock: an upload of the same bytes may have renewed it. */
        char path[PATH_SIZE];
        struct stat sb;
        bool in_use = true;
        st = svc_path_join(path, sizeof path, cfg->scenes_root, scenes[i].id, err);
        if (st == BO_OK && lstat(path, &sb) == 0) {
            int64_t m = (int64_t)sb.st_mtim.tv_sec * 1000 + (int64_t)(sb.st_mtim.tv_nsec / 1000000);
            old = m < before;
            st = old || over ? job_store_scene_in_use(store, scenes[i].id, &in_use, err) : BO_OK;
        }
        uint64_t freed = 0;
        if (st == BO_OK && !in_use && (old || over)) {
            freed = tree_bytes(path);
            st = scene_store_remove(cfg->scenes_root, scenes[i].id, err);
            if (st == BO_ERR_NOT_FOUND) {
                st = BO_OK;
                freed = 0;
            } else if (st == BO_OK) {
                stats->scenes_removed++;
            }
        }
        pthread_rwlock_unlock(cfg->scene_lock);
        stats->bytes_freed += freed;
        *used = *used > freed ? *used - freed : 0;
    }
    free(scenes);
    return st;
}

/* Folders of expired jobs that a crash left (the mark is set before the removal). */
static bo_status remove_leftovers(const svc_retention_config *cfg, job_store *store,
                                  svc_retention_stats *stats, bo_error *err) {
    DIR *d = opendir(cfg->jobs_root);
    if (d == NULL) {
        return errno == ENOENT ? BO_OK
                               : bo_error_set(err, BO_ERR_IO, "opendir %s: %s", cfg->jobs_root,
                                              strerror(errno));
    }
    bo_status st = BO_OK;
    struct dirent *e;
    while (st == BO_OK && (e = readdir(d)) != NULL) {
        bool expired = false;
        char path[PATH_SIZE];
        if (!job_id_is_valid(e->d_name) ||
            job_store_is_expired(store, e->d_name, &expired, NULL) != BO_OK || !expired ||
            svc_path_join(path, sizeof path, cfg->jobs_root, e->d_name, NULL) != BO_OK) {
            continue;
        }
        uint64_t freed = 0;
        st = remove_tree(path, &freed, err);
        stats->bytes_freed += freed;
    }
    closedir(d);
    return st;
}

bo_status svc_retention_sweep(const svc_retention_config *cfg, job_store *store,
                              svc_retention_stats *out, bo_error *err) {
    memset(out, 0, sizeof *out);
    int64_t before = cfg->retain_days > 0 ? now_ms() - (int64_t)cfg->retain_days * MS_PER_DAY
                                          : INT64_MIN;
    uint64_t used = 0;
    bo_status st = remove_leftovers(cfg, store, out, err);
    if (st == BO_OK && cfg->retain_days > 0) {
        st = expire_jobs(cfg, store, before, &used, out, err);
    }
    if (st == BO_OK && cfg->max_disk > 0) {
        used = tree_bytes(cfg->jobs_root) + tree_bytes(cfg->scenes_root);
        st = expire_jobs(cfg, store, INT64_MAX, &used, out, err);
    }
    if (st == BO_OK) {
        st = remove_scenes(cfg, store, before, &used, out, err);
    }
    out->bytes_used = used;
    return st;
}

struct svc_retention {
    svc_retention_config cfg;
    pthread_t thread;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    bool stop;
};

static void log_sweep(const svc_retention_stats *s, const bo_error *err, bool ok) {
    if (!ok) {
        svc_log("error", "retention_failed", json_pack("{s:s}", "error", err->message));
    } else if (s->jobs_expired > 0 || s->scenes_removed > 0 || s->bytes_freed > 0) {
        svc_log("info", "retention",
                json_pack("{s:I, s:I, s:I, s:I}", "jobs_expired", (json_int_t)s->jobs_expired,
                          "scenes_removed", (json_int_t)s->scenes_removed, "bytes_freed",
                          (json_int_t)s->bytes_freed, "bytes_used", (json_int_t)s->bytes_used));
    }
}

static void *sweeper_main(void *arg) {
    svc_retention *r = arg;
    job_store *store = NULL;
    bo_error err;
    bo_error_clear(&err);
    if (job_store_open(r->cfg.db_path, &r->cfg.store_opts, &store, &err) != BO_OK) {
        svc_log("error", "retention_failed", json_pack("{s:s}", "error", err.message));
        return NULL;
    }
    pthread_mutex_lock(&r->mu);
    while (!r->stop) {
        pthread_mutex_unlock(&r->mu);
        svc_retention_stats stats;
        bo_error_clear(&err);
        bo_status st = svc_retention_sweep(&r->cfg, store, &stats, &err);
        log_sweep(&stats, &err, st == BO_OK);
        struct timespec until;
        clock_gettime(CLOCK_REALTIME, &until);
        double s = r->cfg.interval_seconds > 0.01 ? r->cfg.interval_seconds : 0.01;
        until.tv_sec += (time_t)s;
        until.tv_nsec += (long)((s - (double)(time_t)s) * 1e9);
        if (until.tv_nsec >= 1000000000L) {
            until.tv_sec++;
            until.tv_nsec -= 1000000000L;
        }
        pthread_mutex_lock(&r->mu);
        while (!r->stop && pthread_cond_timedwait(&r->cv, &r->mu, &until) != ETIMEDOUT) {
        }
    }
    pthread_mutex_unlock(&r->mu);
    job_store_close(store);
    return NULL;
}

bo_status svc_retention_start(const svc_retention_config *cfg, svc_retention **out,
                              bo_error *err) {
    *out = NULL;
    if (cfg->retain_days == 0 && cfg->max_disk == 0) {
        return BO_OK;
    }
    svc_retention *r = calloc(1, sizeof *r);
    if (r == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the retention sweeper");
    }
    r->cfg = *cfg;
    pthread_mutex_init(&r->mu, NULL);
    pthread_cond_init(&r->cv, NULL);
    int rc = pthread_create(&r->thread, NULL, sweeper_main, r);
    if (rc != 0) {
        pthread_cond_destroy(&r->cv);
        pthread_mutex_destroy(&r->mu);
        free(r);
        return bo_error_set(err, BO_ERR_INTERNAL, "cannot start the retention sweeper: %s",
                            strerror(rc));
    }
    *out = r;
    return BO_OK;
}

void svc_retention_stop(svc_retention *r) {
    if (r == NULL) {
        return;
    }
    pthread_mutex_lock(&r->mu);
    r->stop = true;
    pthread_cond_signal(&r->cv);
    pthread_mutex_unlock(&r->mu);
    pthread_join(r->thread, NULL);
    pthread_cond_destroy(&r->cv);
    pthread_mutex_destroy(&r->mu);
    free(r);
}
