/* Batches: POST /v1/batches queues one job per spec and writes DATA/batches/<id>.json
 * (names, job ids, thresholds, baseline); GET /v1/batches/{id} shows the jobs' states;
 * GET /v1/batches/{id}/report evaluates the finished batch with batch_eval. The jobs are
 * ordinary jobs: the queue, cancel and recovery treat them like any other. */
#include "svc_batch_rows.h"
#include "svc_files.h"
#include "svc_internal.h"
#include "svc_log.h"

#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define BATCH_MAX_JOBS 200

typedef struct batch_item {
    char name[JOB_BATCH_NAME_SIZE];
    job_spec spec;
    char id[JOB_ID_SIZE];
} batch_item;

static bo_status batch_path(const svc_server *srv, const char *id, char *buf, size_t size,
                            bo_error *err) {
    char file[JOB_ID_SIZE + 8];
    (void)snprintf(file, sizeof file, "%s.json", id);
    return svc_path_join(buf, size, srv->batches_root, file, err);
}

static bo_status new_batch_id(char id[JOB_ID_SIZE], bo_error *err) {
    unsigned char b[JOB_ID_LEN / 2];
    int fd = open("/dev/urandom", O_RDONLY | O_CLOEXEC);
    ssize_t n = fd >= 0 ? read(fd, b, sizeof b) : -1;
    if (fd >= 0) {
        close(fd);
    }
    if (n != (ssize_t)sizeof b) {
        return bo_error_set(err, BO_ERR_IO, "cannot read /dev/urandom for a batch id");
    }
    for (size_t i = 0; i < sizeof b; i++) {
        (void)snprintf(id + 2 * i, 3, "%02x", b[i]);
    }
    return BO_OK;
}

/* One element of "jobs": a spec, or {"name": ..., "spec": {...}}. */
static bool parse_item(svc_server *srv, json_t *el, size_t i, batch_item *it, unsigned *status,
                       const char **slug, bo_error *err) {
    json_t *spec_obj = json_object_get(el, "spec");
    const char *name = json_string_value(json_object_get(el, "name"));
    if (spec_obj == NULL) {
        spec_obj = el;
    }
    char *text = json_is_object(spec_obj) ? json_dumps(spec_obj, JSON_COMPACT) : NULL;
    *status = 422;
    *slug = "invalid-spec";
    bo_status st = text ? job_spec_from_json(text, strlen(text), &it->spec, err)
                        : bo_error_set(err, BO_ERR_INVALID_ARG, "expected a job spec object");
    free(text);
    if (st == BO_OK && !svc_jobs__check_spec(srv, &it->spec, status, slug, err)) {
        st = BO_ERR_INVALID_ARG;
    }
    if (st == BO_OK) {
        (void)snprintf(it->name, sizeof it->name, "%s", name ? name : it->spec.scene);
        st = job_batch_name_check(it->name, err);
    }
    if (st != BO_OK) {
        bo_error_prefix(err, "jobs[%zu]: ", i);
        return false;
    }
    return true;
}

/* Checks the whole body before anything is queued. */
static bool parse_batch(svc_server *srv, json_t *doc, batch_item **items, size_t *n,
                        unsigned *status, const char **slug, bo_error *err) {
    *status = 422;
    *slug = "invalid-spec";
    const char *key;
    json_t *v;
    json_object_foreach(doc, key, v) {
        if (strcmp(key, "jobs") != 0 && strcmp(key, "baseline") != 0 &&
            strcmp(key, "thresholds") != 0) {
            bo_error_set(err, BO_ERR_INVALID_ARG, "%s: unknown member", key);
            return false;
        }
    }
    json_t *jobs = json_object_get(doc, "jobs");
    *n = json_array_size(jobs);
    if (!json_is_array(jobs) || *n == 0 || *n > BATCH_MAX_JOBS) {
        bo_error_set(err, BO_ERR_INVALID_ARG, "jobs: expected an array of 1-%d job specs",
                     BATCH_MAX_JOBS);
        return false;
    }
    job_batch_thresholds th;
    if (svc_batch_thresholds_from_json(json_object_get(doc, "thresholds"), &th, err) != BO_OK) {
        return false;
    }
    json_t *base = json_object_get(doc, "baseline");
    if (base != NULL && !json_is_null(base)) {
        char *text = json_dumps(base, JSON_COMPACT);
        job_batch parsed;
        bo_status st = text ? job_batch_baseline_parse(text, strlen(text), "baseline", &parsed, err)
                            : BO_ERR_NOMEM;
        free(text);
        job_batch_release(&parsed);
        if (st != BO_OK) {
            return false;
        }
    }
    *items = calloc(*n, sizeof **items);
    if (*items == NULL) {
        bo_error_set(err, BO_ERR_NOMEM, "out of memory");
        *status = 503;
        return false;
    }
    for (size_t i = 0; i < *n; i++) {
        if (!parse_item(srv, json_array_get(jobs, i), i, &(*items)[i], status, slug, err)) {
            return false;
        }
        for (size_t k = 0; k < i; k++) {
            if (strcmp((*items)[k].name, (*items)[i].name) == 0) {
                bo_error_set(err, BO_ERR_INVALID_ARG,
                             "jobs[%zu]: the name '%s' is used twice (give \"name\")", i,
                             (*items)[i].name);
                return false;
            }
        }
    }
    return true;
}

