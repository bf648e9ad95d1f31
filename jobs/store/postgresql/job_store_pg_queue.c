/* The job store's state transitions on PostgreSQL: claim, progress, heartbeats, finish,
 * cancel, recovery and drain, and artifact records. The semantics are SQLite's
 * (sqlite/job_store_queue.c); what differs is how races are settled: SQLite has one writer
 * at a time, here a claim skips rows other connections hold (FOR UPDATE SKIP LOCKED) and a
 * state check locks the row it reads until the transaction ends. */
#include "job_store_pg_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* How often a transaction the server aborted as a deadlock victim is run again. */
#define DEADLOCK_RETRIES 3

bo_status job__pg_claim(job_store *store, job_record **out, bo_error *err) {
    *out = NULL;
    /* One statement, so one transaction: the subquery locks the next queued row, skipping
     * rows another claim has locked (and re-checking, after a wait, that a row is still
     * queued), so two connections never get the same job and neither waits for the other.
     * While every queued row is locked by claims in flight the answer is NOT_FOUND: those
     * claims take them. The outer state test only repeats what the lock guarantees. */
    static const char sql[] =
        "UPDATE jobs SET state = 'running', updated_at = $1, version = version + 1,"
        " phase = NULL, progress = 0, owner = $2, lease_until = $1::bigint + $3::bigint"
        " WHERE id = (SELECT id FROM jobs WHERE state = 'queued'"
        "  ORDER BY priority DESC, seq LIMIT 1 FOR UPDATE SKIP LOCKED) AND state = 'queued'"
        " RETURNING " JOB__RECORD_COLS;
    job__pg_params p = {0};
    job__pg_param_i64(&p, job__store_now_ms());
    job__pg_param_text(&p, store->owner);
    job__pg_param_i64(&p, store->opts.lease_ms);
    PGresult *res = NULL;
    bo_status st = job__pg_run(store, sql, &p, &res, "claim job", err);
    job_record *rec = NULL;
    if (st == BO_OK && PQntuples(res) == 0) {
        st = bo_error_set(err, BO_ERR_NOT_FOUND, "no job is queued");
    } else if (st == BO_OK) {
        rec = malloc(sizeof *rec);
        st = rec ? job__pg_read_record(res, 0, rec, err)
                 : bo_error_set(err, BO_ERR_NOMEM, "job store: out of memory claiming a job");
    }
    PQclear(res);
    if (st != BO_OK) {
        free(rec);
        return st;
    }
    *out = rec;
    return BO_OK;
}

static bool is_active(job_state s) {
    return s == JOB_STATE_RUNNING || s == JOB_STATE_CANCEL_REQUESTED;
}

/* BO_ERR_CONFLICT for a job that is not (or no longer) running under this owner's lease,
 * saying which it is; BO_ERR_NOT_FOUND when it is not stored. */
static bo_status lease_lost(job_store *store, const char *id, const char *what, bo_error *err) {
    job_state now;
    bo_status st = job__pg_state_of(store, id, false, &now, err);
    if (st != BO_OK) {
        return st;
    }
    if (is_active(now)) {
        return bo_error_set(err, BO_ERR_CONFLICT,
                            "job %s is %s under another owner's lease (this owner is %s): %s", id,
                            job_state_name(now), store->owner, what);
    }
    return bo_error_set(err, BO_ERR_CONFLICT, "job %s is %s: %s", id, job_state_name(now), what);
}

bo_status job__pg_set_progress(job_store *store, const char *id, const char *phase, double progress,
                               bo_error *err) {
    job__pg_params p = {0};
    job__pg_param_text(&p, id);
    job__pg_param_text(&p, phase);
    job__pg_param_f64(&p, progress);
    job__pg_param_i64(&p, job__store_now_ms());
    job__pg_param_text(&p, store->owner);
    job__pg_param_i64(&p, store->opts.lease_ms);
    job__pg_param_i64(&p, job__store_claimed_attempt(store, id));
    size_t n = 0;
    bo_status st =
        job__pg_exec_count(store,
                           "UPDATE jobs SET phase = $2, progress = $3, updated_at = $4,"
                           " version = version + 1, lease_until = $4::bigint + $6::bigint"
                           " WHERE id = $1 AND state IN ('running', 'cancel_requested')"
                           " AND owner = $5 AND ($7::int = 0 OR attempt = $7::int)",
                           &p, &n, "set progress", err);
    if (st == BO_OK && n == 0) {
        st = lease_lost(store, id, "progress is recorded only by the lease's owner", err);
    }
    return st;
}

