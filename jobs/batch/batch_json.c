/* The JSON forms of a batch (jobs/batch_eval.h): the baseline written by
 * `bvhopt batch --write-baseline`, the report with verdicts, and the strict reader of
 * either as a baseline. */
#include "batch_internal.h"
#include "jobs/batch_eval.h"
#include "json_put.h"

#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static bool append(json_t *arr, json_t *value) {
    return value != NULL && json_array_append_new(arr, value) == 0;
}

/* A string that may be empty: null when it is. */
static json_t *string_or_null(const char *s) {
    return s[0] ? json_string(s) : json_null();
}

static json_t *row_json(const job_batch_row *row) {
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "name", json_string(row->name));
    ok = ok && job__json_put(j, "status", json_string(row->failed ? "failed" : "ok"));
    ok = ok && job__json_put(j, "fail_reason", string_or_null(row->fail_reason));
    ok = ok && job__json_put(j, "error", string_or_null(row->error));
    ok = ok && job__json_put(j, "triangles", json_integer(row->triangles));
    ok = ok && job__json_put(j, "sah_cost_before", json_real(row->sah_cost_before));
    ok = ok && job__json_put(j, "sah_cost_after", json_real(row->sah_cost_after));
    ok = ok && job__json_put(j, "render_seconds", json_real(row->render_seconds));
    ok = ok && job__json_put(j, "compared", json_boolean(row->compared));
    ok = ok && job__json_put(j, "pass", json_boolean(row->pass));
    ok = ok && job__json_put(j, "mean_error", json_real(row->mean_error));
    ok = ok && job__json_put(j, "total_seconds", json_real(row->total_seconds));
    ok = ok && (row->ran_on[0] == '\0' || job__json_put(j, "ran_on", json_string(row->ran_on)));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

static json_t *document(void) {
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "format", json_string(JOB_BATCH_FORMAT));
    ok = ok && job__json_put(j, "version", json_integer(JOB_BATCH_FORMAT_VERSION));
    ok = ok && job__json_put(j, "scenes", json_array());
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

/* Dumps j (taking it) as indented text plus a newline into *out. */
static bo_status finish(json_t *j, char **out, bo_error *err) {
    char *text = j != NULL ? json_dumps(j, JSON_INDENT(2)) : NULL;
    json_decref(j);
    size_t n = text ? strlen(text) : 0;
    char *res = text ? realloc(text, n + 2) : NULL;
    if (res == NULL) {
        free(text);
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the batch JSON");
    }
    res[n] = '\n';
    res[n + 1] = '\0';
    *out = res;
    return BO_OK;
}

bo_status job_batch_baseline_json(const job_batch *batch, char **out, bo_error *err) {
    *out = NULL;
    json_t *j = document();
    json_t *scenes = json_object_get(j, "scenes");
    bool ok = j != NULL;
    for (size_t k = 0; ok && k < batch->n_rows; ++k) {
        ok = append(scenes, row_json(&batch->rows[k]));
    }
    if (!ok) {
        json_decref(j);
        j = NULL;
    }
    return finish(j, out, err);
}

static json_t *reasons_json(const job_batch_row_eval *r) {
    json_t *arr = json_array();
    bool ok = arr != NULL;
    for (size_t k = 0; ok && k < r->n_reasons; ++k) {
        json_t *o = json_object();
        ok = append(arr, o);
        ok = ok &&
             job__json_put(o, "level", json_string(job_batch_verdict_name(r->reasons[k].level)));
        ok = ok && job__json_put(o, "text", json_string(r->reasons[k].text));
    }
    if (!ok) {
        json_decref(arr);
        return NULL;
    }
    return arr;
}

