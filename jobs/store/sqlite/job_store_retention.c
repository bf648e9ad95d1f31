/* Retention queries of the job store. */
#include "jobs/job_store_retention.h"

#include "job_store_internal.h"

#include <stdlib.h>
#include <string.h>

#define ENDED "state IN ('succeeded', 'failed', 'canceled')"

bo_status job__sq_list_expirable(job_store *store, int64_t ended_before, size_t limit,
                                   job_record **out, size_t *n_out, bo_error *err) {
    *out = NULL;
    *n_out = 0;
    sqlite3_stmt *st = NULL;
    /* jobs_ended indexes exactly these rows, by updated_at. */
    bo_status status = job__store_prepare(
        store,
        "SELECT " JOB__RECORD_COLS " FROM jobs WHERE " ENDED " AND artifacts_expired = 0"
        " AND updated_at < ?1 ORDER BY updated_at, seq LIMIT ?2",
        &st, err);
    if (status != BO_OK) {
        return status;
    }
    job_record *recs = calloc(limit, sizeof *recs);
    int rc = recs ? sqlite3_bind_int64(st, 1, ended_before) : SQLITE_NOMEM;
    rc = rc ? rc : sqlite3_bind_int64(st, 2, (sqlite3_int64)limit);
    size_t n = 0;
    while (rc == SQLITE_OK && n < limit && (rc = sqlite3_step(st)) == SQLITE_ROW) {
        status = job__store_read_record(st, &recs[n], err);
        if (status != BO_OK) {
            break;
        }
        ++n;
        rc = SQLITE_OK;
    }
    if (status == BO_OK && rc != SQLITE_DONE && rc != SQLITE_OK) {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "list expirable jobs");
    }
    job__store_release(store, st);
    if (status != BO_OK) {
        job_record_array_free(recs, n);
        return status;
    }
    *out = recs;
    *n_out = n;
    return BO_OK;
}

bo_status job__sq_expire_artifacts(job_store *store, const char *id, job_state *state,
                                     bo_error *err) {
    bo_status status = job__store_check_id(id, err);
    job_state now = JOB_STATE_QUEUED;
    if (status == BO_OK) {
        status = job__store_begin(store, err);
    }
    if (status == BO_OK) {
        status = job__store_state_of(store, id, &now, err);
    }
    if (status == BO_OK && !job_state_is_terminal(now)) {
        status = bo_error_set(err, BO_ERR_CONFLICT, "job %s is %s: its files are still in use", id,
                              job_state_name(now));
    }
    static const char *const steps[] = {
        "UPDATE jobs SET artifacts_expired = 1, version = version + 1"
        " WHERE id = ?1 AND artifacts_expired = 0",
        "DELETE FROM artifacts WHERE job_id = ?1",
    };
    for (size_t i = 0; status == BO_OK && i < sizeof steps / sizeof steps[0]; ++i) {
        sqlite3_stmt *st = NULL;
        status = job__store_prepare(store, steps[i], &st, err);
        int rc = status == BO_OK ? sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC) : SQLITE_OK;
        if (status == BO_OK && (rc != SQLITE_OK || (rc = sqlite3_step(st)) != SQLITE_DONE)) {
            status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "expire artifacts");
        }
        job__store_release(store, st);
    }
    if (status == BO_OK) {
        status = job__store_commit(store, err);
    }
    if (status != BO_OK) {
        job__store_rollback(store);
    }
    if (state != NULL) {
        *state = now;
    }
    return status;
}

/* One integer from a one-row query bound to text a (?1); BO_ERR_NOT_FOUND without a row. */
static bo_status query_int(job_store *store, const char *sql, const char *a, int64_t *out,
                           const char *op, bo_error *err) {
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(store, sql, &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_bind_text(st, 1, a, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_step(st);
    if (rc == SQLITE_ROW) {
        *out = sqlite3_column_int64(st, 0);
    } else if (rc == SQLITE_DONE) {
        status = bo_error_set(err, BO_ERR_NOT_FOUND, "%s: not found", op);
    } else {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, op);
    }
    job__store_release(store, st);
    return status;
}

bo_status job__sq_is_expired(job_store *store, const char *id, bool *expired, bo_error *err) {
    *expired = false;
    int64_t v = 0;
    bo_status status = job__store_check_id(id, err);
    if (status == BO_OK) {
        status = query_int(store, "SELECT artifacts_expired FROM jobs WHERE id = ?1", id, &v,
                           "job", err);
    }
    *expired = status == BO_OK && v != 0;
    return status;
}

bo_status job__sq_scene_in_use(job_store *store, const char *scene, bool *in_use,
                                 bo_error *err) {
    *in_use = false;
    int64_t v = 0;
    bo_status status = query_int(store,
                                 "SELECT EXISTS (SELECT 1 FROM jobs WHERE artifacts_expired = 0"
                                 " AND json_extract(spec_json, '$.scene') = ?1)",
                                 scene, &v, "scene in use", err);
    *in_use = status == BO_OK && v != 0;
    return status;
}