bo_status job__pg_heartbeat(job_store *store, const char *id, job_state *state, bo_error *err) {
    job__pg_params p = {0};
    job__pg_param_text(&p, id);
    job__pg_param_i64(&p, job__store_now_ms());
    job__pg_param_text(&p, store->owner);
    job__pg_param_i64(&p, store->opts.lease_ms);
    job__pg_param_i64(&p, job__store_claimed_attempt(store, id));
    PGresult *res = NULL;
    /* No version change: a heartbeat is not a change anyone waits for. */
    bo_status st = job__pg_run(store,
                               "UPDATE jobs SET lease_until = $2::bigint + $4::bigint WHERE id = $1"
                               " AND state IN ('running', 'cancel_requested') AND owner = $3"
                               " AND ($5::int = 0 OR attempt = $5::int) RETURNING state",
                               &p, &res, "heartbeat", err);
    bool renewed = st == BO_OK && PQntuples(res) > 0;
    if (renewed) {
        st = job_state_parse(PQgetvalue(res, 0, 0), state, err);
    }
    PQclear(res);
    if (st == BO_OK && !renewed) {
        st = lease_lost(store, id, "the lease is not ours", err);
    }
    return st;
}

bo_status job__pg_renew_leases(job_store *store, size_t *n_renewed, bo_error *err) {
    bo_status st = BO_OK;
    for (int tries = 0; tries <= DEADLOCK_RETRIES; ++tries) {
        /* A deadlock victim (a recovery locking the same rows in another order) is run
         * again; only the last failure reaches the caller. */
        bo_error local;
        bo_error_clear(&local);
        job__pg_params p = {0};
        job__pg_param_i64(&p, job__store_now_ms());
        job__pg_param_text(&p, store->owner);
        job__pg_param_i64(&p, store->opts.lease_ms);
        st = job__pg_exec_count(store,
                                "UPDATE jobs SET lease_until = $1::bigint + $3::bigint"
                                " WHERE state IN ('running', 'cancel_requested') AND owner = $2",
                                &p, n_renewed, "renew leases", &local);
        if (st == BO_OK || !job__pg_retryable(store) || tries == DEADLOCK_RETRIES) {
            if (st != BO_OK) {
                (void)bo_error_set(err, local.status, "%s", local.message);
            }
            break;
        }
    }
    return st;
}

/* The state change of a finish, inside the caller's transaction. */
static bo_status finish_in_txn(job_store *store, const char *id, job_state final,
                               const char *reason, bo_error *err) {
    static const char *const sql[JOB_STATE_COUNT] = {
        [JOB_STATE_SUCCEEDED] = "UPDATE jobs SET state = 'succeeded', reason = $3,"
                                " progress = 1, updated_at = $2, version = version + 1,"
                                " lease_until = 0 WHERE id = $1 AND owner = $4"
                                " AND ($5::int = 0 OR attempt = $5::int)",
        [JOB_STATE_FAILED] = "UPDATE jobs SET state = 'failed', reason = $3, updated_at = $2,"
                             " version = version + 1, lease_until = 0"
                             " WHERE id = $1 AND owner = $4 AND ($5::int = 0 OR attempt = $5::int)",
        [JOB_STATE_CANCELED] = "UPDATE jobs SET state = 'canceled', reason = $3,"
                               " updated_at = $2, version = version + 1, lease_until = 0"
                               " WHERE id = $1 AND owner = $4"
                               " AND ($5::int = 0 OR attempt = $5::int)",
    };
    job_state now = JOB_STATE_QUEUED;
    /* Locked: no requeue or claim can come between this check and the update. */
    bo_status st = job__pg_state_of(store, id, true, &now, err);
    if (st == BO_OK && !is_active(now)) {
        st = bo_error_set(err, BO_ERR_CONFLICT,
                          "job %s is %s; only a running or cancel_requested job can finish", id,
                          job_state_name(now));
    }
    size_t n = 0;
    if (st == BO_OK) {
        job__pg_params p = {0};
        job__pg_param_text(&p, id);
        job__pg_param_i64(&p, job__store_now_ms());
        job__pg_param_text(&p, reason);
        job__pg_param_text(&p, store->owner);
        job__pg_param_i64(&p, job__store_claimed_attempt(store, id));
        st = job__pg_exec_count(store, sql[final], &p, &n, "finish job", err);
    }
    if (st == BO_OK && n == 0) {
        st = lease_lost(store, id, "only the lease's owner can finish it", err);
    }
    return st;
}

