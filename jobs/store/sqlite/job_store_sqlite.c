/* The job store's SQLite back end: connection set-up, shared helpers, submit and get.
 * The schema is in job_store_schema.c; the state transitions, listing and artifacts are
 * in job_store_queue.c; the back-end table is at the end of this file. */
#include "job_store_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <time.h>
#include <unistd.h>

bo_status job__store_sql_fail(bo_error *err, sqlite3 *db, int rc, const char *op) {
    bo_status st = (rc & 0xff) == SQLITE_NOMEM ? BO_ERR_NOMEM : BO_ERR_IO;
    const char *msg = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
    return bo_error_set(err, st, "job store: %s: %s (sqlite %d)", op, msg, rc);
}

bo_status job__store_exec(sqlite3 *db, const char *sql, const char *op, bo_error *err) {
    int rc = sqlite3_exec(db, sql, NULL, NULL, NULL);
    return rc == SQLITE_OK ? BO_OK : job__store_sql_fail(err, db, rc, op);
}

/* Runs a cached statement that returns no rows. */
static bo_status step_cached(job_store *store, const char *sql, const char *op, bo_error *err) {
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(store, sql, &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_step(st);
    if (rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, op);
    }
    job__store_release(store, st);
    return status;
}

static const char sql_begin[] = "BEGIN IMMEDIATE";
static const char sql_commit[] = "COMMIT";

bo_status job__store_begin(job_store *store, bo_error *err) {
    return step_cached(store, sql_begin, "begin transaction", err);
}

bo_status job__store_commit(job_store *store, bo_error *err) {
    return step_cached(store, sql_commit, "commit", err);
}

void job__store_rollback(job_store *store) {
    if (!sqlite3_get_autocommit(JOB__SQ(store)->db)) {
        (void)sqlite3_exec(JOB__SQ(store)->db, "ROLLBACK", NULL, NULL, NULL);
    }
}

bo_status job__store_prepare(job_store *store, const char *sql, sqlite3_stmt **out, bo_error *err) {
    *out = NULL;
    job__stmt_slot *free_slot = NULL;
    for (size_t i = 0; i < JOB__STMT_CACHE_SIZE; ++i) {
        job__stmt_slot *s = &JOB__SQ(store)->cache[i];
        if (s->sql == sql && !s->busy) {
            s->busy = true;
            *out = s->st;
            return BO_OK;
        }
        if (s->sql == NULL && free_slot == NULL) {
            free_slot = s;
        }
    }
    /* Not cached (or the cached one is in use by an outer call): prepare; keep it when
     * there is room and the same SQL is not already cached. */
    bool keep = free_slot != NULL;
    for (size_t i = 0; keep && i < JOB__STMT_CACHE_SIZE; ++i) {
        keep = JOB__SQ(store)->cache[i].sql != sql;
    }
    int rc =
        sqlite3_prepare_v3(JOB__SQ(store)->db, sql, -1, keep ? SQLITE_PREPARE_PERSISTENT : 0, out, NULL);
    if (rc != SQLITE_OK) {
        sqlite3_finalize(*out);
        *out = NULL;
        return job__store_sql_fail(err, JOB__SQ(store)->db, rc, "prepare");
    }
    if (keep) {
        free_slot->sql = sql;
        free_slot->st = *out;
        free_slot->busy = true;
    }
    return BO_OK;
}

void job__store_release(job_store *store, sqlite3_stmt *st) {
    if (st == NULL) {
        return;
    }
    for (size_t i = 0; i < JOB__STMT_CACHE_SIZE; ++i) {
        job__stmt_slot *s = &JOB__SQ(store)->cache[i];
        if (s->st == st && s->sql != NULL) {
            /* reset returns the last step's error, already reported by the caller */
            (void)sqlite3_reset(st);
            (void)sqlite3_clear_bindings(st);
            s->busy = false;
            return;
        }
    }
    sqlite3_finalize(st);
}

/* Switches the file to WAL. The switch of a new file needs it to itself, and SQLite does
 * not call the busy handler for it: several connections opening one new file at once
 * (a daemon's threads, several processes) get SQLITE_BUSY, so it is retried here for as
 * long as busy_timeout_ms allows. */
