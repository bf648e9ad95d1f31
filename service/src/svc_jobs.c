/* POST /v1/jobs (JSON spec, or one-shot: a scene body with the settings as query
 * parameters) and GET /v1/jobs (list). */
#include "jobs/job_spec.h"
#include "jobs/sha256.h"
#include "service/svc_status.h"
#include "svc_internal.h"
#include "svc_log.h"
#include "svc_query.h"
#include "svc_scene_path.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define IDEMPOTENCY_KEY_MAX 200

/* Why a submission was refused, before anything was stored. */
typedef struct refusal {
    unsigned status;
    const char *slug;
    bo_error err;
} refusal;

static bool refuse(refusal *r, unsigned status, const char *slug) {
    r->status = status;
    r->slug = slug;
    return false;
}

/* The spec of a JSON body: 400 when it is not JSON, 422 when it is not a valid spec. */
static bool spec_from_body(svc_request *req, job_spec *spec, refusal *r) {
    json_error_t jerr;
    json_t *doc = req->json ? json_loadb(req->json, req->json_len, 0, &jerr) : NULL;
    if (doc == NULL) {
        bo_error_set(&r->err, BO_ERR_INVALID_ARG, "the body is not JSON: %s at line %d column %d",
                     req->json ? jerr.text : "empty body", req->json ? jerr.line : 0,
                     req->json ? jerr.column : 0);
        return refuse(r, 400, "invalid-request");
    }
    json_decref(doc);
    if (job_spec_from_json(req->json, req->json_len, spec, &r->err) != BO_OK) {
        return refuse(r, 422, "invalid-spec");
    }
    return true;
}

typedef struct query_ctx {
    job_spec *spec;
    refusal *r;
    bool failed;
} query_ctx;

static enum MHD_Result on_query_arg(void *cls, enum MHD_ValueKind kind, const char *key,
                                    const char *value) {
    (void)kind;
    query_ctx *q = cls;
    if (q->failed) {
        return MHD_NO;
    }
    if (strcmp(key, "scene") == 0) {
        bo_error_set(&q->r->err, BO_ERR_INVALID_ARG, "scene: the body is the scene");
        q->failed = true;
    } else if (job_spec_set(q->spec, key, value ? value : "", &q->r->err) != BO_OK) {
        q->failed = true;
    }
    return q->failed ? MHD_NO : MHD_YES;
}

/* One-shot: settings from the query, then the body stored as a scene. */
static bool spec_from_oneshot(svc_request *req, job_spec *spec, refusal *r) {
    job_spec_defaults(spec);
    query_ctx q = {spec, r, false};
    (void)MHD_get_connection_values(req->conn, MHD_GET_ARGUMENT_KIND, on_query_arg, &q);
    if (q.failed) {
        return refuse(r, 422, "invalid-spec");
    }
    scene_store_info info;
    memset(&info, 0, sizeof info);
    bo_status st = svc_scene_store_body(req, &info, &r->err);
    if (st == BO_ERR_LIMIT) {
        return refuse(r, 413, "limit-exceeded");
    }
    if (st == BO_ERR_INVALID_ARG || st == BO_ERR_PARSE) {
        return refuse(r, 422, "invalid-scene");
    }
    if (st != BO_OK) {
        svc_http_status h = svc_status_http(st);
        return refuse(r, (unsigned)h.code, h.problem);
    }
    (void)snprintf(spec->scene, sizeof spec->scene, "%s", info.id);
    return true;
}

