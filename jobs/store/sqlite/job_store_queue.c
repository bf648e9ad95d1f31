/* The job store's state transitions (claim, progress, finish, cancel, recovery, drain),
 * listing with keyset pagination, and artifact records. */
#include "job_store_internal.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LIST_LIMIT_MAX 1000

bo_status job__sq_claim(job_store *store, job_record **out, bo_error *err) {
    *out = NULL;
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(
        store,
        "UPDATE jobs SET state = 'running', updated_at = ?1, version = version + 1,"
        " phase = NULL, progress = 0, owner = ?2, lease_until = ?1 + ?3"
        " WHERE rowid = (SELECT rowid FROM jobs WHERE state = 'queued'"
        "  ORDER BY priority DESC, seq LIMIT 1)"
        " RETURNING " JOB__RECORD_COLS,
        &st, err);
    if (status != BO_OK) {
        return status;
    }
    job_record *rec = malloc(sizeof *rec);
    bool have = false;
    int rc = rec ? sqlite3_bind_int64(st, 1, job__store_now_ms()) : SQLITE_NOMEM;
    rc = rc ? rc : sqlite3_bind_text(st, 2, store->owner, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_int64(st, 3, store->opts.lease_ms);
    if (rc == SQLITE_OK) {
        rc = sqlite3_step(st);
    }
    if (rc == SQLITE_ROW) {
        status = job__store_read_record(st, rec, err);
        have = status == BO_OK;
        rc = sqlite3_step(st); /* run the statement to completion, so it commits here */
    }
    if (status == BO_OK && rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "claim job");
    } else if (status == BO_OK && !have) {
        status = bo_error_set(err, BO_ERR_NOT_FOUND, "no job is queued");
    }
    job__store_release(store, st);
    if (status != BO_OK) {
        if (have) {
            job__record_clear(rec);
        }
        free(rec);
        return status;
    }
    *out = rec;
    return BO_OK;
}

/* Binds what the statement has of ?1 = now, ?2 = this owner, ?3 = this node's owner
 * prefix, ?4 = the lease in ms; steps to completion and adds the number of changed rows
 * to *n (may be NULL). */
static bo_status exec_count(job_store *store, const char *sql, size_t *n, bo_error *err) {
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(store, sql, &st, err);
    if (status != BO_OK) {
        return status;
    }
    int np = sqlite3_bind_parameter_count(st);
    int rc = np >= 1 ? sqlite3_bind_int64(st, 1, job__store_now_ms()) : SQLITE_OK;
    if (rc == SQLITE_OK && np >= 2) {
        rc = sqlite3_bind_text(st, 2, store->owner, -1, SQLITE_STATIC);
    }
    if (rc == SQLITE_OK && np >= 3) {
        rc = sqlite3_bind_text(st, 3, store->owner_prefix, -1, SQLITE_STATIC);
    }
    if (rc == SQLITE_OK && np >= 4) {
        rc = sqlite3_bind_int64(st, 4, store->opts.lease_ms);
    }
    if (rc == SQLITE_OK) {
        rc = sqlite3_step(st);
    }
    if (rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "update jobs");
    } else if (n) {
        *n += (size_t)sqlite3_changes(JOB__SQ(store)->db);
    }
    job__store_release(store, st);
    return status;
}

/* Binds ?1 = id, ?2 = now, ?3 = text3, ?4 = this owner and ?5 = the attempt this
 * connection claimed id at (those the statement has) and steps to completion. */
static bo_status exec_on_job(job_store *store, const char *sql, const char *id, const char *text3,
                             bo_error *err) {
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(store, sql, &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_int64(st, 2, job__store_now_ms());
    if (rc == SQLITE_OK && sqlite3_bind_parameter_count(st) >= 3) {
        rc = sqlite3_bind_text(st, 3, text3, -1, SQLITE_STATIC);
    }
    if (rc == SQLITE_OK && sqlite3_bind_parameter_count(st) >= 4) {
        rc = sqlite3_bind_text(st, 4, store->owner, -1, SQLITE_STATIC);
    }
    if (rc == SQLITE_OK && sqlite3_bind_parameter_count(st) >= 5) {
        rc = sqlite3_bind_int(st, 5, job__store_claimed_attempt(store, id));
    }
    rc = rc ? rc : sqlite3_step(st);
    if (rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "update job");
    }
    job__store_release(store, st);
    return status;
}