static bo_status set_wal(job_store *store, char *mode, size_t size, bo_error *err) {
    const long step_ms = 5;
    long waited = 0;
    for (;;) {
        bo_error local;
        bo_error_clear(&local);
        bo_status st = job__store_pragma_text(JOB__SQ(store)->db, "PRAGMA journal_mode = WAL", mode,
                                              size, &local);
        int code = sqlite3_errcode(JOB__SQ(store)->db);
        bool busy = st != BO_OK && (code == SQLITE_BUSY || code == SQLITE_LOCKED);
        if (!busy || waited >= store->opts.busy_timeout_ms) {
            if (st != BO_OK) {
                (void)bo_error_set(err, local.status, "%s", local.message);
            }
            return st;
        }
        struct timespec ts = {0, step_ms * 1000000L};
        (void)nanosleep(&ts, NULL);
        waited += step_ms;
    }
}

/* The connection settings: busy timeout, WAL (checked), synchronous, foreign keys. */
static bo_status configure(job_store *store, bo_error *err) {
    char mode[16];
    int rc = sqlite3_extended_result_codes(JOB__SQ(store)->db, 1);
    rc = rc ? rc : sqlite3_busy_timeout(JOB__SQ(store)->db, store->opts.busy_timeout_ms);
    if (rc != SQLITE_OK) {
        return job__store_sql_fail(err, JOB__SQ(store)->db, rc, "busy_timeout");
    }
    bo_status st = set_wal(store, mode, sizeof mode, err);
    if (st == BO_OK && strcmp(mode, "wal") != 0) {
        st = bo_error_set(err, BO_ERR_IO, "job store: journal_mode is '%s', not 'wal'", mode);
    }
    if (st == BO_OK) {
        /* FULL: in WAL mode every commit fsyncs the log before it returns, so a job the
         * daemon acknowledged (202) survives a power loss, not only a crash of the process
         * (NORMAL would lose the last commits). The price per submission is measured in
         * bench/service.py, which runs both (bvhoptd --sync normal). */
        st = job__store_exec(JOB__SQ(store)->db,
                             store->opts.sync_full
                                 ? "PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON"
                                 : "PRAGMA synchronous = NORMAL; PRAGMA foreign_keys = ON",
                             "pragmas", err);
    }
    return st;
}

/* Opens the file at path into store->impl. */
bo_status job__sqlite_open(job_store *store, const char *path, bo_error *err) {
    if (!path || !*path) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "job store: no SQLite path given");
    }
    job__sqlite *sq = calloc(1, sizeof *sq);
    if (!sq) {
        return bo_error_set(err, BO_ERR_NOMEM, "job store: out of memory opening '%s'", path);
    }
    sq->node_lock_fd = -1;
    store->impl = sq;
    store->be = &job__sqlite_backend;
    bo_status st = BO_OK;
    int rc = sqlite3_open_v2(path, &sq->db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, NULL);
    if (rc != SQLITE_OK) {
        st = job__store_sql_fail(err, sq->db, rc, "open");
    }
    if (st == BO_OK) {
        st = configure(store, err);
    }
    if (st == BO_OK) {
        st = job__store_schema_ensure(store, err);
    }
    if (st != BO_OK) {
        bo_error_prefix(err, "'%s': ", path);
        job__sq_close(store);
        return st;
    }
    return BO_OK;
}

void job__sq_close(job_store *store) {
    job__sqlite *sq = JOB__SQ(store);
    if (!sq) {
        return;
    }
    for (size_t i = 0; i < JOB__STMT_CACHE_SIZE; ++i) {
        sqlite3_finalize(sq->cache[i].st); /* NULL-safe; every other one is released */
    }
    (void)sqlite3_close_v2(sq->db);
    if (sq->node_lock_fd >= 0) {
        (void)close(sq->node_lock_fd); /* frees the lock; nothing was written to it */
    }
    free(sq);
    store->impl = NULL;
}

