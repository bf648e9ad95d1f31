/* Batches: one transaction for the batch row and all its jobs. */
#include "jobs/job_store_batch.h"

#include "job_store_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The ids of batch id's jobs, in batch order, into ids[0..cap) (*n: how many there are,
 * which may exceed cap). */
static bo_status batch_job_ids(job_store *store, const char *id, char (*ids)[JOB_ID_SIZE],
                               size_t cap, size_t *n, bo_error *err) {
    *n = 0;
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(
        store, "SELECT id FROM jobs WHERE batch_id = ?1 ORDER BY batch_pos", &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    while (rc == SQLITE_OK && (rc = sqlite3_step(st)) == SQLITE_ROW) {
        if (*n < cap) {
            const char *t = (const char *)sqlite3_column_text(st, 0);
            (void)snprintf(ids[*n], JOB_ID_SIZE, "%s", t ? t : "");
        }
        ++*n;
        rc = SQLITE_OK;
    }
    if (rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "read a batch's jobs");
    }
    job__store_release(store, st);
    return status;
}

/* The batch row with a fresh id; retries a few times on an id collision. */
static bo_status insert_batch(job_store *store, const char *record_json, const char *key,
                              const char *hash, char batch_id[JOB_ID_SIZE], bo_error *err) {
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(
        store,
        "INSERT INTO batches (id, seq, created_at, record_json, idempotency_key, body_hash)"
        " VALUES (?1, (SELECT coalesce(max(seq), 0) + 1 FROM batches), ?2, ?3, ?4, ?5)",
        &st, err);
    for (int tries = 0; status == BO_OK; ++tries) {
        status = job__store_random_id(batch_id, err);
        if (status != BO_OK) {
            break;
        }
        int rc = sqlite3_bind_text(st, 1, batch_id, -1, SQLITE_STATIC);
        rc = rc ? rc : sqlite3_bind_int64(st, 2, job__store_now_ms());
        rc = rc ? rc : sqlite3_bind_text(st, 3, record_json, -1, SQLITE_STATIC);
        rc = rc ? rc : sqlite3_bind_text(st, 4, key, -1, SQLITE_STATIC);
        rc = rc ? rc : sqlite3_bind_text(st, 5, hash, -1, SQLITE_STATIC);
        rc = rc ? rc : sqlite3_step(st);
        if (rc == SQLITE_DONE) {
            break;
        }
        if (rc == SQLITE_CONSTRAINT_UNIQUE && tries < 4) {
            (void)sqlite3_reset(st);
            continue;
        }
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "insert batch");
    }
    job__store_release(store, st);
    return status;
}

bo_status job__sq_submit_batch(job_store *store, const char *record_json,
                               job_store_batch_job *jobs, size_t n, const char *idempotency_key,
                               const char *body_hash, size_t max_queue_depth,
                               char batch_id[JOB_ID_SIZE], bool *replayed, bo_error *err) {
    bo_status st = job__store_begin(store, err);
    bool found = false;
    if (st == BO_OK && idempotency_key) {
        st = job__store_key_lookup(
            store, "SELECT id, body_hash FROM batches WHERE idempotency_key = ?1", "batch",
            idempotency_key, body_hash, &found, batch_id, err);
    }
    if (st == BO_OK && found) {
        size_t stored = 0;
        char(*ids)[JOB_ID_SIZE] = calloc(n, JOB_ID_SIZE);
        st = ids ? batch_job_ids(store, batch_id, ids, n, &stored, err)
                 : bo_error_set(err, BO_ERR_NOMEM, "out of memory");
        for (size_t i = 0; st == BO_OK && i < n && i < stored; ++i) {
            memcpy(jobs[i].id, ids[i], JOB_ID_SIZE);
        }
        free(ids);
    } else if (st == BO_OK) {
        st = job__store_check_depth(store, max_queue_depth, n, err);
        if (st == BO_OK) {
            st = insert_batch(store, record_json, idempotency_key, body_hash, batch_id, err);
        }
        for (size_t i = 0; st == BO_OK && i < n; ++i) {
            st = job__store_insert_job(store, jobs[i].spec_json, jobs[i].priority, NULL, NULL,
                                       batch_id, (int64_t)i, jobs[i].id, err);
        }
    }
    if (st == BO_OK) {
        st = job__store_commit(store, err);
    }
    if (st == BO_OK && replayed != NULL) {
        *replayed = found;
    }
    if (st != BO_OK) {
        job__store_rollback(store);
        for (size_t i = 0; i < n; ++i) {
            jobs[i].id[0] = '\0';
        }
        if (st != BO_ERR_CONFLICT) {
            batch_id[0] = '\0';
        }
    }
    return st;
}

bo_status job__sq_get_batch(job_store *store, const char *id, job_batch_record *out,
                              bo_error *err) {
    memset(out, 0, sizeof *out);
    bo_status status = job__store_check_id(id, err);
    sqlite3_stmt *st = NULL;
    if (status == BO_OK) {
        status = job__store_prepare(
            store, "SELECT seq, created_at, record_json FROM batches WHERE id = ?1", &st, err);
    }
    if (status != BO_OK) {
        return status;
    }
    /* One read transaction, so that the row and its jobs are one snapshot. */
    status = job__store_exec(JOB__SQ(store)->db, "BEGIN", "begin read", err);
    int rc = status == BO_OK ? sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC) : SQLITE_OK;
    if (status == BO_OK && rc == SQLITE_OK) {
        rc = sqlite3_step(st);
    }
    if (status != BO_OK) {
        /* begin failed: err is set */
    } else if (rc == SQLITE_ROW) {
        const char *text = (const char *)sqlite3_column_text(st, 2);
        (void)snprintf(out->id, sizeof out->id, "%s", id);
        out->seq = sqlite3_column_int64(st, 0);
        out->created_at = sqlite3_column_int64(st, 1);
        out->record_json = strdup(text ? text : "");
        if (out->record_json == NULL) {
            status = bo_error_set(err, BO_ERR_NOMEM, "out of memory");
        }
    } else if (rc == SQLITE_DONE) {
        status = bo_error_set(err, BO_ERR_NOT_FOUND, "batch %s not found", id);
    } else {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "read batch");
    }
    job__store_release(store, st);
    size_t n = 0;
    if (status == BO_OK) {
        status = batch_job_ids(store, id, NULL, 0, &n, err);
    }
    if (status == BO_OK && n > 0) {
        out->job_ids = calloc(n, JOB_ID_SIZE);
        status = out->job_ids ? batch_job_ids(store, id, out->job_ids, n, &out->n_jobs, err)
                              : bo_error_set(err, BO_ERR_NOMEM, "out of memory");
        if (status == BO_OK && out->n_jobs > n) {
            out->n_jobs = n; /* cannot happen inside the read transaction */
        }
    }
    (void)job__store_exec(JOB__SQ(store)->db, "COMMIT", "end read", NULL);
    if (status != BO_OK) {
        job_batch_record_clear(out);
    }
    return status;
}
