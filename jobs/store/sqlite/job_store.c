/* The job store: connection set-up, shared helpers, submit and get. The schema is in
 * job_store_schema.c; the state
 * transitions, listing and artifacts are in job_store_queue.c. */
#include "job_store_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static const char *const state_names[JOB_STATE_COUNT] = {
    "queued", "running", "cancel_requested", "succeeded", "failed", "canceled",
};

const char *job_state_name(job_state state) {
    return (unsigned)state < JOB_STATE_COUNT ? state_names[state] : "?";
}

bo_status job_state_parse(const char *name, job_state *out, bo_error *err) {
    for (int i = 0; name && i < JOB_STATE_COUNT; ++i) {
        if (strcmp(name, state_names[i]) == 0) {
            *out = (job_state)i;
            return BO_OK;
        }
    }
    return bo_error_set(err, BO_ERR_INVALID_ARG, "unknown job state '%.40s'",
                        name ? name : "(null)");
}

bool job_state_is_terminal(job_state state) {
    return state == JOB_STATE_SUCCEEDED || state == JOB_STATE_FAILED || state == JOB_STATE_CANCELED;
}

bool job_id_is_valid(const char *id) {
    if (!id) {
        return false;
    }
    for (size_t i = 0; i < JOB_ID_LEN; ++i) {
        char c = id[i];
        if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) {
            return false; /* also stops at a short string's terminator */
        }
    }
    return id[JOB_ID_LEN] == '\0';
}

void job_store_options_defaults(job_store_options *opts) {
    opts->busy_timeout_ms = 5000;
    opts->max_attempts = 3;
    opts->sync_full = true;
}

bo_status job__store_sql_fail(bo_error *err, sqlite3 *db, int rc, const char *op) {
    bo_status st = (rc & 0xff) == SQLITE_NOMEM ? BO_ERR_NOMEM : BO_ERR_IO;
    const char *msg = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
    return bo_error_set(err, st, "job store: %s: %s (sqlite %d)", op, msg, rc);
}

bo_status job__store_check_id(const char *id, bo_error *err) {
    if (job_id_is_valid(id)) {
        return BO_OK;
    }
    return bo_error_set(err, BO_ERR_INVALID_ARG,
                        "job id '%.32s' is not %d lowercase hex characters", id ? id : "(null)",
                        JOB_ID_LEN);
}

int64_t job__store_now_ms(void) {
    struct timespec ts;
    if (clock_gettime(CLOCK_REALTIME, &ts) != 0) {
        return 0;
    }
    return (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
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
        status = job__store_sql_fail(err, store->db, rc, op);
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
    if (!sqlite3_get_autocommit(store->db)) {
        (void)sqlite3_exec(store->db, "ROLLBACK", NULL, NULL, NULL);
    }
}

bo_status job__store_prepare(job_store *store, const char *sql, sqlite3_stmt **out, bo_error *err) {
    *out = NULL;
    job__stmt_slot *free_slot = NULL;
    for (size_t i = 0; i < JOB__STMT_CACHE_SIZE; ++i) {
        job__stmt_slot *s = &store->cache[i];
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
        keep = store->cache[i].sql != sql;
    }
    int rc =
        sqlite3_prepare_v3(store->db, sql, -1, keep ? SQLITE_PREPARE_PERSISTENT : 0, out, NULL);
    if (rc != SQLITE_OK) {
        sqlite3_finalize(*out);
        *out = NULL;
        return job__store_sql_fail(err, store->db, rc, "prepare");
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
        job__stmt_slot *s = &store->cache[i];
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

/* The connection settings: busy timeout, WAL (checked), synchronous, foreign keys. */
static bo_status configure(job_store *store, bo_error *err) {
    char mode[16];
    int rc = sqlite3_extended_result_codes(store->db, 1);
    rc = rc ? rc : sqlite3_busy_timeout(store->db, store->opts.busy_timeout_ms);
    if (rc != SQLITE_OK) {
        return job__store_sql_fail(err, store->db, rc, "busy_timeout");
    }
    bo_status st =
        job__store_pragma_text(store->db, "PRAGMA journal_mode = WAL", mode, sizeof mode, err);
    if (st == BO_OK && strcmp(mode, "wal") != 0) {
        st = bo_error_set(err, BO_ERR_IO, "job store: journal_mode is '%s', not 'wal'", mode);
    }
    if (st == BO_OK) {
        /* FULL: in WAL mode every commit fsyncs the log before it returns, so a job the
         * daemon acknowledged (202) survives a power loss, not only a crash of the process
         * (NORMAL would lose the last commits). The price per submission is measured in
         * bench/service.py, which runs both (bvhoptd --sync normal). */
        st = job__store_exec(store->db,
                             store->opts.sync_full
                                 ? "PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON"
                                 : "PRAGMA synchronous = NORMAL; PRAGMA foreign_keys = ON",
                             "pragmas", err);
    }
    return st;
}

bo_status job_store_open(const char *path, const job_store_options *opts, job_store **out,
                         bo_error *err) {
    *out = NULL;
    job_store_options o;
    job_store_options_defaults(&o);
    if (opts) {
        o = *opts;
    }
    if (!path || !*path || o.busy_timeout_ms < 0 || o.max_attempts < 1) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "job store: bad open arguments (path '%s', busy_timeout_ms %d, "
                            "max_attempts %d)",
                            path ? path : "(null)", o.busy_timeout_ms, o.max_attempts);
    }
    job_store *store = calloc(1, sizeof *store);
    if (!store) {
        return bo_error_set(err, BO_ERR_NOMEM, "job store: out of memory opening '%s'", path);
    }
    store->opts = o;
    bo_status st = BO_OK;
    int rc = sqlite3_open_v2(path, &store->db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, NULL);
    if (rc != SQLITE_OK) {
        st = job__store_sql_fail(err, store->db, rc, "open");
    }
    if (st == BO_OK) {
        st = configure(store, err);
    }
    if (st == BO_OK) {
        st = job__store_schema_ensure(store, err);
    }
    if (st != BO_OK) {
        bo_error_prefix(err, "'%s': ", path);
        job_store_close(store);
        return st;
    }
    *out = store;
    return BO_OK;
}

void job_store_close(job_store *store) {
    if (!store) {
        return;
    }
    for (size_t i = 0; i < JOB__STMT_CACHE_SIZE; ++i) {
        sqlite3_finalize(store->cache[i].st); /* NULL-safe; every other one is released */
    }
    (void)sqlite3_close_v2(store->db);
    free(store);
}

void job__record_clear(job_record *rec) {
    free(rec->spec_json);
    free(rec->reason);
    free(rec->phase);
    free(rec->idempotency_key);
    free(rec->body_hash);
    free(rec->batch_id);
    memset(rec, 0, sizeof *rec);
}

void job_record_free(job_record *rec) {
    if (rec) {
        job__record_clear(rec);
        free(rec);
    }
}

void job_record_array_free(job_record *recs, size_t n) {
    if (!recs) {
        return;
    }
    for (size_t i = 0; i < n; ++i) {
        job__record_clear(&recs[i]);
    }
    free(recs);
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
        status = job__store_sql_fail(err, store->db, rc, "read job state");
    }
    job__store_release(store, st);
    return status;
}