/* One daemon per database file and node: an exclusive flock on a file beside the
 * database. flock, not fcntl: its lock belongs to the open file, so a second store in the
 * same process is refused too (fcntl's belong to the process), and it dies with the
 * descriptor, which O_CLOEXEC keeps out of POV-Ray and other children. The file is never
 * removed: unlinking a lock file lets two processes lock two different files. */
bo_status job__sq_lock_node(job_store *store, const char *node, bo_error *err) {
    job__sqlite *sq = JOB__SQ(store);
    if (sq->node_lock_fd >= 0) {
        return BO_OK;
    }
    const char *db = sqlite3_db_filename(sq->db, "main"); /* absolute */
    if (db == NULL || db[0] == '\0') {
        return BO_OK; /* temporary or in memory: no other connection sees it */
    }
    char path[4200];
    int n = snprintf(path, sizeof path, "%s.node-%s.lock", db, node);
    if (n < 0 || (size_t)n >= sizeof path) {
        return bo_error_set(err, BO_ERR_LIMIT, "job store: '%.200s': lock file path too long", db);
    }
    int fd = open(path, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
        int e = errno;
        bo_status st = bo_error_set(err, BO_ERR_IO, "job store: cannot open lock file '%s': %s",
                                    path, strerror(e));
        if (err) {
            err->saved_errno = e;
        }
        return st;
    }
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
        int e = errno;
        (void)close(fd);
        if (e == EWOULDBLOCK) {
            return bo_error_set(err, BO_ERR_CONFLICT, JOB__NODE_LOCK_HELD, node);
        }
        bo_status st =
            bo_error_set(err, BO_ERR_IO, "job store: cannot lock '%s': %s", path, strerror(e));
        if (err) {
            err->saved_errno = e;
        }
        return st;
    }
    sq->node_lock_fd = fd;
    return BO_OK;
}

/* A copy of column col's text, or NULL for SQL NULL; *ok false when out of memory. */
static char *column_dup(sqlite3_stmt *st, int col, bool *ok) {
    const unsigned char *t = sqlite3_column_text(st, col);
    if (!t) {
        if (sqlite3_column_type(st, col) != SQLITE_NULL) {
            *ok = false;
        }
        return NULL;
    }
    size_t n = (size_t)sqlite3_column_bytes(st, col);
    char *s = malloc(n + 1);
    if (!s) {
        *ok = false;
        return NULL;
    }
    memcpy(s, t, n);
    s[n] = '\0';
    return s;
}

bo_status job__store_read_record(sqlite3_stmt *st, job_record *rec, bo_error *err) {
    memset(rec, 0, sizeof *rec);
    const unsigned char *id = sqlite3_column_text(st, 0);
    (void)snprintf(rec->id, sizeof rec->id, "%s", id ? (const char *)id : "");
    rec->created_at = sqlite3_column_int64(st, 1);
    rec->updated_at = sqlite3_column_int64(st, 2);
    rec->priority = sqlite3_column_int(st, 3);
    bool ok = true;
    rec->spec_json = column_dup(st, 4, &ok);
    const unsigned char *state = sqlite3_column_text(st, 5);
    rec->reason = column_dup(st, 6, &ok);
    rec->attempt = sqlite3_column_int(st, 7);
    rec->max_attempts = sqlite3_column_int(st, 8);
    rec->version = sqlite3_column_int64(st, 9);
    rec->phase = column_dup(st, 10, &ok);
    rec->progress = sqlite3_column_double(st, 11);
    rec->idempotency_key = column_dup(st, 12, &ok);
    rec->body_hash = column_dup(st, 13, &ok);
    rec->seq = sqlite3_column_int64(st, 14);
    rec->artifacts_expired = sqlite3_column_int(st, 15) != 0;
    rec->batch_id = column_dup(st, 16, &ok);
    rec->owner = column_dup(st, 17, &ok);
    rec->lease_until = sqlite3_column_int64(st, 18);
    bo_status status = BO_OK;
    if (!ok || !rec->spec_json) {
        status =
            bo_error_set(err, BO_ERR_NOMEM, "job store: out of memory reading job %s", rec->id);
    } else {
        status = job_state_parse((const char *)state, &rec->state, err);
    }
    if (status != BO_OK) {
        job__record_clear(rec);
    }
    return status;
}