/* Queues every item; on a refusal the ones queued are canceled again. */
static bo_status queue_items(svc_server *srv, batch_item *items, size_t n, bo_error *err) {
    job_store *store = svc_dbpool_acquire(srv->db);
    bo_status st = BO_OK;
    size_t done = 0;
    for (; done < n && st == BO_OK; done++) {
        char *canonical = job_spec_to_json(&items[done].spec);
        st = canonical ? job_store_submit(store, canonical, items[done].spec.priority, NULL, NULL,
                                          srv->cfg.max_queue, items[done].id, NULL, err)
                       : bo_error_set(err, BO_ERR_NOMEM, "out of memory");
        free(canonical);
    }
    if (st != BO_OK) {
        for (size_t i = 0; i + 1 < done; i++) {
            (void)job_store_cancel(store, items[i].id, NULL, NULL);
        }
    }
    svc_dbpool_release(srv->db, store);
    return st;
}

static bo_status save_batch(svc_server *srv, const char *id, json_t *doc, const batch_item *items,
                            size_t n, bo_error *err) {
    json_t *jobs = json_array();
    for (size_t i = 0; jobs != NULL && i < n; i++) {
        json_array_append_new(jobs,
                              json_pack("{s:s, s:s}", "name", items[i].name, "id", items[i].id));
    }
    json_t *rec =
        json_pack("{s:s, s:I, s:o, s:O?, s:O?}", "id", id, "created_at", (json_int_t)svc_now_ms(),
                  "jobs", jobs, "thresholds", json_object_get(doc, "thresholds"), "baseline",
                  json_object_get(doc, "baseline"));
    char *text = rec ? json_dumps(rec, JSON_INDENT(1)) : NULL;
    json_decref(rec);
    char path[SVC_FS_PATH_SIZE];
    bo_status st = text ? batch_path(srv, id, path, sizeof path, err)
                        : bo_error_set(err, BO_ERR_NOMEM, "out of memory");
    if (st == BO_OK) {
        st = svc_write_atomic(path, text, strlen(text), err);
    }
    free(text);
    return st;
}

/* The stored batch record, or NULL after answering 404 / the error. */
static json_t *load_batch(svc_request *req, enum MHD_Result *r) {
    char path[SVC_FS_PATH_SIZE];
    char *text = NULL;
    size_t n = 0;
    bo_error err;
    bo_error_clear(&err);
    bo_status st = batch_path(req->srv, req->route.job_id, path, sizeof path, &err);
    if (st == BO_OK) {
        st = svc_read_file(path, 64u << 20, &text, &n, &err);
    }
    json_t *doc = st == BO_OK ? json_loadb(text, n, 0, NULL) : NULL;
    free(text);
    if (doc == NULL) {
        *r = st == BO_ERR_NOT_FOUND
                 ? svc_respond_problem(req, 404, "not-found", "no batch with this id", NULL)
                 : svc_respond_problem(req, 500, "storage-error", "unreadable batch record", NULL);
    }
    return doc;
}

