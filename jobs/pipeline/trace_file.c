/* Trace files: CSV by hand, JSON through jansson, both via file_atomic. */
#include "trace_file.h"

#include "file_atomic.h"
#include "json_put.h"

#include <jansson.h>
#include <math.h>
#include <string.h>

static bool ends_with(const char *s, const char *suffix) {
    size_t n = strlen(s), k = strlen(suffix);
    return n > k && strcmp(s + n - k, suffix) == 0 && s[n - k - 1] != '/';
}

bool job__trace_format_from_path(const char *path, job__trace_format *out) {
    if (ends_with(path, ".csv")) {
        *out = JOB_TRACE_CSV;
        return true;
    }
    if (ends_with(path, ".json")) {
        *out = JOB_TRACE_JSON;
        return true;
    }
    return false;
}

/* Costs with 17 digits so that a reader gets the exact doubles back. Write errors are
 * caught once, by the commit's ferror check. */
static void write_csv(FILE *f, const bvh_trace *trace, bool with_collapsed) {
    const bvh_trace_point *p = bvh_trace_points(trace);
    uint32_t n = bvh_trace_count(trace);
    (void)fputs("batch,seconds,cost,best_cost,collapsed_cost,nodes_moved\n", f);
    for (uint32_t i = 0; i < n; ++i) {
        (void)fprintf(f, "%u,%.9f,%.17g,%.17g,", p[i].batch, p[i].seconds, p[i].cost,
                      p[i].best_cost);
        /* Unsampled collapsed costs (NaN) stay empty. */
        if (with_collapsed && !isnan(p[i].collapsed_cost)) {
            (void)fprintf(f, "%.17g", p[i].collapsed_cost);
        }
        (void)fprintf(f, ",%u\n", p[i].nodes_moved);
    }
}

/* NULL when out of memory. */
static json_t *trace_json(const bvh_trace *trace, bool with_collapsed) {
    const bvh_trace_point *p = bvh_trace_points(trace);
    uint32_t n = bvh_trace_count(trace);
    json_t *arr = json_array();
    for (uint32_t i = 0; arr && i < n; ++i) {
        json_t *o = json_object();
        bool ok = o && job__json_put(o, "batch", json_integer(p[i].batch));
        ok = ok && job__json_put(o, "seconds", json_real(p[i].seconds));
        ok = ok && job__json_put(o, "cost", json_real(p[i].cost));
        ok = ok && job__json_put(o, "best_cost", json_real(p[i].best_cost));
        if (with_collapsed) {
            double c = p[i].collapsed_cost;
            ok = ok && job__json_put(o, "collapsed_cost", isnan(c) ? json_null() : json_real(c));
        }
        ok = ok && job__json_put(o, "nodes_moved", json_integer(p[i].nodes_moved));
        if (!ok || json_array_append_new(arr, o) != 0) {
            if (!ok) {
                json_decref(o); /* json_array_append_new releases o itself on failure */
            }
            json_decref(arr);
            return NULL;
        }
    }
    return arr;
}

bo_status job__trace_write_file(const char *path, const bvh_trace *trace, bool with_collapsed,
                                bo_error *err) {
    job__trace_format format;
    if (!job__trace_format_from_path(path, &format)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "trace file '%s' must end in .csv or .json",
                            path);
    }
    json_t *arr = NULL;
    if (format == JOB_TRACE_JSON) {
        arr = trace_json(trace, with_collapsed);
        if (!arr) {
            return bo_error_set(err, BO_ERR_NOMEM, "cannot build the JSON trace for '%s'", path);
        }
    }
    job__file_atomic *f = NULL;
    bo_status st = job__file_atomic_open(path, &f, err);
    if (st != BO_OK) {
        goto done;
    }
    FILE *stream = job__file_atomic_stream(f);
    if (format == JOB_TRACE_CSV) {
        write_csv(stream, trace, with_collapsed);
    } else if (json_dumpf(arr, stream, JSON_INDENT(1)) != 0 || fputc('\n', stream) == EOF) {
        job__file_atomic_abort(f);
        st = bo_error_set(err, BO_ERR_IO, "cannot write '%s.tmp': writing the JSON trace failed",
                          path);
        goto done;
    }
    st = job__file_atomic_commit(f, err);
done:
    json_decref(arr);
    return st;
}