bo_status job__store_state_of(job_store *store, const char *id, job_state *out, bo_error *err) {
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(store, "SELECT state FROM jobs WHERE id = ?1", &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    if (rc == SQLITE_OK) {
        rc = sqlite3_step(st);
    }
    if (rc == SQLITE_ROW) {
        status = job_state_parse((const char *)sqlite3_column_text(st, 0), out, err);
    } else if (rc == SQLITE_DONE) {
        status = bo_error_set(err, BO_ERR_NOT_FOUND, "job %s not found", id);
    } else {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "read job state");
    }
    job__store_release(store, st);
    return status;
}

bo_status job__store_key_lookup(job_store *store, const char *sql, const char *what,
                                const char *key, const char *hash, bool *found,
                                char out_id[JOB_ID_SIZE], bo_error *err) {
    *found = false;
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(store, sql, &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC);
    if (rc == SQLITE_OK) {
        rc = sqlite3_step(st);
    }
    if (rc == SQLITE_ROW) {
        const char *id = (const char *)sqlite3_column_text(st, 0);
        const char *stored = (const char *)sqlite3_column_text(st, 1);
        *found = true;
        (void)snprintf(out_id, JOB_ID_SIZE, "%s", id ? id : "");
        if (!stored || strcmp(stored, hash) != 0) {
            status = bo_error_set(err, BO_ERR_CONFLICT,
                                  "idempotency key '%.64s' was used for %s %s with a "
                                  "different body",
                                  key, what, out_id);
        }
    } else if (rc != SQLITE_DONE) {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "look up idempotency key");
    }
    job__store_release(store, st);
    return status;
}

bo_status job__store_check_depth(job_store *store, size_t max_depth, size_t n_new, bo_error *err) {
    if (max_depth == 0) {
        return BO_OK;
    }
    sqlite3_stmt *st = NULL;
    bo_status status =
        job__store_prepare(store, "SELECT count(*) FROM jobs WHERE state = 'queued'", &st, err);
    if (status != BO_OK) {
        return status;
    }
    int rc = sqlite3_step(st);
    if (rc == SQLITE_ROW) {
        sqlite3_int64 n = sqlite3_column_int64(st, 0);
        if (n >= 0 && (uint64_t)n + n_new > (uint64_t)max_depth) {
            status = bo_error_set(err, BO_ERR_LIMIT,
                                  "job queue is full (%lld queued, %zu more asked, limit %zu)",
                                  (long long)n, n_new, max_depth);
        }
    } else {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "count queued jobs");
    }
    job__store_release(store, st);
    return status;
}

bo_status job__store_insert_job(job_store *store, const char *spec_json, int priority,
                               const char *key, const char *hash, const char *batch_id,
                               int64_t batch_pos, char out_id[JOB_ID_SIZE], bo_error *err) {
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(
        store,
        "INSERT INTO jobs (id, created_at, updated_at, priority, spec_json, max_attempts,"
        " idempotency_key, body_hash, batch_id, batch_pos, seq)"
        " VALUES (?1, ?2, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, " JOB__NEXT_SEQ ")",
        &st, err);
    for (int tries = 0; status == BO_OK; ++tries) {
        status = job__store_random_id(out_id, err);
        if (status != BO_OK) {
            break;
        }
        int rc = sqlite3_bind_text(st, 1, out_id, -1, SQLITE_STATIC);
        rc = rc ? rc : sqlite3_bind_int64(st, 2, job__store_now_ms());
        rc = rc ? rc : sqlite3_bind_int(st, 3, priority);
        rc = rc ? rc : sqlite3_bind_text(st, 4, spec_json, -1, SQLITE_STATIC);
        rc = rc ? rc : sqlite3_bind_int(st, 5, store->opts.max_attempts);
        rc = rc ? rc : sqlite3_bind_text(st, 6, key, -1, SQLITE_STATIC);
        rc = rc ? rc : sqlite3_bind_text(st, 7, hash, -1, SQLITE_STATIC);
        rc = rc ? rc : sqlite3_bind_text(st, 8, batch_id, -1, SQLITE_STATIC);
        rc = rc ? rc
                : (batch_id ? sqlite3_bind_int64(st, 9, batch_pos) : sqlite3_bind_null(st, 9));
        rc = rc ? rc : sqlite3_step(st);
        if (rc == SQLITE_DONE) {
            break;
        }
        if (rc == SQLITE_CONSTRAINT_UNIQUE && tries < 4) {
            (void)sqlite3_reset(st); /* an id collision: draw another */
            continue;
        }
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "insert job");
    }
    job__store_release(store, st);
    return status;
}