/* Checks that need the server: pixel cap, the scene exists. */
static bool check_spec(svc_server *srv, const job_spec *spec, refusal *r) {
    uint64_t pixels = (uint64_t)spec->width * spec->height;
    if (srv->cfg.max_pixels != 0 && pixels > srv->cfg.max_pixels) {
        bo_error_set(&r->err, BO_ERR_LIMIT, "render: %ux%u is more than the %llu pixels allowed",
                     spec->width, spec->height, (unsigned long long)srv->cfg.max_pixels);
        return refuse(r, 422, "limit-exceeded");
    }
    char path[SVC_FS_PATH_SIZE];
    bo_status st = svc_scene_resolve(srv->scenes_root, srv->cfg.scenes_dir, spec->scene, path,
                                     sizeof path, &r->err);
    if (st != BO_OK) {
        return refuse(r, 422, "unknown-scene");
    }
    /* The scene is parsed now, as the worker will (confined to its folder), so that a
     * broken one is a 422 here rather than a job that fails a moment later. */
    st = svc_scene_check(srv->scene_checks, path, &r->err);
    if (st == BO_ERR_PARSE) {
        return refuse(r, 422, "invalid-scene");
    }
    if (st != BO_OK) {
        svc_http_status h = svc_status_http(st);
        return refuse(r, (unsigned)h.code, h.problem);
    }
    return true;
}

bool svc_jobs__check_spec(svc_server *srv, const job_spec *spec, unsigned *status,
                          const char **slug, bo_error *err) {
    refusal r;
    memset(&r, 0, sizeof r);
    bo_error_clear(&r.err);
    if (check_spec(srv, spec, &r)) {
        return true;
    }
    *status = r.status;
    *slug = r.slug;
    bo_error_set(err, r.err.status, "%s", r.err.message);
    return false;
}

bool svc_jobs__key_is_valid(const char *key) {
    size_t n = strlen(key);
    if (n == 0 || n > IDEMPOTENCY_KEY_MAX) {
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        if (key[i] < 0x21 || key[i] > 0x7e) {
            return false;
        }
    }
    return true;
}

/* replay: the store found the Idempotency-Key and returned the job it made before. */
static enum MHD_Result respond_submitted(svc_request *req, job_store *store, const char *id,
                                         bool replay) {
    svc_server *srv = req->srv;
    job_record *rec = NULL;
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job_store_get(store, id, &rec, &err);
    if (st != BO_OK) {
        return svc_respond_error(req, st, &err);
    }
    size_t n = 0;
    char *text = svc_json_text(svc_job_json(store, srv->events, rec), &n);
    if (text != NULL && rec->state == JOB_STATE_QUEUED) {
        /* The client's first GET of the job is usually answered from here. */
        svc_job_cache_put(srv->job_cache, rec->id, rec->version, text, n);
    }
    job_record_free(rec);
    struct MHD_Response *resp = svc_response_json_text(text, n);
    if (resp != NULL) {
        char loc[64];
        (void)snprintf(loc, sizeof loc, "/v1/jobs/%s", id);
        (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_LOCATION, loc);
        if (replay) {
            (void)MHD_add_response_header(resp, "Idempotent-Replayed", "true");
        }
    }
    return svc_respond(req, replay ? 200 : 202, resp);
}

static enum MHD_Result submit(svc_request *req, const job_spec *spec, const char *key) {
    svc_server *srv = req->srv;
    char *canonical = job_spec_to_json(spec);
    /* The key's hash: what the request asked for beyond the defaults, so a retry after
     * an upgrade that added a field still replays (job_spec_identity_json). */
    char *identity = key != NULL ? job_spec_identity_json(spec) : NULL;
    if (canonical == NULL || (key != NULL && identity == NULL)) {
        free(canonical);
        free(identity);
        return svc_respond_problem(req, 503, "out-of-memory", "out of memory", NULL);
    }
    char hash[65] = "";
    if (identity != NULL) {
        job_sha256_hex(identity, strlen(identity), hash);
        free(identity);
    }
    char id[JOB_ID_SIZE] = "";
    bo_error err;
    bo_error_clear(&err);
    job_store *store = svc_dbpool_acquire(srv->db);
    bool replay = false;
    bo_status st = job_store_submit(store, canonical, spec->priority, key, key ? hash : NULL,
                                    srv->cfg.max_queue, id, &replay, &err);
    free(canonical);
    enum MHD_Result r;
    if (st == BO_OK) {
        svc_workers_wake(srv->workers);
        svc_log("info", "job_queued", json_pack("{s:s, s:s}", "job_id", id, "request_id", req->id));
        r = respond_submitted(req, store, id, replay);
    } else if (st == BO_ERR_CONFLICT) {
        r = svc_respond_problem(req, 422, "idempotency-key-reused",
                                "this Idempotency-Key was used with another request body", NULL);
    } else if (st == BO_ERR_LIMIT) {
        r = svc_respond_problem(req, 429, "queue-full", err.message, NULL);
    } else {
        r = svc_respond_error(req, st, &err);
    }
    svc_dbpool_release(srv->db, store);
    return r;
}