/* Inserts or replaces the artifact row (inside the caller's transaction). */
static bo_status artifact_upsert(job_store *store, const char *id, const char *name,
                                 const char *path, int64_t bytes, const char *sha256,
                                 bo_error *err) {
    job__pg_params p = {0};
    job__pg_param_text(&p, id);
    job__pg_param_text(&p, name);
    job__pg_param_text(&p, path);
    job__pg_param_i64(&p, bytes);
    job__pg_param_text(&p, sha256);
    job__pg_param_i64(&p, job__store_now_ms());
    return job__pg_run(store,
                       "INSERT INTO artifacts (job_id, name, path, bytes, sha256, created_at)"
                       " VALUES ($1, $2, $3, $4, $5, $6) ON CONFLICT (job_id, name) DO UPDATE SET"
                       " path = excluded.path, bytes = excluded.bytes, sha256 = excluded.sha256,"
                       " created_at = excluded.created_at",
                       &p, NULL, "record artifact", err);
}

bo_status job__pg_finish_with_artifacts(job_store *store, const char *id, job_state final,
                                        const char *reason, const job_artifact_record *arts,
                                        size_t n_arts, bo_error *err) {
    bo_status st = job__pg_begin(store, false, err);
    if (st == BO_OK) {
        /* The state check first: nothing is recorded for a job that cannot finish. */
        st = finish_in_txn(store, id, final, reason, err);
    }
    for (size_t i = 0; st == BO_OK && i < n_arts; ++i) {
        const job_artifact_record *a = &arts[i];
        st = artifact_upsert(store, id, a->name, a->path, a->bytes, a->sha256, err);
    }
    if (st == BO_OK) {
        st = job__pg_commit(store, err);
    }
    if (st != BO_OK) {
        job__pg_rollback(store);
    }
    return st;
}

/* Binds $1 = id, $2 = now and runs sql on the job, inside the caller's transaction. */
static bo_status exec_on_job(job_store *store, const char *sql, const char *id, const char *op,
                             bo_error *err) {
    job__pg_params p = {0};
    job__pg_param_text(&p, id);
    job__pg_param_i64(&p, job__store_now_ms());
    return job__pg_run(store, sql, &p, NULL, op, err);
}

bo_status job__pg_cancel(job_store *store, const char *id, job_state *out_state, bo_error *err) {
    job_state now = JOB_STATE_QUEUED;
    bo_status st = job__pg_begin(store, false, err);
    if (st == BO_OK) {
        /* Locked, so that the state reported is the one the update changed. */
        st = job__pg_state_of(store, id, true, &now, err);
    }
    if (st == BO_OK) {
        if (now == JOB_STATE_QUEUED || now == JOB_STATE_RUNNING) {
            st = exec_on_job(store,
                             "UPDATE jobs SET state = CASE state WHEN 'queued' THEN 'canceled'"
                             " ELSE 'cancel_requested' END, updated_at = $2,"
                             " version = version + 1 WHERE id = $1",
                             id, "cancel job", err);
            now = now == JOB_STATE_QUEUED ? JOB_STATE_CANCELED : JOB_STATE_CANCEL_REQUESTED;
        } else if (job_state_is_terminal(now)) {
            st =
                bo_error_set(err, BO_ERR_CONFLICT, "job %s is already %s", id, job_state_name(now));
        }
    }
    if (st == BO_OK) {
        st = job__pg_commit(store, err);
    }
    if (st != BO_OK) {
        job__pg_rollback(store);
    }
    if (out_state && (st == BO_OK || st == BO_ERR_CONFLICT)) {
        *out_state = now;
    }
    return st;
}