bo_status job__store_random_id(char out[JOB_ID_SIZE], bo_error *err) {
    unsigned char bytes[JOB_ID_LEN / 2];
    int fd = open("/dev/urandom", O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        int e = errno;
        bo_status st = bo_error_set(err, BO_ERR_IO, "cannot open '/dev/urandom': %s", strerror(e));
        if (err) {
            err->saved_errno = e;
        }
        return st;
    }
    ssize_t n = read(fd, bytes, sizeof bytes);
    int e = errno;
    (void)close(fd);
    if (n != (ssize_t)sizeof bytes) {
        return bo_error_set(err, BO_ERR_IO, "cannot read '/dev/urandom': %s",
                            n < 0 ? strerror(e) : "short read");
    }
    static const char hex[] = "0123456789abcdef";
    for (size_t i = 0; i < sizeof bytes; ++i) {
        out[2 * i] = hex[bytes[i] >> 4];
        out[2 * i + 1] = hex[bytes[i] & 15];
    }
    out[JOB_ID_LEN] = '\0';
    return BO_OK;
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
        status = job__store_sql_fail(err, store->db, rc, "look up idempotency key");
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
        status = job__store_sql_fail(err, store->db, rc, "count queued jobs");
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
        status = job__store_sql_fail(err, store->db, rc, "insert job");
    }
    job__store_release(store, st);
    return status;
}

bo_status job_store_submit(job_store *store, const char *spec_json, int priority,
                           const char *idempotency_key, const char *body_hash,
                           size_t max_queue_depth, char out_id[JOB_ID_SIZE], bool *replayed,
                           bo_error *err) {
    out_id[0] = '\0';
    if (replayed != NULL) {
        *replayed = false;
    }
    if (!spec_json || !*spec_json) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "job spec is empty");
    }
    if (priority < JOB_PRIORITY_MIN || priority > JOB_PRIORITY_MAX) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "priority %d is outside %d-%d", priority,
                            JOB_PRIORITY_MIN, JOB_PRIORITY_MAX);
    }
    if (idempotency_key && (!*idempotency_key || !body_hash || !*body_hash)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "an idempotency key must be non-empty and come with a body hash");
    }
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
    if (st == BO_OK && replayed != NULL) {
        *replayed = found;
    }
    if (st != BO_OK) {
        job__store_rollback(store);
        if (st != BO_ERR_CONFLICT) {
            out_id[0] = '\0';
        }
    }
    return st;
}

bo_status job_store_get(job_store *store, const char *id, job_record **out, bo_error *err) {
    *out = NULL;
    bo_status status = job__store_check_id(id, err);
    sqlite3_stmt *st = NULL;
    if (status == BO_OK) {
        status = job__store_prepare(store, "SELECT " JOB__RECORD_COLS " FROM jobs WHERE id = ?1",
                                    &st, err);
    }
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
        status = job__store_sql_fail(err, store->db, rc, "read job");
    }
    job__store_release(store, st);
    if (status != BO_OK) {
        free(rec);
        return status;
    }
    *out = rec;
    return BO_OK;
}