static json_t *thresholds_json(const job_batch_thresholds *th) {
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "cost_fail_pct", json_real(th->cost_fail_pct));
    ok = ok && job__json_put(j, "cost_warn_pct", json_real(th->cost_warn_pct));
    ok = ok && job__json_put(j, "mean_error_fail", json_real(th->mean_error_fail));
    ok = ok && job__json_put(j, "comparison_fail", json_boolean(th->comparison_fail));
    ok = ok && job__json_put(j, "render_warn_pct", json_real(th->render_warn_pct));
    ok = ok && job__json_put(j, "render_warn_min_seconds", json_real(th->render_warn_min_seconds));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

static json_t *summary_json(const job_batch_eval *ev) {
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "scenes", json_integer((json_int_t)ev->n_rows));
    ok = ok && job__json_put(j, "pass", json_integer((json_int_t)ev->n_pass));
    ok = ok && job__json_put(j, "warn", json_integer((json_int_t)ev->n_warn));
    ok = ok && job__json_put(j, "fail", json_integer((json_int_t)ev->n_fail));
    ok = ok && job__json_put(j, "verdict", json_string(job_batch_verdict_name(ev->overall)));
    ok = ok && job__json_put(j, "baseline", json_boolean(ev->has_baseline));
    ok = ok && job__json_put(j, "total_seconds", json_real(ev->total_seconds));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

bo_status job_batch_report_json(const job_batch_eval *ev, char **out, bo_error *err) {
    *out = NULL;
    json_t *j = document();
    json_t *scenes = json_object_get(j, "scenes");
    json_t *missing = json_array();
    bool ok = j != NULL && job__json_put(j, "missing", missing);
    for (size_t k = 0; ok && k < ev->n_rows; ++k) {
        const job_batch_row_eval *r = &ev->rows[k];
        json_t *o = r->in_batch ? row_json(&r->current) : json_object();
        ok = append(r->in_batch ? scenes : missing, o);
        ok = ok && (r->in_batch || job__json_put(o, "name", json_string(r->name)));
        ok = ok && job__json_put(o, "verdict", json_string(job_batch_verdict_name(r->verdict)));
        ok = ok && job__json_put(o, "reasons", reasons_json(r));
    }
    ok = ok && job__json_put(j, "thresholds", thresholds_json(&ev->thresholds));
    ok = ok && job__json_put(j, "summary", summary_json(ev));
    if (!ok) {
        json_decref(j);
        j = NULL;
    }
    return finish(j, out, err);
}

/* ---- reading a baseline ---- */

static const char *type_text(const json_t *v) {
    switch (json_typeof(v)) {
        case JSON_OBJECT:
            return "an object";
        case JSON_ARRAY:
            return "an array";
        case JSON_STRING:
            return "a string";
        case JSON_INTEGER:
            return "an integer";
        case JSON_REAL:
            return "a number";
        case JSON_TRUE:
        case JSON_FALSE:
            return "a boolean";
        case JSON_NULL:
            return "null";
    }
    return "something else";
}

typedef struct reader {
    const char *name; /* for messages */
    char where[64];   /* "scenes[3]" */
    bo_error *err;
} reader;

static bo_status bad(reader *rd, const char *member, const char *expected, const json_t *got) {
    return bo_error_set(rd->err, BO_ERR_INVALID_ARG, "%s: %s%s%s: expected %s, got %s", rd->name,
                        rd->where, rd->where[0] ? "." : "", member, expected,
                        got ? type_text(got) : "nothing (missing)");
}

static bo_status get_number(reader *rd, const json_t *o, const char *member, double *dst) {
    const json_t *v = json_object_get(o, member);
    double x = json_is_number(v) ? json_number_value(v) : -1.0;
    if (!(isfinite(x) && x >= 0.0)) {
        if (json_is_number(v)) {
            return bo_error_set(rd->err, BO_ERR_INVALID_ARG,
                                "%s: %s.%s: expected a number >= 0, got %g", rd->name, rd->where,
                                member, x);
        }
        return bad(rd, member, "a number >= 0", v);
    }
    *dst = x;
    return BO_OK;
}

