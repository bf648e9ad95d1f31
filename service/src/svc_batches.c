/* Batches: POST /v1/batches queues one job per spec and the batch record (names,
 * thresholds, baseline) in one store transaction, with Idempotency-Key as for jobs;
 * GET /v1/batches/{id} shows the jobs' states; GET /v1/batches/{id}/report evaluates the
 * finished batch with batch_eval. The jobs are ordinary jobs: the queue, cancel and
 * recovery treat them like any other. Batches of earlier versions were files,
 * DATA/batches/<id>.json; they are still read. */
#include "svc_batch_rows.h"
#include "svc_files.h"
#include "svc_internal.h"
#include "svc_log.h"

#include "jobs/job_store_batch.h"
#include "jobs/sha256.h"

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

/* What the store keeps of a batch besides its jobs: the names, thresholds and baseline. */
static char *record_text(json_t *doc, const batch_item *items, size_t n) {
    json_t *names = json_array();
    for (size_t i = 0; names != NULL && i < n; i++) {
        json_array_append_new(names, json_string(items[i].name));
    }
    json_t *rec = json_pack("{s:o, s:O?, s:O?}", "names", names, "thresholds",
                            json_object_get(doc, "thresholds"), "baseline",
                            json_object_get(doc, "baseline"));
    char *text = rec ? json_dumps(rec, JSON_COMPACT) : NULL;
    json_decref(rec);
    return text;
}

/* Queues the batch: its record and every item, in one transaction. */
static bo_status queue_batch(svc_server *srv, json_t *doc, batch_item *items, size_t n,
                             const char *key, char id[JOB_ID_SIZE], bool *replayed, bo_error *err) {
    job_store_batch_job *jobs = calloc(n, sizeof *jobs);
    char *record = record_text(doc, items, n);
    /* The key's hash covers the request as parsed (members in a fixed order), so a
     * retry with the same content replays however its JSON was spaced. */
    char *canonical = json_dumps(doc, JSON_COMPACT | JSON_SORT_KEYS);
    bo_status st = jobs && record && canonical ? BO_OK
                                               : bo_error_set(err, BO_ERR_NOMEM, "out of memory");
    for (size_t i = 0; st == BO_OK && i < n; i++) {
        jobs[i].spec_json = job_spec_to_json(&items[i].spec);
        jobs[i].priority = items[i].spec.priority;
        if (jobs[i].spec_json == NULL) {
            st = bo_error_set(err, BO_ERR_NOMEM, "out of memory");
        }
    }
    char hash[65];
    if (st == BO_OK) {
        job_sha256_hex(canonical, strlen(canonical), hash);
        job_store *store = svc_dbpool_acquire(srv->db);
        st = job_store_submit_batch(store, record, jobs, n, key, key ? hash : NULL,
                                    srv->cfg.max_queue, id, replayed, err);
        svc_dbpool_release(srv->db, store);
    }
    for (size_t i = 0; jobs != NULL && i < n; i++) {
        memcpy(items[i].id, jobs[i].id, JOB_ID_SIZE);
        free((char *)jobs[i].spec_json);
    }
    free(jobs);
    free(record);
    free(canonical);
    return st;
}

/* The batch document the handlers read: id, created_at, jobs [{name, id}], thresholds,
 * baseline. */
static json_t *batch_doc(const job_batch_record *rec) {
    json_t *stored = json_loads(rec->record_json, 0, NULL);
    json_t *names = json_object_get(stored, "names");
    json_t *jobs = json_array();
    for (size_t i = 0; jobs != NULL && i < rec->n_jobs; i++) {
        json_array_append_new(jobs, json_pack("{s:s?, s:s}", "name",
                                              json_string_value(json_array_get(names, i)), "id",
                                              rec->job_ids[i]));
    }
    json_t *doc = stored ? json_pack("{s:s, s:I, s:o, s:O?, s:O?}", "id", rec->id, "created_at",
                                     (json_int_t)rec->created_at, "jobs", jobs, "thresholds",
                                     json_object_get(stored, "thresholds"), "baseline",
                                     json_object_get(stored, "baseline"))
                         : NULL;
    if (stored == NULL) {
        json_decref(jobs);
    }
    json_decref(stored);
    return doc;
}

