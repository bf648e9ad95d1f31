/* One job on a worker: spec, scene, pipeline with hooks, artifacts, final state. */
#include "jobs/job_spec.h"
#include "jobs/sha256.h"
#include "svc_files.h"
#include "svc_log.h"
#include "svc_problem.h"
#include "svc_query.h"
#include "svc_scene_check.h"
#include "svc_scene_path.h"
#include "svc_workers_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PROGRESS_EVERY_MS    250
#define NOTIFY_EVERY_MS      100
#define STORE_CHECK_EVERY_MS 1000

static void hook_phase(void *user, const char *phase, double progress) {
    svc_worker *wk = user;
    const svc_worker_env *env = &wk->pool->env;
    long long now = svc_mono_ms();
    bool changed = strncmp(wk->phase, phase, sizeof wk->phase - 1) != 0;
    if (!changed && now - wk->last_progress_ms < PROGRESS_EVERY_MS) {
        return;
    }
    if (changed) {
        (void)snprintf(wk->phase, sizeof wk->phase, "%s", phase);
        svc_events_phase(env->events, wk->job_id, phase, progress);
    }
    wk->last_progress_ms = now;
    bo_error err;
    bo_error_clear(&err);
    if (job_store_set_progress(wk->store, wk->job_id, phase, progress, &err) != BO_OK) {
        svc_log("warn", "progress_not_recorded",
                json_pack("{s:s, s:s}", "job_id", wk->job_id, "error", err.message));
    }
    wk->last_notify_ms = now;
    svc_waiters_notify(env->waiters, wk->job_id);
}

static void hook_sample(void *user, double seconds, uint32_t batch, double cost, double best_cost) {
    svc_worker *wk = user;
    const svc_worker_env *env = &wk->pool->env;
    /* "Lowest so far" is kept here as well: it must never be below a cost seen, whatever
     * the pipeline passes (a best_cost of 0 before any best is known, say). */
    if (cost < wk->best_cost) {
        wk->best_cost = cost;
    }
    if (best_cost > 0 && best_cost < wk->best_cost) {
        wk->best_cost = best_cost;
    }
    svc_events_sample(env->events, wk->job_id, seconds, batch, cost, wk->best_cost);
    long long now = svc_mono_ms();
    if (now - wk->last_notify_ms >= NOTIFY_EVERY_MS) {
        wk->last_notify_ms = now;
        svc_waiters_notify(env->waiters, wk->job_id);
    }
}

/* A heartbeat on the running job: a lease another claim holds now, or one this daemon
 * could not renew for two thirds of the lease (the store unreachable: by the time it
 * would run out another daemon may take the job), marks it lost; a cancel_requested
 * state sets the cancel flag. */
static void check_lease(svc_worker *wk, long long now) {
    job_state state = JOB_STATE_RUNNING;
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job_store_heartbeat(wk->store, wk->job_id, &state, &err);
    long long lease_ms = wk->pool->env.store_opts.lease_ms;
    if (st == BO_OK) {
        wk->last_lease_ok_ms = now;
        if (state == JOB_STATE_CANCEL_REQUESTED) {
            atomic_store(&wk->cancel, true);
        }
        return;
    }
    if (st == BO_ERR_CONFLICT || st == BO_ERR_NOT_FOUND ||
        now - wk->last_lease_ok_ms > lease_ms * 2 / 3) {
        wk->lease_lost = true;
        svc_log("warn", "lease_lost",
                json_pack("{s:s, s:s}", "job_id", wk->job_id, "error", err.message));
    }
}

/* True when the user canceled (DELETE on this daemon, or the store says so: another
 * daemon may share the queue), the daemon drains, or the lease is lost (the job went
 * back to the queue while this daemon could not renew it: another daemon may run it
 * now, so this run must stop and drop its result). The store check is a heartbeat. */
static bool hook_cancel(void *user) {
    svc_worker *wk = user;
    if (wk->lease_lost || atomic_load(&wk->cancel) || atomic_load(&wk->pool->stopping)) {
        return true;
    }
    long long now = svc_mono_ms();
    if (now - wk->last_store_check_ms < STORE_CHECK_EVERY_MS) {
        return false;
    }
    wk->last_store_check_ms = now;
    check_lease(wk, now);
    return wk->lease_lost || atomic_load(&wk->cancel);
}

static void record_artifact(svc_worker *wk, const char *name, const char *path, int64_t bytes,
                            const char *sha) {
    bo_error err;
    bo_error_clear(&err);
    if (job_store_add_artifact(wk->store, wk->job_id, name, path, bytes, sha, &err) != BO_OK) {
        svc_log("error", "artifact_not_recorded",
                json_pack("{s:s, s:s, s:s}", "job_id", wk->job_id, "artifact", name, "error",
                          err.message));
    }
}

/* error.json: why the job failed, with the source location of a parse error, so the job
 * resource and the report route can show file:line:column after a restart too. Written
 * whole (temp, fsync, rename); true when *art (pointing into path and sha) may be
 * recorded. */