static bo_status get_bool(reader *rd, const json_t *o, const char *member, bool *dst) {
    const json_t *v = json_object_get(o, member);
    if (!json_is_boolean(v)) {
        return bad(rd, member, "true or false", v);
    }
    *dst = json_is_true(v);
    return BO_OK;
}

/* An optional string (null or absent = ""), copied clean. */
static bo_status get_text(reader *rd, const json_t *o, const char *member, char *dst, size_t size) {
    const json_t *v = json_object_get(o, member);
    dst[0] = '\0';
    if (v == NULL || json_is_null(v)) {
        return BO_OK;
    }
    if (!json_is_string(v)) {
        return bad(rd, member, "a string or null", v);
    }
    job__batch_copy_clean(dst, size, json_string_value(v));
    return BO_OK;
}

/* Refuses members of o that are not in known (NULL-terminated). */
static bo_status check_members(reader *rd, const json_t *o, const char *const *known,
                               const char *expected) {
    const char *key = NULL;
    const json_t *v = NULL;
    json_object_foreach((json_t *)o, key, v) {
        bool found = false;
        for (const char *const *k = known; *k && !found; ++k) {
            found = strcmp(*k, key) == 0;
        }
        if (!found) {
            char shown[64];
            job__batch_copy_clean(shown, sizeof shown, key);
            return bo_error_set(rd->err, BO_ERR_INVALID_ARG,
                                "%s: %s%s%s: unknown member (expected %s)", rd->name, rd->where,
                                rd->where[0] ? "." : "", shown, expected);
        }
    }
    return BO_OK;
}

static const char *const row_members[] = {
    "name",           "status",         "fail_reason", "error", "triangles",  "sah_cost_before",
    "sah_cost_after", "render_seconds", "compared",    "pass",  "mean_error", "total_seconds",
    "verdict",        "reasons",        "ran_on",      NULL};

static bo_status read_row(reader *rd, const json_t *o, job_batch *out) {
    if (!json_is_object(o)) {
        return bo_error_set(rd->err, BO_ERR_INVALID_ARG, "%s: %s: expected an object, got %s",
                            rd->name, rd->where, type_text(o));
    }
    bo_status st = check_members(rd, o, row_members,
                                 "name, status, fail_reason, error, triangles, sah_cost_before, "
                                 "sah_cost_after, render_seconds, compared, pass, mean_error, "
                                 "total_seconds, verdict, reasons, ran_on");
    if (st != BO_OK) {
        return st;
    }
    job_batch_row row;
    memset(&row, 0, sizeof row);
    const json_t *v = json_object_get(o, "name");
    if (!json_is_string(v)) {
        return bad(rd, "name", "a string", v);
    }
    st = job_batch_name_check(json_string_value(v), rd->err);
    if (st != BO_OK) {
        bo_error_prefix(rd->err, "%s: %s.name: ", rd->name, rd->where);
        return st;
    }
    memcpy(row.name, json_string_value(v), strlen(json_string_value(v)) + 1);
    v = json_object_get(o, "status");
    const char *status = json_string_value(v);
    if (status == NULL || (strcmp(status, "ok") != 0 && strcmp(status, "failed") != 0)) {
        return bad(rd, "status", "\"ok\" or \"failed\"", v);
    }
    row.failed = strcmp(status, "failed") == 0;
    v = json_object_get(o, "triangles");
    if (!json_is_integer(v) || json_integer_value(v) < 0 ||
        json_integer_value(v) > (json_int_t)UINT32_MAX) {
        return bad(rd, "triangles", "an integer in 0..4294967295", v);
    }
    row.triangles = (uint32_t)json_integer_value(v);
    st = get_text(rd, o, "fail_reason", row.fail_reason, sizeof row.fail_reason);
    st = st == BO_OK ? get_text(rd, o, "error", row.error, sizeof row.error) : st;
    st = st == BO_OK ? get_text(rd, o, "ran_on", row.ran_on, sizeof row.ran_on) : st;
    st = st == BO_OK ? get_number(rd, o, "sah_cost_before", &row.sah_cost_before) : st;
    st = st == BO_OK ? get_number(rd, o, "sah_cost_after", &row.sah_cost_after) : st;
    st = st == BO_OK ? get_number(rd, o, "render_seconds", &row.render_seconds) : st;
    st = st == BO_OK ? get_bool(rd, o, "compared", &row.compared) : st;
    st = st == BO_OK ? get_bool(rd, o, "pass", &row.pass) : st;
    st = st == BO_OK ? get_number(rd, o, "mean_error", &row.mean_error) : st;
    st = st == BO_OK ? get_number(rd, o, "total_seconds", &row.total_seconds) : st;
    if (st != BO_OK) {
        return st;
    }
    if (job_batch_find(out, row.name) != NULL) {
        return bo_error_set(rd->err, BO_ERR_INVALID_ARG, "%s: %s.name: scene '%s' appears twice",
                            rd->name, rd->where, row.name);
    }
    st = job_batch_add(out, &row, rd->err);
    if (st != BO_OK) {
        bo_error_prefix(rd->err, "%s: %s: ", rd->name, rd->where);
    }
    return st;
}