/* Per-job summaries and state counts of a stored batch; *all_done when every job ended. */
static json_t *batch_jobs_json(job_store *store, json_t *doc, bool *all_done, json_t **counts) {
    json_t *out = json_array();
    size_t count[JOB_STATE_COUNT] = {0};
    *all_done = true;
    size_t i;
    json_t *el;
    json_array_foreach(json_object_get(doc, "jobs"), i, el) {
        const char *id = json_string_value(json_object_get(el, "id"));
        job_record *rec = NULL;
        json_t *row = NULL;
        if (id != NULL && job_store_get(store, id, &rec, NULL) == BO_OK) {
            row = svc_job_summary_json(rec);
            count[rec->state]++;
            *all_done = *all_done && job_state_is_terminal(rec->state);
        } else {
            row = json_pack("{s:s?, s:s}", "id", id, "state", "missing");
        }
        if (row != NULL) {
            json_object_set(row, "name", json_object_get(el, "name"));
        }
        job_record_free(rec);
        json_array_append_new(out, row);
    }
    *counts = json_object();
    for (int s = 0; s < JOB_STATE_COUNT; s++) {
        json_object_set_new(*counts, job_state_name((job_state)s),
                            json_integer((json_int_t)count[s]));
    }
    return out;
}

static json_t *batch_resource(job_store *store, json_t *doc, bool *all_done) {
    const char *id = json_string_value(json_object_get(doc, "id"));
    char url[64], report[80];
    (void)snprintf(url, sizeof url, "/v1/batches/%s", id ? id : "?");
    (void)snprintf(report, sizeof report, "/v1/batches/%s/report", id ? id : "?");
    json_t *counts = NULL;
    json_t *jobs = batch_jobs_json(store, doc, all_done, &counts);
    return json_pack("{s:s?, s:s, s:s, s:O?, s:s, s:o, s:o}", "id", id, "url", url, "report",
                     report, "created_at", json_object_get(doc, "created_at"), "state",
                     *all_done ? "finished" : "running", "counts", counts, "jobs", jobs);
}

enum MHD_Result svc_handle_post_batch(svc_request *req) {
    svc_server *srv = req->srv;
    json_error_t jerr;
    json_t *doc = req->json ? json_loadb(req->json, req->json_len, 0, &jerr) : NULL;
    if (!json_is_object(doc)) {
        json_decref(doc);
        return svc_respond_problem(req, 400, "invalid-request", "the body is not a JSON object",
                                   NULL);
    }
    batch_item *items = NULL;
    size_t n = 0;
    unsigned status = 422;
    const char *slug = "invalid-spec";
    char id[JOB_ID_SIZE] = "";
    bo_error err;
    bo_error_clear(&err);
    enum MHD_Result r;
    if (!parse_batch(srv, doc, &items, &n, &status, &slug, &err)) {
        r = svc_respond_problem(req, status, slug, err.message, &err);
    } else if (new_batch_id(id, &err) != BO_OK || queue_items(srv, items, n, &err) != BO_OK) {
        r = err.status == BO_ERR_LIMIT
                ? svc_respond_problem(req, 429, "queue-full", err.message, NULL)
                : svc_respond_error(req, err.status, &err);
    } else if (save_batch(srv, id, doc, items, n, &err) != BO_OK) {
        r = svc_respond_error(req, err.status, &err);
    } else {
        svc_workers_wake(srv->workers);
        svc_log("info", "batch_queued",
                json_pack("{s:s, s:I, s:s}", "batch_id", id, "jobs", (json_int_t)n, "request_id",
                          req->id));
        char path[SVC_FS_PATH_SIZE];
        json_t *stored = NULL;
        if (batch_path(srv, id, path, sizeof path, NULL) == BO_OK) {
            stored = json_load_file(path, 0, NULL);
        }
        job_store *store = svc_dbpool_acquire(srv->db);
        bool done = false;
        struct MHD_Response *resp =
            svc_response_json(stored ? batch_resource(store, stored, &done) : NULL);
        svc_dbpool_release(srv->db, store);
        json_decref(stored);
        char loc[64];
        (void)snprintf(loc, sizeof loc, "/v1/batches/%s", id);
        if (resp != NULL) {
            (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_LOCATION, loc);
        }
        r = svc_respond(req, 202, resp);
    }
    free(items);
    json_decref(doc);
    return r;
}

enum MHD_Result svc_handle_get_batch(svc_request *req) {
    enum MHD_Result r = MHD_NO;
    json_t *doc = load_batch(req, &r);
    if (doc == NULL) {
        return r;
    }
    job_store *store = svc_dbpool_acquire(req->srv->db);
    bool done = false;
    json_t *res = batch_resource(store, doc, &done);
    svc_dbpool_release(req->srv->db, store);
    json_decref(doc);
    struct MHD_Response *resp = svc_response_json(res);
    if (resp != NULL && !done) {
        (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_RETRY_AFTER, "1");
    }
    return svc_respond(req, 200, resp);
}

