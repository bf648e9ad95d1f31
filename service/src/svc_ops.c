/* Operational routes: /healthz, /readyz, /metrics, /v1/openapi.yaml. */
#include "jobs/job_pipeline.h"
#include "svc_internal.h"

#include <stdlib.h>
#include <string.h>

enum MHD_Result svc_handle_healthz(svc_request *req) {
    return svc_respond_json(req, 200, json_pack("{s:s}", "status", "ok"));
}

/* One cheap read proves the database answers. */
static bo_status probe_store(svc_server *srv, bo_error *err) {
    job_store *store = svc_dbpool_acquire(srv->db);
    job_record *recs = NULL;
    size_t n = 0;
    char next[JOB_CURSOR_SIZE];
    bo_status st = job_store_list(store, NULL, 1, NULL, &recs, &n, next, err);
    job_record_array_free(recs, n);
    svc_dbpool_release(srv->db, store);
    return st;
}

enum MHD_Result svc_handle_readyz(svc_request *req) {
    svc_server *srv = req->srv;
    if (atomic_load(&srv->draining)) {
        return svc_respond_problem(req, 503, "draining", "the daemon is shutting down", NULL);
    }
    bo_error err;
    bo_error_clear(&err);
    if (probe_store(srv, &err) != BO_OK) {
        struct MHD_Response *resp =
            svc_response_problem(req, 503, "storage-error", err.message, NULL);
        return svc_respond(req, 503, resp);
    }
    return svc_respond_json(req, 200,
                            json_pack("{s:s, s:i, s:s, s:s}", "status", "ready", "workers",
                                      (int)svc_workers_count(srv->workers), "version",
                                      job_pipeline_version_bvhopt(), "openimageio",
                                      job_pipeline_warm_up()));
}

enum MHD_Result svc_handle_metrics(svc_request *req) {
    svc_server *srv = req->srv;
    svc_metrics_snapshot *s = calloc(1, sizeof *s);
    if (s == NULL) {
        return svc_respond_problem(req, 503, "out-of-memory", "out of memory", NULL);
    }
    svc_metrics_snapshot_take(srv->metrics, s);
    bo_error err;
    bo_error_clear(&err);
    job_store *store = svc_dbpool_acquire(srv->db);
    bo_status st = job_store_count_by_state(store, s->jobs, &err);
    svc_dbpool_release(srv->db, store);
    s->workers = svc_workers_count(srv->workers);
    s->workers_busy = svc_workers_busy(srv->workers);
    s->draining = atomic_load(&srv->draining) ? 1 : 0;
    char *text = st == BO_OK ? svc_metrics_render(s) : NULL;
    free(s);
    if (st != BO_OK) {
        return svc_respond_error(req, st, &err);
    }
    if (text == NULL) {
        return svc_respond_problem(req, 503, "out-of-memory", "out of memory", NULL);
    }
    struct MHD_Response *resp =
        MHD_create_response_from_buffer(strlen(text), text, MHD_RESPMEM_MUST_FREE);
    if (resp == NULL) {
        free(text);
        return MHD_NO;
    }
    (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE,
                                  "text/plain; version=0.0.4; charset=utf-8");
    return svc_respond(req, 200, resp);
}

enum MHD_Result svc_handle_openapi(svc_request *req) {
    svc_server *srv = req->srv;
    const char *text = srv->openapi ? srv->openapi : (const char *)svc_openapi_yaml;
    size_t n = srv->openapi ? srv->openapi_len : svc_openapi_yaml_len;
    /* Static or server-owned memory: it outlives every response. */
    struct MHD_Response *resp =
        MHD_create_response_from_buffer(n, (void *)text, MHD_RESPMEM_PERSISTENT);
    if (resp != NULL) {
        (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, "application/yaml");
    }
    return svc_respond(req, 200, resp);
}
