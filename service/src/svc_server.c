/* Start-up and shutdown of bvhoptd, in the order the design notes give: folders, store
 * (this node's lock, then recover orphaned jobs), scene store, stale temp files, workers,
 * HTTP. */
#include "service/svc_server.h"

#include "jobs/job_pipeline.h"
#include "svc_files.h"
#include "svc_http.h"
#include "svc_log.h"
#include "svc_orphans.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* Job resources kept rendered: about 1 KiB each. */
#define SVC_JOB_CACHE_SLOTS 4096
/* Scenes remembered as parsed: a key each. */
#define SVC_SCENE_CHECK_SLOTS 1024

/* The queue: --store, else the embedded SQLite file in the data folder. */
static bo_status store_location(svc_server *srv, bo_error *err) {
    if (srv->cfg.store[0] == '\0') {
        return svc_path_join(srv->db_path, sizeof srv->db_path, srv->cfg.data_dir, "jobs.db", err);
    }
    if (strlen(srv->cfg.store) >= sizeof srv->db_path) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "--store is longer than %zu bytes",
                            sizeof srv->db_path - 1);
    }
    svc_copy(srv->db_path, sizeof srv->db_path, srv->cfg.store);
    return BO_OK;
}

/* Folders under DATA. */
static bo_status make_layout(svc_server *srv, bo_error *err) {
    const char *data = srv->cfg.data_dir;
    bo_status st = svc_mkdir(data, err);
    if (st == BO_OK) {
        st = store_location(srv, err);
    }
    if (st == BO_OK) {
        st = svc_path_join(srv->scenes_root, sizeof srv->scenes_root, data, "scenes", err);
    }
    if (st == BO_OK) {
        st = svc_path_join(srv->jobs_root, sizeof srv->jobs_root, data, "jobs", err);
    }
    if (st == BO_OK) {
        st = svc_path_join(srv->uploads_root, sizeof srv->uploads_root, data, "uploads", err);
    }
    if (st == BO_OK) {
        st = svc_mkdir(srv->jobs_root, err);
    }
    if (st == BO_OK) {
        st = svc_mkdir(srv->uploads_root, err);
    }
    if (st == BO_OK) {
        st = svc_path_join(srv->batches_root, sizeof srv->batches_root, data, "batches", err);
    }
    if (st == BO_OK) {
        st = svc_mkdir(srv->batches_root, err);
    }
    return st;
}

/* A job folder another daemon may be writing: its job runs under another owner's lease
 * (after job_store_recover, every running job left is one), or the store cannot say
 * (then the folder is left alone too: a sweep must never touch a live run). A folder
 * named like no job is swept. */
static bool job_in_use_elsewhere(void *ctx, const char *job_id) {
    job_store *store = ctx;
    int64_t version = 0;
    job_state state = JOB_STATE_QUEUED;
    if (!job_id_is_valid(job_id)) {
        return false;
    }
    bo_status st = job_store_get_version(store, job_id, &version, &state, NULL);
    if (st == BO_ERR_NOT_FOUND) {
        return false;
    }
    return st != BO_OK || state == JOB_STATE_RUNNING || state == JOB_STATE_CANCEL_REQUESTED;
}

/* Files an upload in progress on another daemon may be writing are younger than this. */
#define SHARED_TMP_MIN_AGE_SECONDS 3600

/* How long start-up waits for a PostgreSQL node lock that another connection holds: a
 * daemon of this node killed just now holds it until the server ends its session, a
 * moment later. (SQLite's flock goes with the dead process at once: no wait.) */
#define NODE_LOCK_WAIT_MS 5000
#define NODE_LOCK_STEP_MS 100

/* job_store_lock_node, asked again every NODE_LOCK_STEP_MS for up to NODE_LOCK_WAIT_MS
 * while another connection holds it (PostgreSQL); then its error stands. */
static bo_status lock_node(job_store *store, bo_error *err) {
    bool sqlite = strcmp(job_store_backend_name(store), "sqlite") == 0;
    int wait_ms = sqlite ? 0 : NODE_LOCK_WAIT_MS;
    for (int waited = 0;; waited += NODE_LOCK_STEP_MS) {
        bo_error held;
        bo_error_clear(&held);
        bo_status st = job_store_lock_node(store, &held);
        if (st != BO_ERR_CONFLICT || waited >= wait_ms) {
            return st == BO_OK ? BO_OK : bo_error_set(err, st, "%s", held.message);
        }
        if (waited == 0) {
            svc_log("info", "node_lock_wait", json_pack("{s:s}", "message", held.message));
        }
        struct timespec ts = {0, NODE_LOCK_STEP_MS * 1000000L};
        (void)nanosleep(&ts, NULL);
    }
}

