/* Events rebuilt from a job's report.json and convergence.json (see the header). The
 * files are the job's own artifacts, written whole (temp, fsync, rename) by the pipeline;
 * one that cannot be read or has an unexpected shape contributes no events rather than
 * failing the request: the state event still comes. */
#include "svc_events_stored.h"

#include "jobs/job_pipeline.h"

#include <math.h>
#include <stdbool.h>
#include <string.h>

json_t *svc_events_state_of(const job_record *rec) {
    return json_pack("{s:s, s:f, s:s, s:o}", "type", "state", "t", 0.0, "state",
                     job_state_name(rec->state), "reason",
                     rec->reason ? json_string(rec->reason) : json_null());
}

static json_t *load_artifact(job_store *store, const char *id, const char *name) {
    job_artifact art;
    memset(&art, 0, sizeof art);
    json_t *j = NULL;
    if (job_store_get_artifact(store, id, name, &art, NULL) == BO_OK && art.path != NULL) {
        j = json_load_file(art.path, JSON_REJECT_DUPLICATES, NULL);
    }
    job_artifact_clear(&art);
    return j;
}

/* JSON has no NaN or infinity: those (and anything not a number) become null. */
static json_t *num_or_null(double x, bool ok) {
    json_t *v = ok && isfinite(x) ? json_real(x) : NULL;
    return v ? v : json_null();
}

static int column_of(json_t *columns, const char *name) {
    size_t i;
    json_t *c;
    json_array_foreach(columns, i, c) {
        const char *s = json_string_value(c);
        if (s != NULL && strcmp(s, name) == 0) {
            return (int)i;
        }
    }
    return -1;
}

static double cell(json_t *point, int col, bool *ok) {
    json_t *v = col >= 0 ? json_array_get(point, (size_t)col) : NULL;
    *ok = json_is_number(v);
    return *ok ? json_number_value(v) : 0.0;
}

static bool append_samples(json_t *arr, json_t *conv, double opt_start) {
    json_t *columns = json_object_get(conv, "columns");
    int c_sec = column_of(columns, "seconds"), c_batch = column_of(columns, "batch");
    int c_cost = column_of(columns, "cost"), c_best = column_of(columns, "best_cost");
    if (c_sec < 0 || c_batch < 0 || c_cost < 0) {
        return true; /* not the shape this build writes: no samples */
    }
    size_t i;
    json_t *pt;
    json_array_foreach(json_object_get(conv, "points"), i, pt) {
        bool ok_s, ok_b, ok_c, ok_best;
        double seconds = cell(pt, c_sec, &ok_s), batch = cell(pt, c_batch, &ok_b);
        double cost = cell(pt, c_cost, &ok_c), best = cell(pt, c_best, &ok_best);
        if (!ok_s || !ok_b || !(batch >= 0 && batch <= 4294967295.0)) {
            continue;
        }
        json_t *ev = json_pack("{s:s, s:o, s:o, s:I, s:o, s:o}", "type", "sample", "t",
                               num_or_null(opt_start + seconds, true), "seconds",
                               num_or_null(seconds, true), "batch", (json_int_t)batch, "cost",
                               num_or_null(cost, ok_c), "best_cost", num_or_null(best, ok_best));
        if (ev == NULL || json_array_append_new(arr, ev) != 0) {
            return false;
        }
    }
    return true;
}

/* Phase events in the report's order, with the samples right after the optimizing
 * phase's event (they happened during it), so that t never goes back. */
static bool append_phases_and_samples(json_t *arr, json_t *report, json_t *conv) {
    size_t i;
    json_t *ph;
    double t = 0.0;
    bool samples_done = conv == NULL;
    json_array_foreach(json_object_get(report, "phases"), i, ph) {
        const char *name = json_string_value(json_object_get(ph, "name"));
        const char *status = json_string_value(json_object_get(ph, "status"));
        json_t *secs = json_object_get(ph, "seconds");
        if (name == NULL || status == NULL || strcmp(status, "run") != 0 || !json_is_number(secs)) {
            continue;
        }
        double progress = job_pipeline_phase_progress(name);
        json_t *ev = json_pack("{s:s, s:o, s:s, s:o}", "type", "phase", "t", num_or_null(t, true),
                               "phase", name, "progress", num_or_null(progress, progress >= 0));
        if (ev == NULL || json_array_append_new(arr, ev) != 0) {
            return false;
        }
        if (!samples_done && strcmp(name, "optimizing") == 0) {
            if (!append_samples(arr, conv, t)) {
                return false;
            }
            samples_done = true;
        }
        t += json_number_value(secs);
    }
    return true; /* samples without an optimizing phase that ran: none to place */
}

json_t *svc_events_from_store(job_store *store, const job_record *rec) {
    json_t *arr = json_array();
    if (arr == NULL) {
        return NULL;
    }
    bool ok = true;
    if (job_state_is_terminal(rec->state)) {
        json_t *report = load_artifact(store, rec->id, "report.json");
        json_t *conv = report ? load_artifact(store, rec->id, "convergence.json") : NULL;
        if (report != NULL) {
            ok = append_phases_and_samples(arr, report, conv);
        }
        json_decref(conv);
        json_decref(report);
    }
    json_t *state = ok ? svc_events_state_of(rec) : NULL;
    if (state == NULL || json_array_append_new(arr, state) != 0) {
        json_decref(arr);
        return NULL;
    }
    return arr;
}
