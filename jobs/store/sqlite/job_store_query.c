/* Read-only summaries of the job store: a job's artifacts and the count of jobs per
 * state (for /metrics, without paging through every job). */
#include "job_store_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* One row of SELECT name, path, bytes, sha256, created_at into *a. */
static bo_status read_artifact(sqlite3_stmt *st, job_artifact *a, bo_error *err) {
    memset(a, 0, sizeof *a);
    const char *name = (const char *)sqlite3_column_text(st, 0);
    const char *path = (const char *)sqlite3_column_text(st, 1);
    const char *sha = (const char *)sqlite3_column_text(st, 3);
    size_t n = path ? strlen(path) : 0;
    a->path = malloc(n + 1);
    if (a->path == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for an artifact");
    }
    memcpy(a->path, path ? path : "", n + 1);
    (void)snprintf(a->name, sizeof a->name, "%s", name ? name : "");
    (void)snprintf(a->sha256, sizeof a->sha256, "%s", sha ? sha : "");
    a->bytes = sqlite3_column_int64(st, 2);
    a->created_at = sqlite3_column_int64(st, 4);
    return BO_OK;
}

bo_status job__sq_list_artifacts(job_store *store, const char *id, job_artifact **out,
                                   size_t *n_out, bo_error *err) {
    *out = NULL;
    *n_out = 0;
    bo_status status = job__store_check_id(id, err);
    sqlite3_stmt *st = NULL;
    if (status == BO_OK) {
        /* The job must exist: an unknown id is NOT_FOUND, not an empty list. */
        job_state state;
        status = job__store_state_of(store, id, &state, err);
    }
    if (status == BO_OK) {
        status = job__store_prepare(store,
                                    "SELECT name, path, bytes, sha256, created_at FROM artifacts"
                                    " WHERE job_id = ?1 ORDER BY created_at, name",
                                    &st, err);
    }
    if (status != BO_OK) {
        return status;
    }
    job_artifact *arts = NULL;
    size_t n = 0, cap = 0;
    int rc = sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    while (status == BO_OK && rc == SQLITE_OK && (rc = sqlite3_step(st)) == SQLITE_ROW) {
        if (n == cap) {
            size_t c = cap ? 2 * cap : 8;
            job_artifact *grown = realloc(arts, c * sizeof *grown);
            if (grown == NULL) {
                status = bo_error_set(err, BO_ERR_NOMEM, "job %s: out of memory", id);
                break;
            }
            arts = grown;
            cap = c;
        }
        status = read_artifact(st, &arts[n], err);
        n += status == BO_OK ? 1u : 0u;
        rc = SQLITE_OK;
    }
    if (status == BO_OK && rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "list artifacts");
    }
    job__store_release(store, st);
    if (status != BO_OK) {
        job_artifact_array_free(arts, n);
        return status;
    }
    *out = arts;
    *n_out = n;
    return BO_OK;
}

bo_status job__sq_count_by_state(job_store *store, uint64_t counts[JOB_STATE_COUNT],
                                   bo_error *err) {
    memset(counts, 0, JOB_STATE_COUNT * sizeof counts[0]);
    sqlite3_stmt *st = NULL;
    bo_status status =
        job__store_prepare(store, "SELECT state, count(*) FROM jobs GROUP BY state", &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        job_state s;
        const char *name = (const char *)sqlite3_column_text(st, 0);
        if (job_state_parse(name ? name : "", &s, NULL) == BO_OK) {
            counts[s] = (uint64_t)sqlite3_column_int64(st, 1);
        }
    }
    if (rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "count jobs by state");
    }
    job__store_release(store, st);
    return status;
}

bo_status job__sq_get_version(job_store *store, const char *id, int64_t *version,
                                job_state *state, bo_error *err) {
    *version = 0;
    *state = JOB_STATE_QUEUED;
    bo_status status = job__store_check_id(id, err);
    sqlite3_stmt *st = NULL;
    if (status == BO_OK) {
        status =
            job__store_prepare(store, "SELECT version, state FROM jobs WHERE id = ?1", &st, err);
    }
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_step(st);
    if (rc == SQLITE_ROW) {
        *version = sqlite3_column_int64(st, 0);
        status = job_state_parse((const char *)sqlite3_column_text(st, 1), state, err);
    } else if (rc == SQLITE_DONE) {
        status = bo_error_set(err, BO_ERR_NOT_FOUND, "job %s not found", id);
    } else {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "read job version");
    }
    job__store_release(store, st);
    return status;
}