static bool write_error_artifact(svc_worker *wk, const char *out_dir, const char *reason,
                                 bo_status st, const bo_error *err, char path[4096], char sha[65],
                                 job_artifact_record *art) {
    if (out_dir[0] == '\0' || svc_path_join(path, 4096, out_dir, "error.json", NULL) != BO_OK) {
        return false;
    }
    json_t *msg = json_string(err->message);
    json_t *o =
        json_pack("{s:s, s:s, s:o, s:o}", "reason", reason, "status", bo_status_name(st), "message",
                  msg ? msg : json_string("?"), "errors", svc_problem_errors(err));
    char *text = o ? json_dumps(o, JSON_COMPACT) : NULL;
    json_decref(o);
    bo_error werr;
    bo_error_clear(&werr);
    bool ok = false;
    if (text != NULL && svc_write_atomic(path, text, strlen(text), &werr) == BO_OK) {
        job_sha256_hex(text, strlen(text), sha);
        *art = (job_artifact_record){
            .name = "error.json", .path = path, .bytes = (int64_t)strlen(text), .sha256 = sha};
        ok = true;
    } else if (text != NULL) {
        svc_log("error", "error_artifact_failed",
                json_pack("{s:s, s:s}", "job_id", wk->job_id, "error", werr.message));
    }
    free(text);
    return ok;
}

/* The artifacts and the final state in one transaction (one version change, one commit);
 * true when the final state was recorded. When that fails on a database error, the old
 * way: each artifact on its own (a bad record is logged and skipped), then the state.
 * A job that is no longer ours (BO_ERR_CONFLICT: requeued, or its lease lost and claimed
 * elsewhere) gets nothing recorded. A job left running for the drain gets its artifacts. */
static bool record_and_finish(svc_worker *wk, const char *id, bool finish, job_state final,
                              const char *reason, const job_artifact_record *arts, size_t n) {
    bo_status st = BO_OK;
    if (wk->lease_lost) {
        return false; /* another daemon owns the job now: its result is the one recorded */
    }
    if (finish) {
        bo_error ferr;
        bo_error_clear(&ferr);
        st = job_store_finish_with_artifacts(wk->store, id, final, reason, arts, n, &ferr);
        if (st == BO_OK) {
            return true;
        }
        svc_log("error", "finish_failed",
                json_pack("{s:s, s:s}", "job_id", id, "error", ferr.message));
        if (st == BO_ERR_CONFLICT) {
            /* No longer ours (requeued, or claimed elsewhere after the lease ran out):
             * nothing of this run is recorded. */
            wk->lease_lost = true;
            return false;
        }
    }
    for (size_t i = 0; i < n; i++) {
        record_artifact(wk, arts[i].name, arts[i].path, arts[i].bytes, arts[i].sha256);
    }
    if (!finish) {
        return false;
    }
    bo_error ferr;
    bo_error_clear(&ferr);
    st = job_store_finish(wk->store, id, final, reason, &ferr);
    if (st != BO_OK) {
        svc_log("error", "finish_failed",
                json_pack("{s:s, s:s}", "job_id", id, "error", ferr.message));
    }
    return st == BO_OK;
}

/* Spec, scene path and output folder of a claimed job. */
static bo_status prepare(svc_worker *wk, const job_record *rec, job_spec *spec, char *scene_path,
                         size_t scene_size, char *out_dir, size_t out_size, bo_error *err) {
    const svc_worker_env *env = &wk->pool->env;
    bo_status st = job_spec_from_json(rec->spec_json, strlen(rec->spec_json), spec, err);
    if (st == BO_OK) {
        st = svc_scene_resolve(env->scenes_root, env->bundled_dir, spec->scene, scene_path,
                               scene_size, err);
    }
    if (st == BO_OK) {
        st = svc_job_run_dir(out_dir, out_size, env->jobs_root, rec->id, rec->attempt, err);
    }
    if (st == BO_OK) {
        st = svc_mkdir(out_dir, err);
    }
    return st;
}

static void begin(svc_worker *wk, const job_record *rec) {
    svc_workers *p = wk->pool;
    pthread_mutex_lock(&p->mu);
    svc_copy(wk->job_id, sizeof wk->job_id, rec->id);
    atomic_store(&wk->cancel, false);
    wk->lease_lost = false;
    pthread_mutex_unlock(&p->mu);
    wk->phase[0] = '\0';
    wk->last_progress_ms = wk->last_notify_ms = 0;
    wk->last_store_check_ms = 0; /* the first cancel poll reads the store */
    wk->last_lease_ok_ms = svc_mono_ms(); /* the claim itself */
    wk->best_cost = HUGE_VAL;
    atomic_fetch_add(&p->busy, 1u);
    svc_events_begin(p->env.events, rec->id);
    svc_events_state(p->env.events, rec->id, JOB_STATE_RUNNING, NULL);
    svc_waiters_notify(p->env.waiters, rec->id);
    svc_log("info", "job_started",
            json_pack("{s:s, s:i, s:I}", "job_id", rec->id, "attempt", rec->attempt, "worker",
                      (json_int_t)wk->idx));
}