/* A batch written by an earlier version: DATA/batches/<id>.json, or NULL (*st says why). */
static json_t *load_legacy_batch(const svc_server *srv, const char *id, bo_status *st) {
    char path[SVC_FS_PATH_SIZE];
    char *text = NULL;
    size_t n = 0;
    *st = batch_path(srv, id, path, sizeof path, NULL);
    if (*st == BO_OK) {
        *st = svc_read_file(path, 64u << 20, &text, &n, NULL);
    }
    json_t *doc = *st == BO_OK ? json_loadb(text, n, 0, NULL) : NULL;
    free(text);
    if (*st == BO_OK && doc == NULL) {
        *st = BO_ERR_PARSE;
    }
    return doc;
}

/* The batch document of id, or NULL (*st: BO_ERR_NOT_FOUND, or what failed; err set). */
static json_t *find_batch(svc_server *srv, const char *id, bo_status *st, bo_error *err) {
    job_batch_record rec;
    job_store *store = svc_dbpool_acquire(srv->db);
    *st = job_store_get_batch(store, id, &rec, err);
    svc_dbpool_release(srv->db, store);
    json_t *doc = NULL;
    if (*st == BO_OK) {
        doc = batch_doc(&rec);
        if (doc == NULL) {
            *st = bo_error_set(err, BO_ERR_NOMEM, "batch %s: cannot read its record", id);
        }
    } else if (*st == BO_ERR_NOT_FOUND) {
        bo_status legacy = BO_OK;
        doc = load_legacy_batch(srv, id, &legacy);
        if (doc != NULL) {
            *st = BO_OK;
        } else if (legacy != BO_ERR_NOT_FOUND) {
            *st = bo_error_set(err, BO_ERR_IO, "batch %s: unreadable batch record", id);
        }
    }
    job_batch_record_clear(&rec);
    return doc;
}

/* The stored batch record, or NULL after answering 404 / the error. */
static json_t *load_batch(svc_request *req, enum MHD_Result *r) {
    bo_error err;
    bo_error_clear(&err);
    bo_status st = BO_OK;
    json_t *doc = find_batch(req->srv, req->route.job_id, &st, &err);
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
    const char *key = svc_header(req, "Idempotency-Key");
    if (key != NULL && !svc_jobs__key_is_valid(key)) {
        return svc_respond_problem(req, 400, "invalid-request",
                                   "Idempotency-Key: expected 1-200 printable ASCII characters",
                                   NULL);
    }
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
    bool replayed = false;
    bo_error err;
    bo_error_clear(&err);
    enum MHD_Result r;
    pthread_rwlock_rdlock(&srv->scene_lock); /* as for one job (svc_jobs.c) */
    bool parsed = parse_batch(srv, doc, &items, &n, &status, &slug, &err);
    bo_status queued = parsed ? queue_batch(srv, doc, items, n, key, id, &replayed, &err) : BO_OK;
    pthread_rwlock_unlock(&srv->scene_lock);
    if (!parsed) {
        r = svc_respond_problem(req, status, slug, err.message, &err);
    } else if (queued != BO_OK) {
        r = err.status == BO_ERR_LIMIT ? svc_respond_problem(req, 429, "queue-full", err.message,
                                                             NULL)
            : err.status == BO_ERR_CONFLICT
                ? svc_respond_problem(req, 422, "idempotency-key-reused",
                                      "this Idempotency-Key was used with another request body",
                                      NULL)
                : svc_respond_error(req, err.status, &err);
    } else {
        if (!replayed) {
            svc_workers_wake(srv->workers);
            svc_log("info", "batch_queued",
                    json_pack("{s:s, s:I, s:s}", "batch_id", id, "jobs", (json_int_t)n,
                              "request_id", req->id));
        }
        bo_status found = BO_OK;
        json_t *stored = find_batch(srv, id, &found, &err);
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
            if (replayed) {
                (void)MHD_add_response_header(resp, "Idempotent-Replayed", "true");
            }
        }
        r = svc_respond(req, replayed ? 200 : 202, resp);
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
