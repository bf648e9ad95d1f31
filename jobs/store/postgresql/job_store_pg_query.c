/* Read-only queries of the job store on PostgreSQL: listing by sequence number (keyset
 * pagination), a job's artifacts, the count per state and a job's version. */
#include "job_store_pg_internal.h"

#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

bo_status job__pg_list(job_store *store, const job_state *state, size_t limit, int64_t after_seq,
                       job_record **out, size_t *n_out, char next_cursor[JOB_CURSOR_SIZE],
                       bo_error *err) {
    job__pg_params p = {0};
    job__pg_param_i64(&p, after_seq);
    /* One row more than the page: it only says that there is a next page. */
    job__pg_param_i64(&p, (int64_t)limit + 1);
    if (state) {
        job__pg_param_text(&p, job_state_name(*state));
    }
    PGresult *res = NULL;
    bo_status st = job__pg_run(
        store,
        state ? "SELECT " JOB__RECORD_COLS " FROM jobs WHERE state = $3 AND seq > $1"
                " ORDER BY seq LIMIT $2"
              : "SELECT " JOB__RECORD_COLS " FROM jobs WHERE seq > $1 ORDER BY seq LIMIT $2",
        &p, &res, "list jobs", err);
    job_record *recs = NULL;
    size_t n = 0;
    if (st == BO_OK) {
        st = job__pg_read_records(res, &recs, &n, err);
    }
    PQclear(res);
    if (st != BO_OK) {
        return st;
    }
    if (n > limit) {
        job__record_clear(&recs[limit]);
        n = limit;
        (void)snprintf(next_cursor, JOB_CURSOR_SIZE, "%" PRId64, recs[n - 1].seq);
    }
    *out = recs;
    *n_out = n;
    return BO_OK;
}

bo_status job__pg_list_artifacts(job_store *store, const char *id, job_artifact **out,
                                 size_t *n_out, bo_error *err) {
    /* The job must exist: an unknown id is NOT_FOUND, not an empty list. One snapshot for
     * both reads. */
    job_state state;
    PGresult *res = NULL;
    bo_status st = job__pg_begin(store, true, err);
    if (st == BO_OK) {
        st = job__pg_state_of(store, id, false, &state, err);
    }
    if (st == BO_OK) {
        job__pg_params p = {0};
        job__pg_param_text(&p, id);
        st = job__pg_run(store,
                         "SELECT name, path, bytes, sha256, created_at FROM artifacts"
                         " WHERE job_id = $1 ORDER BY created_at, name",
                         &p, &res, "list artifacts", err);
    }
    if (st == BO_OK) {
        st = job__pg_commit(store, err);
    }
    if (st != BO_OK) {
        job__pg_rollback(store);
        PQclear(res);
        return st;
    }
    size_t rows = (size_t)PQntuples(res), n = 0;
    job_artifact *arts = calloc(rows ? rows : 1, sizeof *arts);
    if (arts == NULL) {
        st = bo_error_set(err, BO_ERR_NOMEM, "job %s: out of memory", id);
    }
    for (; st == BO_OK && n < rows; ++n) {
        job_artifact *a = &arts[n];
        bool ok = true;
        a->path = job__pg_dup(res, (int)n, 1, &ok);
        if (!ok || a->path == NULL) {
            st = bo_error_set(err, BO_ERR_NOMEM, "job %s: out of memory", id);
            break;
        }
        (void)snprintf(a->name, sizeof a->name, "%s", PQgetvalue(res, (int)n, 0));
        (void)snprintf(a->sha256, sizeof a->sha256, "%s", PQgetvalue(res, (int)n, 3));
        a->bytes = job__pg_i64(res, (int)n, 2);
        a->created_at = job__pg_i64(res, (int)n, 4);
    }
    PQclear(res);
    if (st != BO_OK) {
        job_artifact_array_free(arts, n);
        return st;
    }
    *out = arts;
    *n_out = n;
    return BO_OK;
}

bo_status job__pg_count_by_state(job_store *store, uint64_t counts[JOB_STATE_COUNT],
                                 bo_error *err) {
    PGresult *res = NULL;
    bo_status st = job__pg_run(store, "SELECT state, count(*) FROM jobs GROUP BY state",
                               &(job__pg_params){0}, &res, "count jobs by state", err);
    for (int i = 0; st == BO_OK && i < PQntuples(res); ++i) {
        job_state s;
        if (job_state_parse(PQgetvalue(res, i, 0), &s, NULL) == BO_OK) {
            counts[s] = (uint64_t)job__pg_i64(res, i, 1);
        }
    }
    PQclear(res);
    return st;
}

bo_status job__pg_get_version(job_store *store, const char *id, int64_t *version, job_state *state,
                              bo_error *err) {
    job__pg_params p = {0};
    job__pg_param_text(&p, id);
    PGresult *res = NULL;
    bo_status st = job__pg_run(store, "SELECT version, state FROM jobs WHERE id = $1", &p, &res,
                               "read job version", err);
    if (st == BO_OK && PQntuples(res) == 0) {
        st = bo_error_set(err, BO_ERR_NOT_FOUND, "job %s not found", id);
    } else if (st == BO_OK) {
        *version = job__pg_i64(res, 0, 0);
        st = job_state_parse(PQgetvalue(res, 0, 1), state, err);
    }
    PQclear(res);
    return st;
}
