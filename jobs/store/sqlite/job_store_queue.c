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

bo_status job_store_claim(job_store *store, job_record **out, bo_error *err) {
    *out = NULL;
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(
        store,
        "UPDATE jobs SET state = 'running', updated_at = ?1, version = version + 1,"
        " phase = NULL, progress = 0"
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
    if (rc == SQLITE_OK) {
        rc = sqlite3_step(st);
    }
    if (rc == SQLITE_ROW) {
        status = job__store_read_record(st, rec, err);
        have = status == BO_OK;
        rc = sqlite3_step(st); /* run the statement to completion, so it commits here */
    }
    if (status == BO_OK && rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, store->db, rc, "claim job");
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

/* Binds ?1 = now (when the statement has it), steps to completion and adds the number of
 * changed rows to *n (may be NULL). */
static bo_status exec_count(job_store *store, const char *sql, size_t *n, bo_error *err) {
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(store, sql, &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_bind_parameter_count(st) >= 1 ? sqlite3_bind_int64(st, 1, job__store_now_ms())
                                                   : SQLITE_OK;
    if (rc == SQLITE_OK) {
        rc = sqlite3_step(st);
    }
    if (rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, store->db, rc, "update jobs");
    } else if (n) {
        *n += (size_t)sqlite3_changes(store->db);
    }
    job__store_release(store, st);
    return status;
}

/* Binds ?1 = id, ?2 = now, ?3 = text3 (if the statement has it) and steps to completion. */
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
    rc = rc ? rc : sqlite3_step(st);
    if (rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, store->db, rc, "update job");
    }
    job__store_release(store, st);
    return status;
}

static bool is_active(job_state s) {
    return s == JOB_STATE_RUNNING || s == JOB_STATE_CANCEL_REQUESTED;
}

bo_status job_store_set_progress(job_store *store, const char *id, const char *phase,
                                 double progress, bo_error *err) {
    bo_status status = job__store_check_id(id, err);
    if (status != BO_OK) {
        return status;
    }
    if (!(progress >= 0.0 && progress <= 1.0)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "job %s: progress %g is outside 0-1", id,
                            progress);
    }
    sqlite3_stmt *st = NULL;
    status = job__store_prepare(store,
                                "UPDATE jobs SET phase = ?2, progress = ?3, updated_at = ?4,"
                                " version = version + 1 WHERE id = ?1"
                                " AND state IN ('running', 'cancel_requested')",
                                &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_text(st, 2, phase, -1, SQLITE_STATIC);
    rc = rc ? rc : sqlite3_bind_double(st, 3, progress);
    rc = rc ? rc : sqlite3_bind_int64(st, 4, job__store_now_ms());
    rc = rc ? rc : sqlite3_step(st);
    bool changed = rc == SQLITE_DONE && sqlite3_changes(store->db) > 0;
    if (rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, store->db, rc, "set progress");
    }
    job__store_release(store, st);
    if (status == BO_OK && !changed) {
        job_state now;
        status = job__store_state_of(store, id, &now, err);
        if (status == BO_OK) {
            status = bo_error_set(err, BO_ERR_CONFLICT,
                                  "job %s is %s; progress is recorded only while running", id,
                                  job_state_name(now));
        }
    }
    return status;
}

/* Checks the arguments of a finish: final terminal, a reason for a failure. */
static bo_status finish_args_ok(const char *id, job_state final, const char *reason,
                                bo_error *err) {
    bo_status status = job__store_check_id(id, err);
    if (status != BO_OK) {
        return status;
    }
    if (!job_state_is_terminal(final)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "job %s: cannot finish as '%s'", id,
                            job_state_name(final));
    }
    if (final == JOB_STATE_FAILED && (!reason || !*reason)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "job %s: a failure needs a reason", id);
    }
    return BO_OK;
}