static void end(svc_worker *wk, const char *id, job_state final, const char *reason, bool finished,
                double seconds) {
    svc_workers *p = wk->pool;
    if (finished) {
        svc_events_state(p->env.events, id, final, reason);
        svc_metrics_observe_job(p->env.metrics, final);
    } else if (wk->lease_lost) {
        svc_events_forget(p->env.events, id);
    }
    svc_waiters_notify(p->env.waiters, id);
    json_t *f = json_pack("{s:s, s:s, s:f}", "job_id", id, "state",
                          finished         ? job_state_name(final)
                          : wk->lease_lost ? "lease_lost"
                                           : "interrupted",
                          "seconds", seconds);
    if (f != NULL && reason != NULL) {
        json_object_set_new(f, "reason", json_string(reason));
    }
    svc_log("info", "job_finished", f);
    pthread_mutex_lock(&p->mu);
    wk->job_id[0] = '\0';
    pthread_mutex_unlock(&p->mu);
    atomic_fetch_sub(&p->busy, 1u);
}

/* The final state from the pipeline's outcome. *finish false: leave the job running for
 * the drain to requeue. */
static job_state decide(svc_worker *wk, bo_status st, const char *fail_reason, const char **reason,
                        bool *finish) {
    *finish = true;
    *reason = NULL;
    if (wk->lease_lost) {
        *finish = false; /* whatever the pipeline did: the job is another daemon's now */
        return JOB_STATE_QUEUED;
    }
    if (st == BO_OK) {
        return JOB_STATE_SUCCEEDED;
    }
    if (st == BO_ERR_CANCELLED && atomic_load(&wk->cancel)) {
        return JOB_STATE_CANCELED;
    }
    if (st == BO_ERR_CANCELLED && atomic_load(&wk->pool->stopping)) {
        *finish = false;
        return JOB_STATE_QUEUED;
    }
    *reason = fail_reason ? fail_reason : "internal";
    return JOB_STATE_FAILED;
}

void svc_worker__run(svc_worker *wk, const job_record *rec) {
    const svc_worker_env *env = &wk->pool->env;
    double t0 = svc_mono_seconds();
    begin(wk, rec);
    job_spec spec;
    char scene_path[4096] = "", out_dir[4096] = "";
    bo_error err;
    bo_error_clear(&err);
    job_pipeline_result res;
    job_pipeline_result_init(&res);
    bo_status st =
        prepare(wk, rec, &spec, scene_path, sizeof scene_path, out_dir, sizeof out_dir, &err);
    const char *fail_reason = st == BO_ERR_NOT_FOUND ? "scene_missing" : "invalid_spec";
    if (st == BO_OK) {
        job_pipeline_input in = {.spec = &spec,
                                 .scene_path = scene_path,
                                 .confined = true, /* scenes come from users */
                                 .out_dir = out_dir,
                                 .limits = env->limits,
                                 .povray = env->povray};
        job_pipeline_hooks hooks = {
            .user = wk, .phase = hook_phase, .sample = hook_sample, .cancel = hook_cancel};
        st = job_pipeline_run(&in, &hooks, &res, &err);
        fail_reason = res.fail_reason;
        /* Still ours? The last phase may have run past a lease lost meanwhile; error.json
         * and the records below are written only by the lease's holder. */
        if (!wk->lease_lost) {
            check_lease(wk, svc_mono_ms());
        }
    }
    const char *reason = NULL;
    bool finish = true;
    job_state final = decide(wk, st, fail_reason, &reason, &finish);
    /* The pipeline's artifacts (written whole before it returned) and error.json. */
    job_artifact_record *arts = calloc(res.n_artifacts + 1, sizeof *arts);
    size_t n_arts = 0;
    for (size_t i = 0; arts != NULL && i < res.n_artifacts; i++) {
        const job_pipeline_artifact *a = &res.artifacts[i];
        arts[n_arts++] = (job_artifact_record){
            .name = a->name, .path = a->path, .bytes = a->bytes, .sha256 = a->sha256};
    }
    char error_path[4096], error_sha[65];
    if (final == JOB_STATE_FAILED) {
        svc_scene_error_relativize(&err, scene_path);
        if (write_error_artifact(wk, out_dir, reason, st, &err, error_path, error_sha,
                                 arts ? &arts[n_arts] : &(job_artifact_record){0})) {
            n_arts += arts ? 1u : 0u;
        }
    }
    if (arts == NULL && res.n_artifacts > 0) {
        svc_log("error", "artifacts_not_recorded",
                json_pack("{s:s, s:s}", "job_id", rec->id, "error", "out of memory"));
    }
    bool finished = record_and_finish(wk, rec->id, finish, final, reason, arts, n_arts);
    free(arts);
    job_pipeline_result_release(&res);
    end(wk, rec->id, final, reason, finished, svc_mono_seconds() - t0);
}
