/* Job resources as JSON: the summary of a list row and the full resource of
 * GET /v1/jobs/{id} (spec, artifacts with urls, the recorded error). */
#include "svc_files.h"
#include "svc_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static json_t *str_or_null(const char *s) {
    json_t *v = s ? json_string(s) : NULL;
    return v ? v : json_null();
}

json_t *svc_job_summary_json(const job_record *rec) {
    char url[64];
    (void)snprintf(url, sizeof url, "/v1/jobs/%s", rec->id);
    json_t *o = json_object();
    if (o == NULL) {
        return NULL;
    }
    int rc = json_object_set_new(o, "id", json_string(rec->id));
    rc |= json_object_set_new(o, "url", json_string(url));
    rc |= json_object_set_new(o, "state", json_string(job_state_name(rec->state)));
    rc |= json_object_set_new(o, "reason", str_or_null(rec->reason));
    rc |= json_object_set_new(o, "phase", str_or_null(rec->phase));
    rc |= json_object_set_new(o, "progress", json_real(rec->progress));
    rc |= json_object_set_new(o, "attempt", json_integer(rec->attempt));
    rc |= json_object_set_new(o, "max_attempts", json_integer(rec->max_attempts));
    rc |= json_object_set_new(o, "priority", json_integer(rec->priority));
    rc |= json_object_set_new(o, "version", json_integer((json_int_t)rec->version));
    rc |= json_object_set_new(o, "created_at", json_integer((json_int_t)rec->created_at));
    rc |= json_object_set_new(o, "updated_at", json_integer((json_int_t)rec->updated_at));
    rc |= json_object_set_new(o, "seq", json_integer((json_int_t)rec->seq));
    rc |= json_object_set_new(o, "batch_id", str_or_null(rec->batch_id));
    rc |= json_object_set_new(o, "artifacts_expired", json_boolean(rec->artifacts_expired));
    /* The daemon holding (or that last held) its claim: "NODE/INSTANCE". */
    rc |= json_object_set_new(o, "ran_on", str_or_null(rec->owner));
    if (rc != 0) {
        json_decref(o);
        return NULL;
    }
    return o;
}

static json_t *artifacts_json(job_store *store, const job_record *rec, char *error_path,
                              size_t error_size) {
    job_artifact *arts = NULL;
    size_t n = 0;
    if (job_store_list_artifacts(store, rec->id, &arts, &n, NULL) != BO_OK) {
        return NULL;
    }
    json_t *arr = json_array();
    for (size_t i = 0; arr != NULL && i < n; i++) {
        const job_artifact *art = &arts[i];
        if (strcmp(art->name, "error.json") == 0 && art->path != NULL) {
            (void)snprintf(error_path, error_size, "%s", art->path);
        }
        char url[128];
        (void)snprintf(url, sizeof url, "/v1/jobs/%s/artifacts/%s", rec->id, art->name);
        json_t *a = json_pack("{s:s, s:s, s:I, s:s}", "name", art->name, "url", url, "bytes",
                              (json_int_t)art->bytes, "sha256", art->sha256);
        if (json_array_append_new(arr, a) != 0) {
            json_decref(arr);
            arr = NULL;
        }
    }
    job_artifact_array_free(arts, n);
    return arr;
}

/* The recorded error.json of a failed job, or NULL. */
static json_t *error_json(const char *path) {
    if (path[0] == '\0') {
        return NULL;
    }
    char *text = NULL;
    size_t n = 0;
    if (svc_read_file(path, 1u << 20, &text, &n, NULL) != BO_OK) {
        return NULL;
    }
    json_t *v = json_loadb(text, n, 0, NULL);
    free(text);
    return v;
}

/* Remaining seconds of a running job, extrapolated from its progress so far; NULL when
 * there is nothing to extrapolate from. */
static json_t *eta_json(svc_events *events, const job_record *rec) {
    double elapsed = 0;
    bool running = rec->state == JOB_STATE_RUNNING || rec->state == JOB_STATE_CANCEL_REQUESTED;
    if (events == NULL || !running || rec->progress < 0.01 || rec->progress > 1 ||
        !svc_events_elapsed(events, rec->id, &elapsed)) {
        return json_null();
    }
    return json_real(elapsed * (1 - rec->progress) / rec->progress);
}

json_t *svc_job_json(job_store *store, svc_events *events, const job_record *rec) {
    json_t *o = svc_job_summary_json(rec);
    if (o == NULL) {
        return NULL;
    }
    (void)json_object_set_new(o, "eta_seconds", eta_json(events, rec));
    json_t *spec = rec->spec_json ? json_loads(rec->spec_json, 0, NULL) : NULL;
    int rc = json_object_set_new(o, "spec", spec ? spec : json_null());
    char error_path[SVC_FS_PATH_SIZE] = "";
    json_t *arts = artifacts_json(store, rec, error_path, sizeof error_path);
    rc |= json_object_set_new(o, "artifacts", arts ? arts : json_array());
    json_t *error = error_json(error_path);
    if (error != NULL) {
        rc |= json_object_set_new(o, "error", error);
    }
    char self[64], report[80], events_url[80];
    (void)snprintf(self, sizeof self, "/v1/jobs/%s", rec->id);
    (void)snprintf(report, sizeof report, "/v1/jobs/%s/report", rec->id);
    (void)snprintf(events_url, sizeof events_url, "/v1/jobs/%s/events", rec->id);
    rc |= json_object_set_new(
        o, "links",
        json_pack("{s:s, s:s, s:s}", "self", self, "report", report, "events", events_url));
    if (rc != 0) {
        json_decref(o);
        return NULL;
    }
    return o;
}