/* The state change of a finish, inside the caller's transaction. */
static bo_status finish_in_txn(job_store *store, const char *id, job_state final,
                               const char *reason, bo_error *err) {
    static const char *const sql[JOB_STATE_COUNT] = {
        [JOB_STATE_SUCCEEDED] = "UPDATE jobs SET state = 'succeeded', reason = ?3,"
                                " progress = 1, updated_at = ?2, version = version + 1"
                                " WHERE id = ?1",
        [JOB_STATE_FAILED] = "UPDATE jobs SET state = 'failed', reason = ?3,"
                             " updated_at = ?2, version = version + 1 WHERE id = ?1",
        [JOB_STATE_CANCELED] = "UPDATE jobs SET state = 'canceled', reason = ?3,"
                               " updated_at = ?2, version = version + 1 WHERE id = ?1",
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
    return status;
}

bo_status job_store_finish(job_store *store, const char *id, job_state final, const char *reason,
                           bo_error *err) {
    return job_store_finish_with_artifacts(store, id, final, reason, NULL, 0, err);
}

bo_status job_store_cancel(job_store *store, const char *id, job_state *out_state, bo_error *err) {
    bo_status status = job__store_check_id(id, err);
    if (status != BO_OK) {
        return status;
    }
    job_state now = JOB_STATE_QUEUED;
    status = job__store_begin(store, err);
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

bo_status job_store_recover(job_store *store, size_t *n_requeued, size_t *n_failed,
                            size_t *n_canceled, bo_error *err) {
    size_t requeued = 0, failed = 0, canceled = 0;
    const char *const sqls[] = {
        "UPDATE jobs SET state = 'canceled', updated_at = ?1, version = version + 1"
        " WHERE state = 'cancel_requested'",
        "UPDATE jobs SET state = 'failed', reason = 'crash', updated_at = ?1,"
        " version = version + 1 WHERE state = 'running' AND attempt >= max_attempts",
        "UPDATE jobs SET state = 'queued', attempt = attempt + 1, phase = NULL, progress = 0,"
        " updated_at = ?1, version = version + 1 WHERE state = 'running'",
    };
    size_t *counts[] = {&canceled, &failed, &requeued};
    bo_status status = exec_batch(store, sqls, counts, 3, err);
    if (status == BO_OK) {
        if (n_requeued) {
            *n_requeued = requeued;
        }
        if (n_failed) {
            *n_failed = failed;
        }
        if (n_canceled) {
            *n_canceled = canceled;
        }
    }
    return status;
}

bo_status job_store_requeue_running(job_store *store, size_t *n_requeued, bo_error *err) {
    size_t requeued = 0;
    const char *const sqls[] = {
        "UPDATE jobs SET state = 'canceled', updated_at = ?1, version = version + 1"
        " WHERE state = 'cancel_requested'",
        "UPDATE jobs SET state = 'queued', phase = NULL, progress = 0, updated_at = ?1,"
        " version = version + 1 WHERE state = 'running'",
    };
    size_t *counts[] = {NULL, &requeued};
    bo_status status = exec_batch(store, sqls, counts, 2, err);
    if (status == BO_OK && n_requeued) {
        *n_requeued = requeued;
    }
    return status;
}

/* Parses "<seq>"; NULL or "" is the start (0). */
static bo_status parse_cursor(const char *cursor, int64_t *after_seq, bo_error *err) {
    *after_seq = 0;
    if (!cursor || !*cursor) {
        return BO_OK;
    }
    char *end = NULL;
    errno = 0;
    long long v = cursor[0] >= '0' && cursor[0] <= '9' ? strtoll(cursor, &end, 10) : -1;
    if (v < 0 || errno != 0 || end == NULL || *end != '\0') {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "malformed list cursor '%.48s' (expected the next_cursor of a page)",
                            cursor);
    }
    *after_seq = v;
    return BO_OK;
}

bo_status job_store_list(job_store *store, const job_state *state, size_t limit, const char *cursor,
                         job_record **out, size_t *n_out, char next_cursor[JOB_CURSOR_SIZE],
                         bo_error *err) {
    *out = NULL;
    *n_out = 0;
    next_cursor[0] = '\0';
    if (limit < 1 || limit > LIST_LIMIT_MAX || (state && (unsigned)*state >= JOB_STATE_COUNT)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "list: limit %zu is outside 1-%d, or state %d is unknown", limit,
                            LIST_LIMIT_MAX, state ? (int)*state : 0);
    }
    int64_t after_seq = 0;
    bo_status status = parse_cursor(cursor, &after_seq, err);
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
        status = job__store_sql_fail(err, store->db, rc, "list jobs");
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

static bool artifact_name_ok(const char *name) {
    size_t n = name ? strlen(name) : 0;
    if (n == 0 || n > 63 || name[0] == '.') {
        return false;
    }
    for (size_t i = 0; i < n; ++i) {
        char c = name[i];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '.' || c == '_' || c == '-')) {
            return false;
        }
    }
    return true;
}