static const char *const top_members[] = {"format",     "version", "scenes", "missing",
                                          "thresholds", "summary", NULL};

static bo_status read_document(reader *rd, const json_t *j, job_batch *out) {
    if (!json_is_object(j)) {
        return bo_error_set(rd->err, BO_ERR_INVALID_ARG,
                            "%s: expected a JSON object (a bvhopt batch baseline), got %s",
                            rd->name, type_text(j));
    }
    bo_status st =
        check_members(rd, j, top_members, "format, version, scenes, missing, thresholds, summary");
    if (st != BO_OK) {
        return st;
    }
    const json_t *v = json_object_get(j, "format");
    const char *format = json_string_value(v);
    if (format == NULL || strcmp(format, JOB_BATCH_FORMAT) != 0) {
        return bad(rd, "format", "\"" JOB_BATCH_FORMAT "\"", v);
    }
    v = json_object_get(j, "version");
    if (!json_is_integer(v) || json_integer_value(v) != JOB_BATCH_FORMAT_VERSION) {
        if (json_is_integer(v)) {
            return bo_error_set(rd->err, BO_ERR_INVALID_ARG,
                                "%s: version: expected %d, got %lld (written by another "
                                "bvhopt?)",
                                rd->name, JOB_BATCH_FORMAT_VERSION,
                                (long long)json_integer_value(v));
        }
        return bad(rd, "version", "the integer 1", v);
    }
    const json_t *scenes = json_object_get(j, "scenes");
    if (!json_is_array(scenes)) {
        return bad(rd, "scenes", "an array", scenes);
    }
    for (size_t k = 0; k < json_array_size(scenes); ++k) {
        (void)snprintf(rd->where, sizeof rd->where, "scenes[%zu]", k);
        st = read_row(rd, json_array_get(scenes, k), out);
        if (st != BO_OK) {
            return st;
        }
    }
    return BO_OK;
}

bo_status job_batch_baseline_parse(const char *text, size_t len, const char *name, job_batch *out,
                                   bo_error *err) {
    job_batch_init(out);
    char shown[BO_ERROR_FILE_MAX];
    job__batch_copy_clean(shown, sizeof shown, name ? name : "baseline");
    json_error_t jerr;
    json_t *j = json_loadb(text, len, JSON_REJECT_DUPLICATES, &jerr);
    if (j == NULL) {
        int line = jerr.line > 0 ? jerr.line : 0, col = jerr.column > 0 ? jerr.column : 0;
        return bo_error_set_at(err, BO_ERR_PARSE, shown, (uint32_t)line, (uint32_t)col,
                               "%s:%d:%d: not valid JSON: %s", shown, line, col, jerr.text);
    }
    reader rd = {shown, "", err};
    bo_status st = read_document(&rd, j, out);
    json_decref(j);
    if (st != BO_OK) {
        job_batch_release(out);
    }
    return st;
}