bo_status job__sq_submit(job_store *store, const char *spec_json, int priority,
                         const char *idempotency_key, const char *body_hash,
                         size_t max_queue_depth, char out_id[JOB_ID_SIZE], bool *replayed,
                         bo_error *err) {
    bo_status st = job__store_begin(store, err);
    bool found = false;
    if (st == BO_OK && idempotency_key) {
        st = job__store_key_lookup(store,
                                   "SELECT id, body_hash FROM jobs WHERE idempotency_key = ?1",
                                   "job", idempotency_key, body_hash, &found, out_id, err);
    }
    if (st == BO_OK && !found) {
        st = job__store_check_depth(store, max_queue_depth, 1, err);
        if (st == BO_OK) {
            st = job__store_insert_job(store, spec_json, priority, idempotency_key, body_hash,
                                       NULL, 0, out_id, err);
        }
    }
    if (st == BO_OK) {
        st = job__store_commit(store, err);
    }
    *replayed = st == BO_OK && found;
    if (st != BO_OK) {
        job__store_rollback(store);
    }
    return st;
}

bo_status job__sq_get(job_store *store, const char *id, job_record **out, bo_error *err) {
    sqlite3_stmt *st = NULL;
    bo_status status = job__store_prepare(
        store, "SELECT " JOB__RECORD_COLS " FROM jobs WHERE id = ?1", &st, err);
    if (status != BO_OK) {
        return status;
    }
    job_record *rec = malloc(sizeof *rec);
    int rc = rec ? sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC) : SQLITE_NOMEM;
    if (rc == SQLITE_OK) {
        rc = sqlite3_step(st);
    }
    if (rc == SQLITE_ROW) {
        status = job__store_read_record(st, rec, err);
    } else if (rc == SQLITE_DONE) {
        status = bo_error_set(err, BO_ERR_NOT_FOUND, "job %s not found", id);
    } else {
        status = job__store_sql_fail(err, JOB__SQ(store)->db, rc, "read job");
    }
    job__store_release(store, st);
    if (status != BO_OK) {
        free(rec);
        return status;
    }
    *out = rec;
    return BO_OK;
}

const job_store_backend job__sqlite_backend = {
    .name = "sqlite",
    .close = job__sq_close,
    .submit = job__sq_submit,
    .get = job__sq_get,
    .claim = job__sq_claim,
    .set_progress = job__sq_set_progress,
    .heartbeat = job__sq_heartbeat,
    .renew_leases = job__sq_renew_leases,
    .finish_with_artifacts = job__sq_finish_with_artifacts,
    .cancel = job__sq_cancel,
    .recover = job__sq_recover,
    .requeue_running = job__sq_requeue_running,
    .list = job__sq_list,
    .add_artifact = job__sq_add_artifact,
    .list_artifacts = job__sq_list_artifacts,
    .count_by_state = job__sq_count_by_state,
    .get_version = job__sq_get_version,
    .get_artifact = job__sq_get_artifact,
    .submit_batch = job__sq_submit_batch,
    .get_batch = job__sq_get_batch,
    .list_expirable = job__sq_list_expirable,
    .expire_artifacts = job__sq_expire_artifacts,
    .is_expired = job__sq_is_expired,
    .scene_in_use = job__sq_scene_in_use,
    .lock_node = job__sq_lock_node,
};