static bool is_active(job_state s) {
    return s == JOB_STATE_RUNNING || s == JOB_STATE_CANCEL_REQUESTED;
}

/* BO_ERR_CONFLICT for a job that is not (or no longer) running under this owner's lease,
 * saying which it is; BO_ERR_NOT_FOUND when it is not stored. */
static bo_status lease_lost(job_store *store, const char *id, const char *what, bo_error *err) {
    job_state now;
    bo_status status = job__store_state_of(store, id, &now, err);
    if (status != BO_OK) {
        return status;
    }
    if (is_active(now)) {
        return bo_error_set(err, BO_ERR_CONFLICT,
                            "job %s is %s under another owner's lease (%s is %s): %s", id,
                            job_state_name(now), "this owner", store->owner, what);
    }
    return bo_error_set(err, BO_ERR_CONFLICT, "job %s is %s: %s", id, job_state_name(now), what);
}

bo_status job__sq_set_progress(job_store *store, const char *id, const char *phase,
                               double progress, bo_error *err) {
    bo_status status = BO_OK;
    sqlite3_stmt *st = NULL;
    status = job__store_prepare(store,
                                "UPDATE jobs SET phase = ?2, progress = ?3, updated_at = ?4,"
                                " version = version + 1, lease_until = ?4 + ?6 WHERE id = ?1"
                                " AND state IN ('running', 'cancel_requested') AND owner = ?5"
                                " AND (?7 = 0 OR attempt = ?7)",
                                &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_text(st, 2, phase, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_double(st, 3, progress);
    rc = rc ? rc : sqlite3_bind_int64(st, 4, job__store_now_ms());
    rc = rc ? rc : sqlite3_bind_text(st, 5, store->owner, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_int64(st, 6, store->opts.lease_ms);
    rc = rc ? rc : sqlite3_bind_int(st, 7, job__store_claimed_attempt(store, id));
    rc = rc ? rc : sqlite3_step(st);
    bool changed = rc == SQLITE_DONE && sqlite3_changes(JOB__SQ(store)->db) > 0;
    if (rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "set progress");
    }
    job__store_release(store, st);
    if (status == BO_OK && !changed) {
        status = lease_lost(store, id, "progress is recorded only by the lease's owner", err);
    }
    return status;
}

bo_status job__sq_heartbeat(job_store *store, const char *id, job_state *state, bo_error *err) {
    sqlite3_stmt *st = NULL;
    /* No version change: a heartbeat is not a change anyone waits for. */
    bo_status status = job__store_prepare(store,
                                          "UPDATE jobs SET lease_until = ?2 + ?4 WHERE id = ?1"
                                          " AND state IN ('running', 'cancel_requested')"
                                          " AND owner = ?3 AND (?5 = 0 OR attempt = ?5)"
                                          " RETURNING state",
                                          &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_int64(st, 2, job__store_now_ms());
    rc = rc ? rc : sqlite3_bind_text(st, 3, store->owner, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_int64(st, 4, store->opts.lease_ms);
    rc = rc ? rc : sqlite3_bind_int(st, 5, job__store_claimed_attempt(store, id));
    rc = rc ? rc : sqlite3_step(st);
    bool renewed = rc == SQLITE_ROW;
    if (renewed) {
        status = job_state_parse((const char *)sqlite3_column_text(st, 0), state, err);
        rc = sqlite3_step(st);
    }
    if (status == BO_OK && rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "heartbeat");
    }
    job__store_release(store, st);
    if (status == BO_OK && !renewed) {
        status = lease_lost(store, id, "the lease is not ours", err);
    }
    return status;
}

bo_status job__sq_renew_leases(job_store *store, size_t *n_renewed, bo_error *err) {
    return exec_count(store,
                      "UPDATE jobs SET lease_until = ?1 + ?4"
                      " WHERE state IN ('running', 'cancel_requested') AND owner = ?2",
                      n_renewed, err);
}

/* The state change of a finish, inside the caller's transaction. */
static bo_status finish_in_txn(job_store *store, const char *id, job_state final,
                               const char *reason, bo_error *err) {
    static const char *const sql[JOB_STATE_COUNT] = {
        [JOB_STATE_SUCCEEDED] = "UPDATE jobs SET state = 'succeeded', reason = ?3,"
                                " progress = 1, updated_at = ?2, version = version + 1,"
                                " lease_until = 0 WHERE id = ?1 AND owner = ?4"
                                " AND (?5 = 0 OR attempt = ?5)",
        [JOB_STATE_FAILED] = "UPDATE jobs SET state = 'failed', reason = ?3, updated_at = ?2,"
                             " version = version + 1, lease_until = 0"
                             " WHERE id = ?1 AND owner = ?4 AND (?5 = 0 OR attempt = ?5)",
        [JOB_STATE_CANCELED] = "UPDATE jobs SET state = 'canceled', reason = ?3,"
                               " updated_at = ?2, version = version + 1, lease_until = 0"
                               " WHERE id = ?1 AND owner = ?4 AND (?5 = 0 OR attempt = ?5)",
    };
    job_state now = JOB_STATE_QUEUED;
    bo_status status = job__store_state_of(store, id, &now, err);
    if (status == BO_OK && !is_active(now)) {
        status = bo_error_set(err, BO_ERR_CONFLICT,
                              "job %s is %s; only a running or cancel_requested job can "
                              "finish",
                              id, job_state_name(now));
    }
    if (status == BO_OK) {
        status = exec_on_job(store, sql[final], id, reason, err);
    }
    if (status == BO_OK && sqlite3_changes(JOB__SQ(store)->db) == 0) {
        status = lease_lost(store, id, "only the lease's owner can finish it", err);
    }
    return status;
}

bo_status job__sq_cancel(job_store *store, const char *id, job_state *out_state, bo_error *err) {
    job_state now = JOB_STATE_QUEUED;
    bo_status status = job__store_begin(store, err);
    if (status == BO_OK) {
        status = job__store_state_of(store, id, &now, err);
    }
    if (status == BO_OK) {
        if (now == JOB_STATE_QUEUED || now == JOB_STATE_RUNNING) {
            status = exec_on_job(store,
                                 "UPDATE jobs SET state = CASE state WHEN 'queued' THEN"
                                 " 'canceled' ELSE 'cancel_requested' END, updated_at = ?2,"
                                 " version = version + 1 WHERE id = ?1",
                                 id, NULL, err);
            now = now == JOB_STATE_QUEUED ? JOB_STATE_CANCELED : JOB_STATE_CANCEL_REQUESTED;
        } else if (job_state_is_terminal(now)) {
            status =
                bo_error_set(err, BO_ERR_CONFLICT, "job %s is already %s", id, job_state_name(now));
        }
    }
    if (status == BO_OK) {
        status = job__store_commit(store, err);
    }
    if (status != BO_OK) {
        job__store_rollback(store);
    }
    if (out_state && (status == BO_OK || status == BO_ERR_CONFLICT)) {
        *out_state = now;
    }
    return status;
}

/* Runs the statements in one transaction; counts[i] (may be NULL) gets statement i's
 * changes. */
static bo_status exec_batch(job_store *store, const char *const *sqls, size_t **counts, size_t n,
                            bo_error *err) {
    bo_status status = job__store_begin(store, err);
    for (size_t i = 0; status == BO_OK && i < n; ++i) {
        status = exec_count(store, sqls[i], counts[i], err);
    }
    if (status == BO_OK) {
        status = job__store_commit(store, err);
    }
    if (status != BO_OK) {
        job__store_rollback(store);
    }
    return status;
}

/* Which running jobs a recovery takes: those whose lease ran out and, at start-up, those
 * an earlier process of this node held (?3 = "NODE/"). */
#define ORPHANED     " AND (lease_until < ?1 OR owner IS NULL OR substr(owner, 1, length(?3)) = ?3)"
#define EXPIRED_ONLY " AND lease_until < ?1"

bo_status job__sq_recover(job_store *store, bool expired_only, size_t *n_requeued,
                          size_t *n_failed, size_t *n_canceled, bo_error *err) {
    static const char *const at_start[] = {
        "UPDATE jobs SET state = 'canceled', updated_at = ?1, version = version + 1,"
        " lease_until = 0 WHERE state = 'cancel_requested'" ORPHANED,
        "UPDATE jobs SET state = 'failed', reason = 'crash', updated_at = ?1,"
        " version = version + 1, lease_until = 0"
        " WHERE state = 'running' AND attempt >= max_attempts" ORPHANED,
        "UPDATE jobs SET state = 'queued', attempt = attempt + 1, phase = NULL, progress = 0,"
        " updated_at = ?1, version = version + 1, owner = NULL, lease_until = 0"
        " WHERE state = 'running'" ORPHANED,
    };
    static const char *const expired[] = {
        "UPDATE jobs SET state = 'canceled', updated_at = ?1, version = version + 1,"
        " lease_until = 0 WHERE state = 'cancel_requested'" EXPIRED_ONLY,
        "UPDATE jobs SET state = 'failed', reason = 'crash', updated_at = ?1,"
        " version = version + 1, lease_until = 0"
        " WHERE state = 'running' AND attempt >= max_attempts" EXPIRED_ONLY,
        "UPDATE jobs SET state = 'queued', attempt = attempt + 1, phase = NULL, progress = 0,"
        " updated_at = ?1, version = version + 1, owner = NULL, lease_until = 0"
        " WHERE state = 'running'" EXPIRED_ONLY,
    };
    size_t *counts[] = {n_canceled, n_failed, n_requeued};
    return exec_batch(store, expired_only ? expired : at_start, counts, 3, err);
}

bo_status job__sq_requeue_running(job_store *store, size_t *n_requeued, bo_error *err) {
    size_t requeued = 0;
    const char *const sqls[] = {
        "UPDATE jobs SET state = 'canceled', updated_at = ?1, version = version + 1,"
        " lease_until = 0 WHERE state = 'cancel_requested' AND owner = ?2",
        "UPDATE jobs SET state = 'queued', phase = NULL, progress = 0, updated_at = ?1,"
        " version = version + 1, owner = NULL, lease_until = 0"
        " WHERE state = 'running' AND owner = ?2",
    };
    size_t *counts[] = {NULL, &requeued};
    bo_status status = exec_batch(store, sqls, counts, 2, err);
    if (status == BO_OK && n_requeued) {
        *n_requeued = requeued;
    }
    return status;
}

bo_status job__sq_list(job_store *store, const job_state *state, size_t limit, int64_t after_seq,
                       job_record **out, size_t *n_out, char next_cursor[JOB_CURSOR_SIZE],
                       bo_error *err) {
    bo_status status = BO_OK;
    sqlite3_stmt *st = NULL;
    if (status == BO_OK) {
        status = job__store_prepare(
            store,
            state ? "SELECT " JOB__RECORD_COLS " FROM jobs WHERE state = ?4 AND seq > ?1"
                    " ORDER BY seq LIMIT ?3"
                  : "SELECT " JOB__RECORD_COLS " FROM jobs WHERE seq > ?1 ORDER BY seq LIMIT ?3",
            &st, err);
    }
    if (status != BO_OK) {
        return status;
    }
    job_record *recs = calloc(limit, sizeof *recs);
    size_t n = 0;
    int rc = recs ? sqlite3_bind_int64(st, 1, after_seq) : SQLITE_NOMEM;
    rc = rc ? rc : sqlite3_bind_int64(st, 3, (sqlite3_int64)limit + 1);
    if (rc == SQLITE_OK && state) {
        rc = sqlite3_bind_text(st, 4, job_state_name(*state), -1, SQLITE_STATIC);
    }
    bool more = false;
    while (rc == SQLITE_OK || rc == SQLITE_ROW) {
        rc = sqlite3_step(st);
        if (rc != SQLITE_ROW) {
            break;
        }
        if (n == limit) {
            more = true; /* the extra row only says there is a next page */
            continue;
        }
        status = job__store_read_record(st, &recs[n], err);
        if (status != BO_OK) {
            break;
        }
        ++n;
    }
    if (status == BO_OK && rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "list jobs");
    }
    job__store_release(store, st);
    if (status != BO_OK) {
        job_record_array_free(recs, n);
        return status;
    }
    if (more) {
        (void)snprintf(next_cursor, JOB_CURSOR_SIZE, "%" PRId64, recs[n - 1].seq);
    }
    *out = recs;
    *n_out = n;
    return BO_OK;
}

/* Inserts or replaces the artifact row (inside the caller's transaction). */
static bo_status artifact_upsert(job_store *store, const char *id, const char *name,
                                 const char *path, int64_t bytes, const char *sha256,
                                 bo_error *err) {
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(
        store,
        "INSERT INTO artifacts (job_id, name, path, bytes, sha256, created_at)"
        " VALUES (?1, ?2, ?3, ?4, ?5, ?6) ON CONFLICT (job_id, name) DO UPDATE SET"
        " path = excluded.path, bytes = excluded.bytes, sha256 = excluded.sha256,"
        " created_at = excluded.created_at",
        &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_text(st, 2, name, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_text(st, 3, path, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_int64(st, 4, bytes);
    rc = rc ? rc : sqlite3_bind_text(st, 5, sha256, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_int64(st, 6, job__store_now_ms());
    rc = rc ? rc : sqlite3_step(st);
    if (rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "record artifact");
    }
    job__store_release(store, st);
    return status;
}

bo_status job__sq_add_artifact(job_store *store, const char *id, const char *name,
                               const char *path, int64_t bytes, const char *sha256,
                               bo_error *err) {
    bo_status status = BO_OK;
    job_state now;
    status = job__store_begin(store, err);
    if (status == BO_OK) {
        status = job__store_state_of(store, id, &now, err);
    }
    if (status == BO_OK) {
        /* From the connection that claimed the job, only while that claim holds. */
        status = exec_on_job(store,
                             "UPDATE jobs SET updated_at = ?2, version = version + 1"
                             " WHERE id = ?1 AND (?5 = 0 OR (attempt = ?5 AND owner = ?4"
                             " AND state IN ('running', 'cancel_requested')))",
                             id, NULL, err);
    }
    if (status == BO_OK && sqlite3_changes(JOB__SQ(store)->db) == 0) {
        status = lease_lost(store, id, "artifacts are recorded only by the lease's owner", err);
    }
    if (status == BO_OK) {
        status = artifact_upsert(store, id, name, path, bytes, sha256, err);
    }
    if (status == BO_OK) {
        status = job__store_commit(store, err);
    }
    if (status != BO_OK) {
        job__store_rollback(store);
    }
    return status;
}

bo_status job__sq_finish_with_artifacts(job_store *store, const char *id, job_state final,
                                        const char *reason, const job_artifact_record *arts,
                                        size_t n_arts, bo_error *err) {
    bo_status status = BO_OK;
    status = job__store_begin(store, err);
    if (status == BO_OK) {
        /* The state check first: nothing is recorded for a job that cannot finish. */
        status = finish_in_txn(store, id, final, reason, err);
    }
    for (size_t i = 0; status == BO_OK && i < n_arts; ++i) {
        const job_artifact_record *a = &arts[i];
        status = artifact_upsert(store, id, a->name, a->path, a->bytes, a->sha256, err);
    }
    if (status == BO_OK) {
        status = job__store_commit(store, err);
    }
    if (status != BO_OK) {
        job__store_rollback(store);
    }
    return status;
}

bo_status job__sq_get_artifact(job_store *store, const char *id, const char *name,
                                 job_artifact *out, bo_error *err) {
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(store,
                                          "SELECT path, bytes, sha256, created_at FROM artifacts"
                                          " WHERE job_id = ?1 AND name = ?2",
                                          &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_text(st, 2, name, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_step(st);
    if (rc == SQLITE_ROW) {
        const char *path = (const char *)sqlite3_column_text(st, 0);
        const char *sha = (const char *)sqlite3_column_text(st, 2);
        size_t n = path ? strlen(path) : 0;
        out->path = malloc(n + 1);
        if (out->path) {
            memcpy(out->path, path ? path : "", n + 1);
            (void)snprintf(out->name, sizeof out->name, "%s", name);
            (void)snprintf(out->sha256, sizeof out->sha256, "%s", sha ? sha : "");
            out->bytes = sqlite3_column_int64(st, 1);
            out->created_at = sqlite3_column_int64(st, 3);
        } else {
            status = bo_error_set(err, BO_ERR_NOMEM, "job %s: out of memory", id);
        }
    } else if (rc == SQLITE_DONE) {
        status = bo_error_set(err, BO_ERR_NOT_FOUND, "job %s has no artifact '%s'", id, name);
    } else {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "read artifact");
    }
    job__store_release(store, st);
    return status;
}
