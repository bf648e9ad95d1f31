/* Retention queries of the job store on PostgreSQL: ended jobs that still hold files, the
 * mark that their files are gone, and whether an uploaded scene is still named by a job. */
#include "job_store_pg_internal.h"
#include "jobs/job_store_retention.h"

#include <stdlib.h>
#include <string.h>

#define ENDED "state IN ('succeeded', 'failed', 'canceled')"

bo_status job__pg_list_expirable(job_store *store, int64_t ended_before, size_t limit,
                                 job_record **out, size_t *n_out, bo_error *err) {
    job__pg_params p = {0};
    job__pg_param_i64(&p, ended_before);
    job__pg_param_i64(&p, (int64_t)limit);
    PGresult *res = NULL;
    /* jobs_ended indexes exactly these rows, by updated_at. */
    bo_status st = job__pg_run(store,
                               "SELECT " JOB__RECORD_COLS " FROM jobs WHERE " ENDED
                               " AND NOT artifacts_expired AND updated_at < $1"
                               " ORDER BY updated_at, seq LIMIT $2",
                               &p, &res, "list expirable jobs", err);
    if (st == BO_OK) {
        st = job__pg_read_records(res, out, n_out, err);
    }
    PQclear(res);
    return st;
}

bo_status job__pg_expire_artifacts(job_store *store, const char *id, job_state *state,
                                   bo_error *err) {
    job_state now = JOB_STATE_QUEUED;
    bo_status st = job__pg_begin(store, false, err);
    if (st == BO_OK) {
        st = job__pg_state_of(store, id, true, &now, err);
    }
    if (st == BO_OK && !job_state_is_terminal(now)) {
        st = bo_error_set(err, BO_ERR_CONFLICT, "job %s is %s: its files are still in use", id,
                          job_state_name(now));
    }
    static const char *const steps[] = {
        "UPDATE jobs SET artifacts_expired = true, version = version + 1"
        " WHERE id = $1 AND NOT artifacts_expired",
        "DELETE FROM artifacts WHERE job_id = $1",
    };
    for (size_t i = 0; st == BO_OK && i < sizeof steps / sizeof steps[0]; ++i) {
        job__pg_params p = {0};
        job__pg_param_text(&p, id);
        st = job__pg_run(store, steps[i], &p, NULL, "expire artifacts", err);
    }
    if (st == BO_OK) {
        st = job__pg_commit(store, err);
    }
    if (st != BO_OK) {
        job__pg_rollback(store);
    }
    if (state != NULL) {
        *state = now;
    }
    return st;
}

/* One boolean of a one-row query bound to text a ($1); BO_ERR_NOT_FOUND without a row. */
static bo_status query_bool(job_store *store, const char *sql, const char *a, bool *out,
                            const char *op, bo_error *err) {
    job__pg_params p = {0};
    job__pg_param_text(&p, a);
    PGresult *res = NULL;
    bo_status st = job__pg_run(store, sql, &p, &res, op, err);
    if (st == BO_OK && PQntuples(res) == 0) {
        st = bo_error_set(err, BO_ERR_NOT_FOUND, "%s: not found", op);
    } else if (st == BO_OK) {
        *out = job__pg_bool(res, 0, 0);
    }
    PQclear(res);
    return st;
}

bo_status job__pg_is_expired(job_store *store, const char *id, bool *expired, bo_error *err) {
    bool v = false;
    bo_status st =
        query_bool(store, "SELECT artifacts_expired FROM jobs WHERE id = $1", id, &v, "job", err);
    *expired = st == BO_OK && v;
    return st;
}

bo_status job__pg_scene_in_use(job_store *store, const char *scene, bool *in_use, bo_error *err) {
    bool v = false;
    /* spec_json is TEXT (stored as given); ->> is NULL for a spec without a scene. */
    bo_status st = query_bool(store,
                              "SELECT EXISTS (SELECT 1 FROM jobs WHERE NOT artifacts_expired"
                              " AND spec_json::jsonb ->> 'scene' = $1)",
                              scene, &v, "scene in use", err);
    *in_use = st == BO_OK && v;
    return st;
}