/* Recovery runs before any worker exists, as job_store_recover requires, and after this
 * daemon holds its node's lock: recovery takes every running job of the node, which must
 * then be an earlier process's, not a live daemon's under the same --node. The store
 * stays open (srv->node_store) for the daemon's lifetime, holding the lock. */
static bo_status recover(svc_server *srv, bo_error *err) {
    bo_status st = job_store_open(srv->db_path, &srv->store_opts, &srv->node_store, err);
    job_store *store = srv->node_store;
    size_t n_requeued = 0, n_failed = 0, n_canceled = 0, n_tmp = 0;
    if (st == BO_OK) {
        st = lock_node(store, err);
    }
    if (st == BO_OK) {
        st = job_store_recover(store, &n_requeued, &n_failed, &n_canceled, err);
    }
    if (st == BO_OK) {
        srv->store_shared = strcmp(job_store_backend_name(store), "sqlite") != 0;
        svc_log("info", "job_store",
                json_pack("{s:s, s:s, s:i}", "backend", job_store_backend_name(store), "owner",
                          job_store_owner(store), "lease_seconds", (int)srv->cfg.lease_seconds));
    }
    if (st == BO_OK) {
        st = scene_store_open(srv->scenes_root, err);
    }
    /* One daemon owns an SQLite queue's folder; a shared one's sweep skips the folders
     * of jobs other daemons run. */
    svc_job_filter shared = {.in_use = job_in_use_elsewhere,
                             .ctx = store,
                             .min_age_seconds = SHARED_TMP_MIN_AGE_SECONDS};
    const svc_job_filter *filter = srv->store_shared ? &shared : NULL;
    if (st == BO_OK) {
        /* POV-Ray that outlived the crash, before its job can run again. */
        st = svc_orphans_sweep(srv->jobs_root, filter, err);
    }
    if (st == BO_OK) {
        st = svc_remove_stale_tmp(srv->jobs_root, srv->uploads_root, filter, &n_tmp, err);
    }
    if (st == BO_OK) {
        svc_log("info", "recovered",
                json_pack("{s:I, s:I, s:I, s:I}", "requeued", (json_int_t)n_requeued, "failed",
                          (json_int_t)n_failed, "canceled", (json_int_t)n_canceled, "tmp_removed",
                          (json_int_t)n_tmp));
    }
    return st;
}

static bo_status load_extras(svc_server *srv, bo_error *err) {
    const svc_config *c = &srv->cfg;
    if (c->tokens_path[0] == '\0' && !svc_config_host_is_loopback(c->host)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "--listen %s is not a loopback address: it needs --tokens FILE",
                            c->host);
    }
    bo_status st = BO_OK;
    if (c->tokens_path[0] != '\0') {
        st = svc_tokens_load(c->tokens_path, &srv->tokens, err);
    }
    if (st == BO_OK && c->openapi_path[0] != '\0') {
        st = svc_read_file(c->openapi_path, 16u << 20, &srv->openapi, &srv->openapi_len, err);
    }
    return st;
}

static bo_status start_parts(svc_server *srv, bo_error *err) {
    srv->metrics = svc_metrics_create();
    srv->events = svc_events_create();
    if (srv->metrics == NULL || srv->events == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory at start-up");
    }
    bo_status st = svc_waiters_create(&srv->waiters, err);
    if (st == BO_OK) {
        st = svc_job_cache_create(SVC_JOB_CACHE_SLOTS, &srv->job_cache, err);
    }
    if (st == BO_OK) {
        st = svc_scene_checks_create(SVC_SCENE_CHECK_SLOTS, &srv->scene_checks, err);
    }
    if (st == BO_OK) {
        /* One connection per HTTP thread, plus slack for the SSE readers. */
        st = svc_dbpool_create(srv->db_path, &srv->store_opts, srv->cfg.http_threads + 2u, &srv->db,
                               err);
    }
    if (st == BO_OK) {
        svc_worker_env env = {
            .db_path = srv->db_path,
            .store_opts = srv->store_opts,
            .scenes_root = srv->scenes_root,
            .bundled_dir = srv->cfg.scenes_dir,
            .jobs_root = srv->jobs_root,
            .povray = srv->cfg.povray[0] ? srv->cfg.povray : NULL,
            .limits = {.max_triangles = srv->cfg.max_triangles, .max_pixels = srv->cfg.max_pixels},
            .events = srv->events,
            .waiters = srv->waiters,
            .metrics = srv->metrics,
        };
        st = svc_workers_start(&env, srv->cfg.workers, &srv->workers, err);
    }
    if (st == BO_OK) {
        st =
            svc_lease_keeper_start(srv->db_path, &srv->store_opts, srv->workers, &srv->leases, err);
    }
    if (st == BO_OK) {
        srv->retention_cfg = (svc_retention_config){
            .db_path = srv->db_path,
            .store_opts = srv->store_opts,
            .jobs_root = srv->jobs_root,
            .scenes_root = srv->scenes_root,
            .retain_days = srv->cfg.retain_days,
            .max_disk = srv->cfg.max_disk,
            .interval_seconds = srv->cfg.sweep_interval_seconds,
            .scene_lock = &srv->scene_lock,
        };
        st = svc_retention_start(&srv->retention_cfg, &srv->retention, err);
    }
    if (st == BO_OK) {
        st = svc_http__start(srv, err);
    }
    return st;
}