/* The rows of a finished batch; BO_ERR_CONFLICT while a job still runs. */
static bo_status collect_rows(job_store *store, json_t *doc, job_batch *batch, bo_error *err) {
    size_t i;
    json_t *el;
    json_array_foreach(json_object_get(doc, "jobs"), i, el) {
        const char *id = json_string_value(json_object_get(el, "id"));
        const char *name = json_string_value(json_object_get(el, "name"));
        job_record *rec = NULL;
        bo_status st = job_store_get(store, id ? id : "", &rec, err);
        if (st == BO_OK && !job_state_is_terminal(rec->state)) {
            st = bo_error_set(err, BO_ERR_CONFLICT, "job %s (%s) is %s", rec->id, name ? name : "?",
                              job_state_name(rec->state));
        }
        job_batch_row row;
        if (st == BO_OK) {
            st = svc_batch_row_of_job(store, rec, name ? name : rec->id, &row, err);
        }
        if (st == BO_OK) {
            st = job_batch_add(batch, &row, err);
        }
        job_record_free(rec);
        if (st != BO_OK) {
            return st;
        }
    }
    return BO_OK;
}

static bo_status evaluate(json_t *doc, const job_batch *batch, job_batch_eval *ev, bo_error *err) {
    job_batch_thresholds th;
    bo_status st = svc_batch_thresholds_from_json(json_object_get(doc, "thresholds"), &th, err);
    json_t *base = json_object_get(doc, "baseline");
    bool has_base = base != NULL && !json_is_null(base);
    job_batch baseline;
    job_batch_init(&baseline);
    if (st == BO_OK && has_base) {
        char *text = json_dumps(base, JSON_COMPACT);
        st = text ? job_batch_baseline_parse(text, strlen(text), "baseline", &baseline, err)
                  : bo_error_set(err, BO_ERR_NOMEM, "out of memory");
        free(text);
    }
    if (st == BO_OK) {
        st = job_batch_evaluate(batch, has_base ? &baseline : NULL, &th, ev, err);
    }
    job_batch_release(&baseline);
    return st;
}

/* The report in the asked form: json (default), markdown or junit. */
static enum MHD_Result respond_report(svc_request *req, const job_batch_eval *ev) {
    const char *format = svc_query_arg(req, "format");
    const char *type = "application/json";
    char *text = NULL;
    bo_error err;
    bo_error_clear(&err);
    bo_status st;
    if (format == NULL || strcmp(format, "json") == 0) {
        st = job_batch_report_json(ev, &text, &err);
    } else if (strcmp(format, "markdown") == 0) {
        type = "text/markdown; charset=utf-8";
        st = job_batch_report_markdown(ev, &text, &err);
    } else if (strcmp(format, "junit") == 0) {
        type = "application/xml";
        st = job_batch_report_junit(ev, &text, &err);
    } else {
        return svc_respond_problem(req, 400, "invalid-request",
                                   "format: expected json, markdown or junit", NULL);
    }
    if (st != BO_OK) {
        return svc_respond_error(req, st, &err);
    }
    struct MHD_Response *resp =
        MHD_create_response_from_buffer(strlen(text), text, MHD_RESPMEM_MUST_FREE);
    if (resp == NULL) {
        free(text);
        return MHD_NO;
    }
    (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, type);
    return svc_respond(req, 200, resp);
}

enum MHD_Result svc_handle_batch_report(svc_request *req) {
    enum MHD_Result r = MHD_NO;
    json_t *doc = load_batch(req, &r);
    if (doc == NULL) {
        return r;
    }
    job_batch batch;
    job_batch_init(&batch);
    job_batch_eval ev;
    memset(&ev, 0, sizeof ev);
    bo_error err;
    bo_error_clear(&err);
    job_store *store = svc_dbpool_acquire(req->srv->db);
    bo_status st = collect_rows(store, doc, &batch, &err);
    svc_dbpool_release(req->srv->db, store);
    if (st == BO_OK) {
        st = evaluate(doc, &batch, &ev, &err);
    }
    if (st == BO_ERR_CONFLICT) {
        r = svc_respond_problem(req, 409, "not-finished", err.message, NULL);
    } else if (st != BO_OK) {
        r = svc_respond_error(req, st, &err);
    } else {
        r = respond_report(req, &ev);
    }
    job_batch_eval_release(&ev);
    job_batch_release(&batch);
    json_decref(doc);
    return r;
}