enum MHD_Result svc_handle_post_job(svc_request *req) {
    const char *key = svc_header(req, "Idempotency-Key");
    if (key != NULL && !svc_jobs__key_is_valid(key)) {
        return svc_respond_problem(req, 400, "invalid-request",
                                   "Idempotency-Key: expected 1-200 printable ASCII characters",
                                   NULL);
    }
    job_spec spec;
    job_spec_defaults(&spec);
    refusal r;
    memset(&r, 0, sizeof r);
    bo_error_clear(&r.err);
    /* From the scene's lookup to the job's insert, retention removes no scene. */
    pthread_rwlock_rdlock(&req->srv->scene_lock);
    bool ok = req->media == SVC_MEDIA_JSON ? spec_from_body(req, &spec, &r)
                                           : spec_from_oneshot(req, &spec, &r);
    if (ok) {
        ok = check_spec(req->srv, &spec, &r);
    }
    enum MHD_Result res = ok ? submit(req, &spec, key)
                             : svc_respond_problem(req, r.status, r.slug, r.err.message, &r.err);
    pthread_rwlock_unlock(&req->srv->scene_lock);
    return res;
}

static enum MHD_Result list_page(svc_request *req, const job_state *state, size_t limit,
                                 const char *cursor) {
    job_store *store = svc_dbpool_acquire(req->srv->db);
    job_record *recs = NULL;
    size_t n = 0;
    char next[JOB_CURSOR_SIZE] = "";
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job_store_list(store, state, limit, cursor, &recs, &n, next, &err);
    svc_dbpool_release(req->srv->db, store);
    if (st == BO_ERR_INVALID_ARG) {
        return svc_respond_problem(req, 400, "invalid-request", err.message, NULL);
    }
    if (st != BO_OK) {
        return svc_respond_error(req, st, &err);
    }
    json_t *jobs = json_array();
    for (size_t i = 0; jobs != NULL && i < n; i++) {
        if (json_array_append_new(jobs, svc_job_summary_json(&recs[i])) != 0) {
            json_decref(jobs);
            jobs = NULL;
        }
    }
    job_record_array_free(recs, n);
    json_t *body = jobs ? json_pack("{s:o, s:o}", "jobs", jobs, "next_cursor",
                                    next[0] ? json_string(next) : json_null())
                        : NULL;
    return svc_respond_json(req, 200, body);
}

enum MHD_Result svc_handle_list_jobs(svc_request *req) {
    const char *state_text = svc_query_arg(req, "state");
    const char *limit_text = svc_query_arg(req, "limit");
    const char *cursor = svc_query_arg(req, "cursor");
    job_state state = JOB_STATE_QUEUED;
    uint64_t limit = 100;
    if (state_text != NULL && job_state_parse(state_text, &state, NULL) != BO_OK) {
        return svc_respond_problem(req, 400, "invalid-request",
                                   "state: expected queued, running, cancel_requested, "
                                   "succeeded, failed or canceled",
                                   NULL);
    }
    if (limit_text != NULL && !svc_parse_uint(limit_text, 1, 1000, &limit)) {
        return svc_respond_problem(req, 400, "invalid-request", "limit: expected 1..1000", NULL);
    }
    return list_page(req, state_text ? &state : NULL, (size_t)limit, cursor);
}