bo_status svc_server_create(const svc_config *cfg, svc_server **out, bo_error *err) {
    *out = NULL;
    svc_server *srv = calloc(1, sizeof *srv);
    if (srv == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the server");
    }
    srv->cfg = *cfg;
    srv->listen_fd = -1;
    srv->scene_lock_made = pthread_rwlock_init(&srv->scene_lock, NULL) == 0;
    atomic_init(&srv->draining, false);
    atomic_init(&srv->n_requests, 0);
    job_store_options_defaults(&srv->store_opts);
    srv->store_opts.max_attempts = cfg->max_attempts;
    srv->store_opts.sync_full = !cfg->sync_normal;
    svc_copy(srv->store_opts.node, sizeof srv->store_opts.node, cfg->node);
    srv->store_opts.lease_ms = (int)cfg->lease_seconds * 1000;
    bo_status st = srv->scene_lock_made ? load_extras(srv, err)
                                        : bo_error_set(err, BO_ERR_NOMEM, "cannot make a lock");
    if (st == BO_OK) {
        st = make_layout(srv, err);
    }
    if (st == BO_OK) {
        st = recover(srv, err);
    }
    if (st == BO_OK) {
        /* The image module's ~260 libraries load now, not inside the first job's
         * encoding phase (half a second or more of its reported time). */
        const char *oiio = job_pipeline_warm_up();
        svc_log("info", "image_module", json_pack("{s:s}", "version", oiio));
        st = start_parts(srv, err);
    }
    if (st != BO_OK) {
        svc_server_destroy(srv);
        return st;
    }
    *out = srv;
    return BO_OK;
}

uint16_t svc_server_port(const svc_server *srv) {
    return srv->port;
}

bo_status svc_server_drain(svc_server *srv, bo_error *err) {
    if (atomic_exchange(&srv->draining, true)) {
        return BO_OK;
    }
    svc_log("info", "draining", NULL);
    /* Resume the waiting connections first: they answer at once instead of after the
     * workers stop. */
    if (srv->waiters != NULL) {
        svc_waiters_close(srv->waiters);
    }
    if (srv->workers != NULL &&
        !svc_workers_stop(srv->workers, (long)srv->cfg.drain_timeout_seconds * 1000)) {
        srv->workers_running = true;
        svc_log("warn", "drain_timeout",
                json_pack("{s:i}", "seconds", (int)srv->cfg.drain_timeout_seconds));
    }
    /* The keeper renews leases while the workers stop; once they have, the drain below
     * hands their jobs back at once instead of letting the leases run out. */
    svc_lease_keeper_stop(srv->leases);
    srv->leases = NULL;
    size_t n = 0;
    bo_status st = BO_OK;
    if (srv->db != NULL) {
        job_store *store = svc_dbpool_acquire(srv->db);
        st = job_store_requeue_running(store, &n, err);
        svc_dbpool_release(srv->db, store);
    }
    svc_log("info", "drained",
            json_pack("{s:I, s:b}", "requeued", (json_int_t)n, "ok", st == BO_OK));
    return st;
}

bool svc_server_workers_running(const svc_server *srv) {
    return srv->workers_running;
}

void svc_server_destroy(svc_server *srv) {
    if (srv == NULL) {
        return;
    }
    if (srv->mhd != NULL || srv->workers != NULL) {
        (void)svc_server_drain(srv, NULL);
    }
    if (srv->waiters != NULL) {
        svc_waiters_close(srv->waiters); /* nothing may stay suspended at MHD_stop_daemon */
    }
    svc_http__stop(srv);
    svc_lease_keeper_stop(srv->leases);
    srv->leases = NULL;
    svc_retention_stop(srv->retention);
    srv->retention = NULL;
    if (srv->workers_running) {
        return; /* a worker still uses the rest; process exit reclaims it */
    }
    svc_workers_destroy(srv->workers);
    svc_waiters_destroy(srv->waiters);
    svc_dbpool_destroy(srv->db);
    svc_job_cache_destroy(srv->job_cache);
    svc_scene_checks_destroy(srv->scene_checks);
    svc_events_destroy(srv->events);
    svc_metrics_destroy(srv->metrics);
    svc_tokens_destroy(srv->tokens);
    free(srv->openapi);
    if (srv->scene_lock_made) {
        pthread_rwlock_destroy(&srv->scene_lock);
    }
    job_store_close(srv->node_store); /* last: the node is ours until everything stopped */
    free(srv);
}
