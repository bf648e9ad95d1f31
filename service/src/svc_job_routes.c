/* GET and DELETE /v1/jobs/{id}, the report and the artifacts. */
#include "svc_files.h"
#include "svc_internal.h"
#include "svc_log.h"
#include "svc_problem.h"
#include "svc_retention.h"

#include "jobs/job_store_retention.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define WAIT_MAX_SECONDS 30

/* Reads the job of the route; on failure answers 404 (or the store's error) itself. */
static bool load_job(svc_request *req, job_store *store, job_record **rec,
                     enum MHD_Result *answered) {
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job_store_get(store, req->route.job_id, rec, &err);
    if (st == BO_OK) {
        return true;
    }
    *answered = st == BO_ERR_NOT_FOUND
                    ? svc_respond_problem(req, 404, "not-found", "no job with this id", NULL)
                    : svc_respond_error(req, st, &err);
    return false;
}

/* Reads the version and state of the route's job; on failure answers itself. */
static bool load_version(svc_request *req, job_store *store, int64_t *version, job_state *state,
                         enum MHD_Result *answered) {
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job_store_get_version(store, req->route.job_id, version, state, &err);
    if (st == BO_OK) {
        return true;
    }
    *answered = st == BO_ERR_NOT_FOUND
                    ? svc_respond_problem(req, 404, "not-found", "no job with this id", NULL)
                    : svc_respond_error(req, st, &err);
    return false;
}

/* A running job's resource changes with time (eta_seconds); any other one only with its
 * version. */
static bool cacheable(job_state state) {
    return state != JOB_STATE_RUNNING && state != JOB_STATE_CANCEL_REQUESTED;
}

/* 200 with the resource (rendered once per version, then from the cache), or 304 when
 * If-None-Match names the stored version. */
static enum MHD_Result respond_job(svc_request *req, job_store *store, int64_t version,
                                   job_state state) {
    svc_server *srv = req->srv;
    bool not_modified = svc_etag_matches(svc_header(req, MHD_HTTP_HEADER_IF_NONE_MATCH), version);
    struct MHD_Response *resp = NULL;
    if (not_modified) {
        resp = MHD_create_response_from_buffer(0, NULL, MHD_RESPMEM_PERSISTENT);
    } else {
        char *text = NULL;
        size_t n = 0;
        if (!svc_job_cache_get(srv->job_cache, req->route.job_id, version, &text, &n)) {
            job_record *rec = NULL;
            enum MHD_Result r = MHD_NO;
            if (!load_job(req, store, &rec, &r)) {
                return r;
            }
            /* The record read now may be newer than the version read before: the body,
             * the ETag and Retry-After all follow the record. */
            version = rec->version;
            state = rec->state;
            text = svc_json_text(svc_job_json(store, srv->events, rec), &n);
            if (text != NULL && cacheable(state)) {
                svc_job_cache_put(srv->job_cache, rec->id, version, text, n);
            }
            job_record_free(rec);
        }
        resp = svc_response_json_text(text, n);
    }
    if (resp != NULL) {
        char etag[32];
        (void)snprintf(etag, sizeof etag, "\"%lld\"", (long long)version);
        (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_ETAG, etag);
        (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL, "no-cache");
        if (!job_state_is_terminal(state)) {
            (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_RETRY_AFTER, "1");
        }
    }
    return svc_respond(req, not_modified ? 304 : 200, resp);
}

/* The first pass of a GET: parses ?wait= and fixes the version to wait away from.
 * False after answering 400. */
static bool start_poll(svc_request *req, int64_t version, enum MHD_Result *answered) {
    req->poll_started = true;
    const char *wait = svc_query_arg(req, "wait");
    uint64_t seconds = 0;
    if (wait != NULL && !svc_parse_uint(wait, 0, WAIT_MAX_SECONDS, &seconds)) {
        *answered = svc_respond_problem(req, 400, "invalid-request", "wait: expected 0..30", NULL);
        return false;
    }
    int64_t v = svc_etag_version(svc_header(req, MHD_HTTP_HEADER_IF_NONE_MATCH));
    req->poll_version = v >= 0 ? v : version;
    req->poll_deadline_ms = svc_mono_ms() + (long long)seconds * 1000;
    return true;
}

/* Reads again at once when a notify raced the read this many times, then lets the
 * waiters' timer tick end the wait. */
#define WAIT_RETRIES 3

