/* Batches on PostgreSQL: the batch row and all its jobs in one transaction, under the
 * submit lock like a single submission (sequence numbers in commit order). */
#include "job_store_pg_internal.h"
#include "jobs/job_store_batch.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The batch row with a fresh id; draws another on a collision. */
static bo_status insert_batch(job_store *store, const char *record_json, const char *key,
                              const char *hash, char batch_id[JOB_ID_SIZE], bo_error *err) {
    bo_status st = BO_OK;
    for (int tries = 0; st == BO_OK; ++tries) {
        st = job__store_random_id(batch_id, err);
        if (st != BO_OK) {
            break;
        }
        job__pg_params p = {0};
        job__pg_param_text(&p, batch_id);
        job__pg_param_i64(&p, job__store_now_ms());
        job__pg_param_text(&p, record_json);
        job__pg_param_text(&p, key);
        job__pg_param_text(&p, hash);
        size_t n = 0;
        st = job__pg_exec_count(
            store,
            "INSERT INTO batches (id, seq, created_at, record_json, idempotency_key, body_hash)"
            " VALUES ($1, (SELECT coalesce(max(seq), 0) + 1 FROM batches), $2, $3, $4, $5)"
            " ON CONFLICT (id) DO NOTHING",
            &p, &n, "insert batch", err);
        if (st == BO_OK && n == 1) {
            break;
        }
        if (st == BO_OK && tries >= 4) {
            st = bo_error_set(err, BO_ERR_INTERNAL, "job store: 5 random batch ids in a row taken");
        }
    }
    return st;
}

/* The ids of batch id's jobs in batch order, as a result the caller clears. */
static bo_status batch_job_ids(job_store *store, const char *id, PGresult **res, bo_error *err) {
    job__pg_params p = {0};
    job__pg_param_text(&p, id);
    return job__pg_run(store, "SELECT id FROM jobs WHERE batch_id = $1 ORDER BY batch_pos", &p, res,
                       "read a batch's jobs", err);
}

bo_status job__pg_submit_batch(job_store *store, const char *record_json, job_store_batch_job *jobs,
                               size_t n, const char *key, const char *hash, size_t max_depth,
                               char batch_id[JOB_ID_SIZE], bool *replayed, bo_error *err) {
    bool found = false;
    bo_status st = job__pg_begin(store, false, err);
    if (st == BO_OK) {
        st = job__pg_lock_submit(store, err);
    }
    if (st == BO_OK && key) {
        st = job__pg_key_lookup(store,
                                "SELECT id, body_hash FROM batches WHERE idempotency_key = $1",
                                "batch", key, hash, &found, batch_id, err);
    }
    if (st == BO_OK && found) {
        PGresult *res = NULL;
        st = batch_job_ids(store, batch_id, &res, err);
        for (int i = 0; st == BO_OK && (size_t)i < n && i < PQntuples(res); ++i) {
            (void)snprintf(jobs[i].id, JOB_ID_SIZE, "%s", PQgetvalue(res, i, 0));
        }
        PQclear(res);
    } else if (st == BO_OK) {
        st = job__pg_check_depth(store, max_depth, n, err);
        if (st == BO_OK) {
            st = insert_batch(store, record_json, key, hash, batch_id, err);
        }
        for (size_t i = 0; st == BO_OK && i < n; ++i) {
            st = job__pg_insert_job(store, jobs[i].spec_json, jobs[i].priority, NULL, NULL,
                                    batch_id, (int64_t)i, jobs[i].id, err);
        }
    }
    if (st == BO_OK) {
        st = job__pg_commit(store, err);
    }
    if (st == BO_OK && replayed != NULL) {
        *replayed = found;
    }
    if (st != BO_OK) {
        job__pg_rollback(store);
        for (size_t i = 0; i < n; ++i) {
            jobs[i].id[0] = '\0';
        }
        if (st != BO_ERR_CONFLICT) {
            batch_id[0] = '\0';
        }
    }
    return st;
}

bo_status job__pg_get_batch(job_store *store, const char *id, job_batch_record *out,
                            bo_error *err) {
    /* One snapshot, so that the row and its jobs belong together. */
    PGresult *row = NULL, *ids = NULL;
    bo_status st = job__pg_begin(store, true, err);
    if (st == BO_OK) {
        job__pg_params p = {0};
        job__pg_param_text(&p, id);
        st = job__pg_run(store, "SELECT seq, created_at, record_json FROM batches WHERE id = $1",
                         &p, &row, "read batch", err);
    }
    if (st == BO_OK && PQntuples(row) == 0) {
        st = bo_error_set(err, BO_ERR_NOT_FOUND, "batch %s not found", id);
    }
    if (st == BO_OK) {
        st = batch_job_ids(store, id, &ids, err);
    }
    if (st == BO_OK) {
        st = job__pg_commit(store, err);
    }
    if (st != BO_OK) {
        job__pg_rollback(store);
    }
    if (st == BO_OK) {
        (void)snprintf(out->id, sizeof out->id, "%s", id);
        out->seq = job__pg_i64(row, 0, 0);
        out->created_at = job__pg_i64(row, 0, 1);
        bool ok = true;
        out->record_json = job__pg_dup(row, 0, 2, &ok);
        size_t n = (size_t)PQntuples(ids);
        if (ok && out->record_json && n > 0) {
            out->job_ids = calloc(n, JOB_ID_SIZE);
            ok = out->job_ids != NULL;
        }
        for (size_t i = 0; ok && i < n; ++i) {
            (void)snprintf(out->job_ids[i], JOB_ID_SIZE, "%s", PQgetvalue(ids, (int)i, 0));
        }
        out->n_jobs = ok ? n : 0;
        if (!ok || out->record_json == NULL) {
            st = bo_error_set(err, BO_ERR_NOMEM, "batch %s: out of memory", id);
        }
    }
    PQclear(ids);
    PQclear(row);
    if (st != BO_OK) {
        job_batch_record_clear(out);
    }
    return st;
}