/* One statement of a multi-statement change: it takes $1 = now and, with with_text,
 * $2 = the text of the change (the server refuses a parameter a statement does not use).
 * count (may be NULL) gets the number of rows it changed. */
typedef struct batch_step {
    const char *sql;
    bool with_text;
    size_t *count;
} batch_step;

/* Runs the steps in one transaction; retried whole when the server aborts it as a deadlock
 * victim (two daemons requeueing the same expired jobs in another order). */
static bo_status exec_steps(job_store *store, const batch_step *steps, size_t n, const char *text,
                            const char *op, bo_error *err) {
    bo_status st = BO_OK;
    for (int tries = 0; tries <= DEADLOCK_RETRIES; ++tries) {
        bo_error local;
        bo_error_clear(&local);
        int64_t now = job__store_now_ms();
        st = job__pg_begin(store, false, &local);
        for (size_t i = 0; st == BO_OK && i < n; ++i) {
            job__pg_params p = {0};
            job__pg_param_i64(&p, now);
            if (steps[i].with_text) {
                job__pg_param_text(&p, text);
            }
            size_t changed = 0;
            st = job__pg_exec_count(store, steps[i].sql, &p, &changed, op, &local);
            if (st == BO_OK && steps[i].count) {
                *steps[i].count = changed;
            }
        }
        if (st == BO_OK) {
            st = job__pg_commit(store, &local);
        }
        if (st != BO_OK) {
            job__pg_rollback(store);
        }
        if (st == BO_OK || !job__pg_retryable(store) || tries == DEADLOCK_RETRIES) {
            if (st != BO_OK) {
                (void)bo_error_set(err, local.status, "%s", local.message);
            }
            break;
        }
    }
    return st;
}

/* Which running jobs a recovery takes: those whose lease ran out and, at start-up, those
 * an earlier process of this node held ($2 = "NODE/"), or that nobody holds. */
#define ORPHANED     " AND (lease_until < $1 OR owner IS NULL OR starts_with(owner, $2))"
#define EXPIRED_ONLY " AND lease_until < $1"

bo_status job__pg_recover(job_store *store, bool expired_only, size_t *n_requeued, size_t *n_failed,
                          size_t *n_canceled, bo_error *err) {
    /* In this order: a job whose attempts are used up fails before the requeue could take
     * it. Each statement re-checks its rows after waiting for another daemon's lock, so
     * two recoveries at once count every job once. */
    static const char *const at_start[] = {
        "UPDATE jobs SET state = 'canceled', updated_at = $1, version = version + 1,"
        " lease_until = 0 WHERE state = 'cancel_requested'" ORPHANED,
        "UPDATE jobs SET state = 'failed', reason = 'crash', updated_at = $1,"
        " version = version + 1, lease_until = 0"
        " WHERE state = 'running' AND attempt >= max_attempts" ORPHANED,
        "UPDATE jobs SET state = 'queued', attempt = attempt + 1, phase = NULL, progress = 0,"
        " updated_at = $1, version = version + 1, owner = NULL, lease_until = 0"
        " WHERE state = 'running'" ORPHANED,
    };
    static const char *const expired[] = {
        "UPDATE jobs SET state = 'canceled', updated_at = $1, version = version + 1,"
        " lease_until = 0 WHERE state = 'cancel_requested'" EXPIRED_ONLY,
        "UPDATE jobs SET state = 'failed', reason = 'crash', updated_at = $1,"
        " version = version + 1, lease_until = 0"
        " WHERE state = 'running' AND attempt >= max_attempts" EXPIRED_ONLY,
        "UPDATE jobs SET state = 'queued', attempt = attempt + 1, phase = NULL, progress = 0,"
        " updated_at = $1, version = version + 1, owner = NULL, lease_until = 0"
        " WHERE state = 'running'" EXPIRED_ONLY,
    };
    const char *const *sql = expired_only ? expired : at_start;
    const batch_step steps[] = {{sql[0], !expired_only, n_canceled},
                                {sql[1], !expired_only, n_failed},
                                {sql[2], !expired_only, n_requeued}};
    return exec_steps(store, steps, 3, store->owner_prefix, "recover jobs", err);
}