enum MHD_Result svc_handle_get_job(svc_request *req) {
    svc_server *srv = req->srv;
    job_store *store = svc_dbpool_acquire(srv->db);
    enum MHD_Result r = MHD_NO;
    for (int tries = 0;; tries++) {
        /* Taken before reading the job: a change after the read moves the sequence, and
         * the suspension below then does not happen (or ends at the next tick). */
        uint64_t seq = svc_waiters_seq(srv->waiters);
        int64_t version = 0;
        job_state state = JOB_STATE_QUEUED;
        if (!load_version(req, store, &version, &state, &r) ||
            (!req->poll_started && !start_poll(req, version, &r))) {
            break;
        }
        bool wait = !job_state_is_terminal(state) && version == req->poll_version &&
                    svc_mono_ms() < req->poll_deadline_ms && !atomic_load(&srv->draining);
        if (wait) {
            long long until = req->poll_deadline_ms;
            if (srv->store_shared && until > svc_mono_ms() + SVC_SHARED_RECHECK_MS) {
                until = svc_mono_ms() + SVC_SHARED_RECHECK_MS; /* another daemon may change it */
            }
            svc_wait w = svc_waiters_suspend(srv->waiters, req->conn, req->route.job_id, until, seq,
                                             tries < WAIT_RETRIES);
            if (w == SVC_WAIT_RACED) {
                continue;
            }
            if (w == SVC_WAIT_SUSPENDED) {
                r = MHD_YES; /* called again when resumed */
                break;
            }
        }
        r = respond_job(req, store, version, state);
        break;
    }
    svc_dbpool_release(srv->db, store);
    return r;
}

/* DELETE ?purge=true: an ended job's files go now (the job row stays). */
static enum MHD_Result purge_job(svc_request *req) {
    svc_server *srv = req->srv;
    job_store *store = svc_dbpool_acquire(srv->db);
    job_state state = JOB_STATE_QUEUED;
    uint64_t freed = 0;
    bo_error err;
    bo_error_clear(&err);
    bo_status st =
        svc_retention_expire_job(store, srv->jobs_root, req->route.job_id, &state, &freed, &err);
    enum MHD_Result r = MHD_NO;
    job_record *rec = NULL;
    if (st == BO_ERR_CONFLICT) {
        char detail[128];
        (void)snprintf(detail, sizeof detail,
                       "the job is %s: cancel it (DELETE without purge) and purge it when it ended",
                       job_state_name(state));
        r = svc_respond_problem(req, 409, "state-conflict", detail, NULL);
    } else if (st == BO_ERR_NOT_FOUND) {
        r = svc_respond_problem(req, 404, "not-found", "no job with this id", NULL);
    } else if (st != BO_OK) {
        r = svc_respond_error(req, st, &err);
    } else if (load_job(req, store, &rec, &r)) {
        svc_log("info", "job_purged",
                json_pack("{s:s, s:I, s:s}", "job_id", req->route.job_id, "bytes_freed",
                          (json_int_t)freed, "request_id", req->id));
        r = svc_respond_json(req, 200, svc_job_json(store, srv->events, rec));
    }
    job_record_free(rec);
    svc_dbpool_release(srv->db, store);
    return r;
}

enum MHD_Result svc_handle_delete_job(svc_request *req) {
    const char *purge = svc_query_arg(req, "purge");
    if (purge != NULL && strcmp(purge, "true") == 0) {
        return purge_job(req);
    }
    if (purge != NULL && strcmp(purge, "false") != 0) {
        return svc_respond_problem(req, 400, "invalid-request", "purge: expected true or false",
                                   NULL);
    }
    svc_server *srv = req->srv;
    job_store *store = svc_dbpool_acquire(srv->db);
    job_state after = JOB_STATE_QUEUED;
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job_store_cancel(store, req->route.job_id, &after, &err);
    enum MHD_Result r = MHD_NO;
    job_record *rec = NULL;
    if (st == BO_ERR_CONFLICT) {
        char detail[96];
        (void)snprintf(detail, sizeof detail, "the job is already %s", job_state_name(after));
        r = svc_respond_problem(req, 409, "state-conflict", detail, NULL);
    } else if (st == BO_ERR_NOT_FOUND) {
        r = svc_respond_problem(req, 404, "not-found", "no job with this id", NULL);
    } else if (st != BO_OK) {
        r = svc_respond_error(req, st, &err);
    } else if (load_job(req, store, &rec, &r)) {
        if (after == JOB_STATE_CANCEL_REQUESTED) {
            (void)svc_workers_cancel(srv->workers, req->route.job_id);
        } else {
            svc_events_state(srv->events, req->route.job_id, after, NULL);
        }
        svc_waiters_notify(srv->waiters, req->route.job_id);
        svc_log("info", "job_cancel",
                json_pack("{s:s, s:s, s:s}", "job_id", req->route.job_id, "state",
                          job_state_name(after), "request_id", req->id));
        r = svc_respond_json(req, after == JOB_STATE_CANCELED ? 200 : 202,
                             svc_job_json(store, req->srv->events, rec));
    }
    job_record_free(rec);
    svc_dbpool_release(srv->db, store);
    return r;
}

static const char *content_type_of(const char *name) {
    const char *dot = strrchr(name, '.');
    if (dot == NULL) {
        return "application/octet-stream";
    }
    if (strcmp(dot, ".exr") == 0) {
        return "image/x-exr";
    }
    if (strcmp(dot, ".png") == 0) {
        return "image/png";
    }
    if (strcmp(dot, ".json") == 0) {
        return "application/json";
    }
    return "application/octet-stream";
}