static bool sha256_ok(const char *hex) {
    size_t n = hex ? strlen(hex) : 0;
    for (size_t i = 0; i < n; ++i) {
        if (!((hex[i] >= '0' && hex[i] <= '9') || (hex[i] >= 'a' && hex[i] <= 'f'))) {
            return false;
        }
    }
    return n == 64;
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
        status = job__store_sql_fail(err, store->db, rc, "record artifact");
    }
    job__store_release(store, st);
    return status;
}

static bo_status artifact_args_ok(const char *id, const char *name, const char *path, int64_t bytes,
                                  const char *sha256, bo_error *err) {
    if (!artifact_name_ok(name) || !path || !*path || bytes < 0 || !sha256_ok(sha256)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "job %s: bad artifact record (name '%.64s', %lld bytes, sha256 "
                            "'%.70s')",
                            id, name ? name : "(null)", (long long)bytes,
                            sha256 ? sha256 : "(null)");
    }
    return BO_OK;
}

bo_status job_store_add_artifact(job_store *store, const char *id, const char *name,
                                 const char *path, int64_t bytes, const char *sha256,
                                 bo_error *err) {
    bo_status status = job__store_check_id(id, err);
    if (status == BO_OK) {
        status = artifact_args_ok(id, name, path, bytes, sha256, err);
    }
    if (status != BO_OK) {
        return status;
    }
    job_state now;
    status = job__store_begin(store, err);
    if (status == BO_OK) {
        status = job__store_state_of(store, id, &now, err);
    }
    if (status == BO_OK) {
        status = artifact_upsert(store, id, name, path, bytes, sha256, err);
    }
    if (status == BO_OK) {
        status = exec_on_job(store,
                             "UPDATE jobs SET updated_at = ?2, version = version + 1"
                             " WHERE id = ?1",
                             id, NULL, err);
    }
    if (status == BO_OK) {
        status = job__store_commit(store, err);
    }
    if (status != BO_OK) {
        job__store_rollback(store);
    }
    return status;
}

bo_status job_store_finish_with_artifacts(job_store *store, const char *id, job_state final,
                                          const char *reason, const job_artifact_record *arts,
                                          size_t n_arts, bo_error *err) {
    bo_status status = finish_args_ok(id, final, reason, err);
    for (size_t i = 0; status == BO_OK && i < n_arts; ++i) {
        const job_artifact_record *a = &arts[i];
        status = artifact_args_ok(id, a->name, a->path, a->bytes, a->sha256, err);
    }
    if (status != BO_OK) {
        return status;
    }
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

void job_artifact_clear(job_artifact *art) {
    if (art) {
        free(art->path);
        memset(art, 0, sizeof *art);
    }
}

bo_status job_store_get_artifact(job_store *store, const char *id, const char *name,
                                 job_artifact *out, bo_error *err) {
    memset(out, 0, sizeof *out);
    bo_status status = job__store_check_id(id, err);
    if (status == BO_OK && !artifact_name_ok(name)) {
        status = bo_error_set(err, BO_ERR_INVALID_ARG, "job %s: bad artifact name '%.64s'", id,
                              name ? name : "(null)");
    }
    sqlite3_stmt *st = NULL;
    if (status == BO_OK) {
        status = job__store_prepare(store,
                                    "SELECT path, bytes, sha256, created_at FROM artifacts"
                                    " WHERE job_id = ?1 AND name = ?2",
                                    &st, err);
    }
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
        status = job__store_sql_fail(err, store->db, rc, "read artifact");
    }
    job__store_release(store, st);
    return status;
}
