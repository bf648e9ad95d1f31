/* Batch rows from stored jobs. */
#include "svc_batch_rows.h"

#include "svc_files.h"
#include "svc_query.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double num_at(json_t *root, const char *a, const char *b) {
    json_t *v = json_object_get(root, a);
    if (b != NULL) {
        v = json_object_get(v, b);
    }
    double x = json_is_number(v) ? json_number_value(v) : 0.0;
    return isfinite(x) && x >= 0 ? x : 0.0;
}

/* Reads a JSON artifact of the job; NULL when absent or unreadable. */
static json_t *artifact_json(job_store *store, const char *id, const char *name) {
    job_artifact art;
    memset(&art, 0, sizeof art);
    if (job_store_get_artifact(store, id, name, &art, NULL) != BO_OK) {
        return NULL;
    }
    char *text = NULL;
    size_t n = 0;
    json_t *doc = NULL;
    if (svc_read_file(art.path, 64u << 20, &text, &n, NULL) == BO_OK) {
        doc = json_loadb(text, n, 0, NULL);
    }
    free(text);
    job_artifact_clear(&art);
    return doc;
}

static void fill_from_report(job_batch_row *row, json_t *rep) {
    double tri = num_at(rep, "scene", "triangles");
    row->triangles = tri < 4294967295.0 ? (uint32_t)tri : UINT32_MAX;
    json_t *bvh = json_object_get(rep, "bvh");
    row->sah_cost_before = num_at(bvh, "before", "sah_cost");
    row->sah_cost_after = num_at(bvh, "after", "sah_cost");
    row->render_seconds = num_at(rep, "render", "render_seconds");
    row->total_seconds = num_at(rep, "total_seconds", NULL);
    json_t *cmp = json_object_get(rep, "comparison");
    if (json_is_object(cmp)) {
        row->compared = true;
        const char *v = json_string_value(json_object_get(cmp, "verdict"));
        row->pass = v != NULL && strcmp(v, "PASS") == 0;
        row->mean_error = num_at(cmp, "mean_error", NULL);
    }
}

bo_status svc_batch_row_of_job(job_store *store, const job_record *rec, const char *name,
                               job_batch_row *row, bo_error *err) {
    memset(row, 0, sizeof *row);
    if (strlen(name) >= sizeof row->name) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "row name too long");
    }
    svc_copy(row->name, sizeof row->name, name);
    if (rec->owner != NULL) {
        (void)snprintf(row->ran_on, sizeof row->ran_on, "%s", rec->owner);
    }
    if (rec->state == JOB_STATE_SUCCEEDED) {
        json_t *rep = artifact_json(store, rec->id, "report.json");
        if (rep == NULL) {
            return bo_error_set(err, BO_ERR_NOT_FOUND, "job %s: no readable report.json", rec->id);
        }
        fill_from_report(row, rep);
        json_decref(rep);
        return BO_OK;
    }
    row->failed = true;
    const char *reason =
        rec->state == JOB_STATE_CANCELED ? "canceled" : (rec->reason ? rec->reason : "?");
    (void)snprintf(row->fail_reason, sizeof row->fail_reason, "%s", reason);
    json_t *e = artifact_json(store, rec->id, "error.json");
    const char *msg = e ? json_string_value(json_object_get(e, "message")) : NULL;
    (void)snprintf(row->error, sizeof row->error, "%s", msg ? msg : reason);
    json_decref(e);
    return BO_OK;
}

bo_status svc_batch_thresholds_from_json(const json_t *obj, job_batch_thresholds *th,
                                         bo_error *err) {
    job_batch_thresholds_defaults(th);
    if (obj == NULL || json_is_null(obj)) {
        return BO_OK;
    }
    if (!json_is_object(obj)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "thresholds: expected an object");
    }
    struct {
        const char *name;
        double *value;
    } nums[] = {{"cost_fail_pct", &th->cost_fail_pct},
                {"cost_warn_pct", &th->cost_warn_pct},
                {"mean_error_fail", &th->mean_error_fail},
                {"render_warn_pct", &th->render_warn_pct},
                {"render_warn_min_seconds", &th->render_warn_min_seconds}};
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)obj, key, v) {
        bool known = false;
        for (size_t i = 0; i < sizeof nums / sizeof nums[0]; i++) {
            if (strcmp(key, nums[i].name) == 0) {
                if (!json_is_number(v)) {
                    return bo_error_set(err, BO_ERR_INVALID_ARG, "thresholds.%s: expected a number",
                                        key);
                }
                *nums[i].value = json_number_value(v);
                known = true;
            }
        }
        if (strcmp(key, "comparison_fail") == 0) {
            if (!json_is_boolean(v)) {
                return bo_error_set(err, BO_ERR_INVALID_ARG,
                                    "thresholds.comparison_fail: expected true or false");
            }
            th->comparison_fail = json_is_true(v);
            known = true;
        }
        if (!known) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "thresholds.%s: unknown member", key);
        }
    }
    return job_batch_thresholds_check(th, err);
}