/* Serves a recorded file from its descriptor (MHD sends it with sendfile). */
static enum MHD_Result serve_file(svc_request *req, const char *path, const char *name) {
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    struct stat st;
    if (fd < 0 || fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        int e = errno;
        if (fd >= 0) {
            close(fd);
        }
        char detail[160];
        (void)snprintf(detail, sizeof detail, "artifact %s is recorded but its file is gone (%s)",
                       name, strerror(e));
        return svc_respond_problem(req, 404, "not-found", detail, NULL);
    }
    struct MHD_Response *resp = MHD_create_response_from_fd64((uint64_t)st.st_size, fd);
    if (resp == NULL) {
        close(fd);
        return MHD_NO;
    }
    (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, content_type_of(name));
    (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL, "no-cache");
    return svc_respond(req, 200, resp);
}

/* 410: retention (or a purge) removed the job's files; the job itself is still there. */
static enum MHD_Result respond_expired(svc_request *req) {
    return svc_respond_problem(req, 410, "artifacts-expired",
                               "the job's files were removed by the retention policy or a purge "
                               "(GET /v1/jobs/{id} still shows the job)",
                               NULL);
}

static enum MHD_Result serve_artifact(svc_request *req, job_store *store, const char *name) {
    job_artifact art;
    memset(&art, 0, sizeof art);
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job_store_get_artifact(store, req->route.job_id, name, &art, &err);
    enum MHD_Result r;
    bool expired = false;
    if (st == BO_ERR_NOT_FOUND &&
        job_store_is_expired(store, req->route.job_id, &expired, NULL) == BO_OK && expired) {
        r = respond_expired(req);
    } else if (st == BO_ERR_NOT_FOUND) {
        r = svc_respond_problem(req, 404, "not-found", "no such artifact for this job", NULL);
    } else if (st != BO_OK) {
        r = svc_respond_error(req, st, &err);
    } else {
        r = serve_file(req, art.path, name);
    }
    job_artifact_clear(&art);
    return r;
}

enum MHD_Result svc_handle_artifact(svc_request *req) {
    svc_server *srv = req->srv;
    job_store *store = svc_dbpool_acquire(srv->db);
    enum MHD_Result r = serve_artifact(req, store, req->route.artifact);
    svc_dbpool_release(srv->db, store);
    return r;
}

/* 409 for a job that ended without a report, with its recorded error. */
static enum MHD_Result respond_no_report(svc_request *req, job_store *store,
                                         const job_record *rec) {
    if (rec->state == JOB_STATE_CANCELED) {
        return svc_respond_problem(req, 409, "job-canceled", "the job was canceled", NULL);
    }
    json_t *job = svc_job_json(store, req->srv->events, rec);
    json_t *error = job ? json_object_get(job, "error") : NULL;
    const char *msg = error ? json_string_value(json_object_get(error, "message")) : NULL;
    bo_error err;
    bo_error_clear(&err);
    bo_error_set(&err, BO_ERR_INTERNAL, "the job failed (%s)%s%s", rec->reason ? rec->reason : "?",
                 msg ? ": " : "", msg ? msg : "");
    struct MHD_Response *resp = NULL;
    json_t *p = svc_problem_new(409, "job-failed", err.message, req->path, req->id);
    json_t *errors = error ? json_object_get(error, "errors") : NULL;
    if (p != NULL && errors != NULL) {
        json_object_set(p, "errors", errors);
    }
    if (p != NULL && rec->reason != NULL) {
        json_object_set_new(p, "reason", json_string(rec->reason));
    }
    json_decref(job);
    resp = svc_response_json(p);
    if (resp != NULL) {
        (void)MHD_del_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, "application/json");
        (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE,
                                      "application/problem+json");
    }
    return svc_respond(req, 409, resp);
}

enum MHD_Result svc_handle_report(svc_request *req) {
    svc_server *srv = req->srv;
    job_store *store = svc_dbpool_acquire(srv->db);
    job_record *rec = NULL;
    enum MHD_Result r = MHD_NO;
    if (load_job(req, store, &rec, &r)) {
        job_artifact art;
        memset(&art, 0, sizeof art);
        if (!job_state_is_terminal(rec->state)) {
            char detail[96];
            (void)snprintf(detail, sizeof detail, "the job is %s; the report comes when it ends",
                           job_state_name(rec->state));
            r = svc_respond_problem(req, 409, "not-finished", detail, NULL);
        } else if (rec->artifacts_expired) {
            r = respond_expired(req);
        } else if (job_store_get_artifact(store, rec->id, "report.json", &art, NULL) == BO_OK) {
            r = serve_file(req, art.path, "report.json");
        } else {
            r = respond_no_report(req, store, rec);
        }
        job_artifact_clear(&art);
    }
    job_record_free(rec);
    svc_dbpool_release(srv->db, store);
    return r;
}