bo_status job__pg_requeue_running(job_store *store, size_t *n_requeued, bo_error *err) {
    const batch_step steps[] = {
        {"UPDATE jobs SET state = 'canceled', updated_at = $1, version = version + 1,"
         " lease_until = 0 WHERE state = 'cancel_requested' AND owner = $2",
         true, NULL},
        {"UPDATE jobs SET state = 'queued', phase = NULL, progress = 0, updated_at = $1,"
         " version = version + 1, owner = NULL, lease_until = 0"
         " WHERE state = 'running' AND owner = $2",
         true, n_requeued},
    };
    return exec_steps(store, steps, 2, store->owner, "requeue running jobs", err);
}

bo_status job__pg_add_artifact(job_store *store, const char *id, const char *name, const char *path,
                               int64_t bytes, const char *sha256, bo_error *err) {
    job_state now;
    bo_status st = job__pg_begin(store, false, err);
    if (st == BO_OK) {
        st = job__pg_state_of(store, id, true, &now, err);
    }
    if (st == BO_OK) {
        /* From the connection that claimed the job, only while that claim holds. */
        job__pg_params p = {0};
        job__pg_param_text(&p, id);
        job__pg_param_i64(&p, job__store_now_ms());
        job__pg_param_text(&p, store->owner);
        job__pg_param_i64(&p, job__store_claimed_attempt(store, id));
        size_t n = 0;
        st = job__pg_exec_count(store,
                                "UPDATE jobs SET updated_at = $2, version = version + 1"
                                " WHERE id = $1 AND ($4::int = 0 OR (attempt = $4::int"
                                " AND owner = $3 AND state IN ('running', 'cancel_requested')))",
                                &p, &n, "record artifact", err);
        if (st == BO_OK && n == 0) {
            st = lease_lost(store, id, "artifacts are recorded only by the lease's owner", err);
        }
    }
    if (st == BO_OK) {
        st = artifact_upsert(store, id, name, path, bytes, sha256, err);
    }
    if (st == BO_OK) {
        st = job__pg_commit(store, err);
    }
    if (st != BO_OK) {
        job__pg_rollback(store);
    }
    return st;
}

bo_status job__pg_get_artifact(job_store *store, const char *id, const char *name,
                               job_artifact *out, bo_error *err) {
    job__pg_params p = {0};
    job__pg_param_text(&p, id);
    job__pg_param_text(&p, name);
    PGresult *res = NULL;
    bo_status st = job__pg_run(store,
                               "SELECT path, bytes, sha256, created_at FROM artifacts"
                               " WHERE job_id = $1 AND name = $2",
                               &p, &res, "read artifact", err);
    if (st == BO_OK && PQntuples(res) == 0) {
        st = bo_error_set(err, BO_ERR_NOT_FOUND, "job %s has no artifact '%s'", id, name);
    } else if (st == BO_OK) {
        bool ok = true;
        out->path = job__pg_dup(res, 0, 0, &ok);
        if (ok && out->path) {
            (void)snprintf(out->name, sizeof out->name, "%s", name);
            (void)snprintf(out->sha256, sizeof out->sha256, "%s", PQgetvalue(res, 0, 2));
            out->bytes = job__pg_i64(res, 0, 1);
            out->created_at = job__pg_i64(res, 0, 3);
        } else {
            st = bo_error_set(err, BO_ERR_NOMEM, "job %s: out of memory", id);
        }
    }
    PQclear(res);
    return st;
}
