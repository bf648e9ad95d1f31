/* The job store's PostgreSQL back end: the connection (open with timeouts, session settings,
 * the node lock, reset after a lost connection), statement and column helpers, submit and
 * get, and the back-end table.
 * The schema is in job_store_pg_schema.c, the state transitions in job_store_pg_queue.c,
 * the read-only queries in job_store_pg_query.c, batches and retention in their own files,
 * what a location may show of itself in job_store_pg_location.c.
 *
 * One connection per job_store, used by one thread at a time (as with SQLite); several
 * daemons on several machines share one database, so every decision that two connections
 * could race for is taken by the database: row locks (claim with SKIP LOCKED, FOR UPDATE
 * before a state check), and one advisory lock that orders submissions. */
#include "job_store_pg_internal.h"

#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void job__pg_param_text(job__pg_params *p, const char *s) {
    if (p->n < JOB__PG_MAX_PARAMS) {
        p->v[p->n++] = s;
    }
}

void job__pg_param_i64(job__pg_params *p, int64_t v) {
    if (p->n < JOB__PG_MAX_PARAMS) {
        (void)snprintf(p->buf[p->n], sizeof p->buf[p->n], "%" PRId64, v);
        p->v[p->n] = p->buf[p->n];
        p->n++;
    }
}

void job__pg_param_f64(job__pg_params *p, double v) {
    if (p->n < JOB__PG_MAX_PARAMS) {
        /* 17 significant digits: the value the server stores is the one we hold. */
        (void)snprintf(p->buf[p->n], sizeof p->buf[p->n], "%.17g", v);
        p->v[p->n] = p->buf[p->n];
        p->n++;
    }
}

/* BO_ERR_IO "job store: <op>: <libpq's connection message>", without the password. */
static bo_status conn_fail(job_store *store, const char *location, const char *op, bo_error *err) {
    PGconn *conn = JOB__PG(store)->conn;
    char msg[BO_ERROR_MESSAGE_MAX];
    job__pg_scrub(msg, sizeof msg, PQerrorMessage(conn), location, PQpass(conn));
    return bo_error_set(err, BO_ERR_IO, "job store: %s: %s", op,
                        msg[0] ? msg : "the connection to the server was lost");
}

/* libpq's default prints the server's notices and warnings on stderr; library code never
 * prints, and none of them changes what a statement returned. */
static void ignore_notice(void *arg, const char *message) {
    (void)arg;
    (void)message;
}

/* A statement runs at most this long (unless the server or the URI say otherwise). */
#define STATEMENT_TIMEOUT_MS 60000LL

/* The session advisory lock on pg->node (job_store_lock_node). Its key is a hash of the
 * name in the single-bigint key space the schema and submit locks use too: a clash would
 * need one of 2^64 values. */
static bo_status take_node_lock(job_store *store, bo_error *err) {
    job__pg *pg = JOB__PG(store);
    job__pg_params p = {0};
    job__pg_param_text(&p, pg->node);
    PGresult *res = NULL;
    bo_status st = job__pg_run(store,
                               "SELECT pg_try_advisory_lock(hashtextextended('bvhopt node ' || $1,"
                               " 0))",
                               &p, &res, "take the node lock", err);
    if (st == BO_OK && !job__pg_bool(res, 0, 0)) {
        st = bo_error_set(err, BO_ERR_CONFLICT, JOB__NODE_LOCK_HELD, pg->node);
    }
    PQclear(res);
    return st;
}

/* The per-session settings, after a connect and after every reset (a new session): the
 * node lock too, once taken. */
static bo_status session_setup(job_store *store, bo_error *err) {
    if (PQsetClientEncoding(JOB__PG(store)->conn, "UTF8") != 0) {
        return conn_fail(store, NULL, "set client encoding", err);
    }
    bo_status st = BO_OK;
    if (!store->opts.sync_full) {
        /* As SQLite's NORMAL: a commit may be lost to a crash of the server, never
         * half-applied. With sync_full the server's own setting stands (on, or stricter). */
        st = job__pg_run(store, "SELECT set_config('synchronous_commit', 'off', false)",
                         &(job__pg_params){0}, NULL, "set synchronous_commit", err);
    }
    /* busy_timeout_ms bounds a lock wait as it does in SQLite (a row another connection
     * holds, the submit lock); 0 would mean "no limit" to the server, so 0 keeps its
     * default. */
    if (st == BO_OK && store->opts.busy_timeout_ms > 0) {
        job__pg_params p = {0};
        char ms[32];
        (void)snprintf(ms, sizeof ms, "%dms", store->opts.busy_timeout_ms);
        job__pg_param_text(&p, ms);
        st = job__pg_run(store, "SELECT set_config('lock_timeout', $1, false)", &p, NULL,
                         "set lock_timeout", err);
    }
    /* Where nobody chose (source 'default': not the server's file, the role, the database,
     * nor the URI's options=-c ...): statement_timeout, so that no statement holds a
     * worker or the lease keeper for ever, and longer than a lock wait may take; and the
     * server's keepalives, so that the session of a daemon whose machine is gone ends
     * within about 25 s (with it, its node lock) instead of the system's two hours. */
    if (st == BO_OK) {
        long long busy2 = 2LL * store->opts.busy_timeout_ms;
        job__pg_params p = {0};
        char ms[32];
        (void)snprintf(ms, sizeof ms, "%lldms",
                       busy2 > STATEMENT_TIMEOUT_MS ? busy2 : STATEMENT_TIMEOUT_MS);
        job__pg_param_text(&p, ms);
        st = job__pg_run(store,
                         "SELECT set_config(s.name, d.value, false) FROM pg_settings s"
                         " JOIN (VALUES ('statement_timeout', $1), ('tcp_keepalives_idle', '10'),"
                         "  ('tcp_keepalives_interval', '5'), ('tcp_keepalives_count', '3'))"
                         "  AS d (name, value) ON s.name = d.name"
                         " WHERE s.source = 'default'",
                         &p, NULL, "set the session's timeouts", err);
    }
    if (st == BO_OK && JOB__PG(store)->node[0] != '\0') {
        /* A new session: the old one's lock went with it. Lost to another daemon, the
         * claim is no longer this connection's (job_store_lock_node may try again). */
        st = take_node_lock(store, err);
        if (st == BO_ERR_CONFLICT) {
            JOB__PG(store)->node[0] = '\0';
        }
    }
    return st;
}

bo_status job__pg_run(job_store *store, const char *sql, const job__pg_params *p, PGresult **out,
                      const char *op, bo_error *err) {
    job__pg *pg = JOB__PG(store);
    pg->sqlstate[0] = '\0';
    if (out) {
        *out = NULL;
    }
    if (PQstatus(pg->conn) == CONNECTION_BAD) {
        if (pg->in_txn) {
            return bo_error_set(err, BO_ERR_IO,
                                "job store: %s: the connection to the server was lost inside "
                                "a transaction",
                                op);
        }
        /* The server restarted or the network dropped since the last statement: one new
         * session, then the statement runs as if nothing happened. */
        PQreset(pg->conn);
        if (PQstatus(pg->conn) != CONNECTION_OK) {
            return conn_fail(store, NULL, op, err);
        }
        bo_status st = session_setup(store, err);
        if (st != BO_OK) {
            return st;
        }
    }
    /* Several statements in one string only for the schema, which has no parameters. */
    PGresult *res =
        p ? PQexecParams(pg->conn, sql, p->n, NULL, p->v, NULL, NULL, 0) : PQexec(pg->conn, sql);
    ExecStatusType rs = res ? PQresultStatus(res) : PGRES_FATAL_ERROR;
    if (rs == PGRES_COMMAND_OK || rs == PGRES_TUPLES_OK) {
        if (out) {
            *out = res;
        } else {
            PQclear(res);
        }
        return BO_OK;
    }
    const char *code = res ? PQresultErrorField(res, PG_DIAG_SQLSTATE) : NULL;
    (void)snprintf(pg->sqlstate, sizeof pg->sqlstate, "%s", code ? code : "");
    const char *primary = res ? PQresultErrorField(res, PG_DIAG_MESSAGE_PRIMARY) : NULL;
    char msg[BO_ERROR_MESSAGE_MAX];
    job__pg_scrub(msg, sizeof msg, primary && *primary ? primary : PQerrorMessage(pg->conn), NULL,
                  PQpass(pg->conn));
    PQclear(res);
    /* 53200: out_of_memory on the server; a NULL result: libpq could not allocate one or
     * could not send (the connection, reported by its message). */
    bo_status st = strcmp(pg->sqlstate, "53200") == 0 ? BO_ERR_NOMEM : BO_ERR_IO;
    if (pg->sqlstate[0]) {
        return bo_error_set(err, st, "job store: %s: %s (sqlstate %s)", op, msg, pg->sqlstate);
    }
    return bo_error_set(err, st, "job store: %s: %s", op, msg[0] ? msg : "no result");
}

bo_status job__pg_exec_count(job_store *store, const char *sql, const job__pg_params *p,
                             size_t *n_changed, const char *op, bo_error *err) {
    PGresult *res = NULL;
    bo_status st = job__pg_run(store, sql, p, &res, op, err);
    if (st == BO_OK && n_changed) {
        *n_changed = (size_t)strtoull(PQcmdTuples(res), NULL, 10);
    }
    PQclear(res);
    return st;
}

/* Whether the session is inside a transaction block, or may be (a command in flight). */
static bool in_transaction(const PGconn *conn) {
    PGTransactionStatusType ts = PQtransactionStatus(conn);
    return ts == PQTRANS_INTRANS || ts == PQTRANS_INERROR || ts == PQTRANS_ACTIVE;
}

bo_status job__pg_begin(job_store *store, bool snapshot, bo_error *err) {
    bo_status st =
        job__pg_run(store, snapshot ? "BEGIN ISOLATION LEVEL REPEATABLE READ, READ ONLY" : "BEGIN",
                    NULL, NULL, "begin transaction", err);
    JOB__PG(store)->in_txn = st == BO_OK;
    return st;
}

bo_status job__pg_commit(job_store *store, bo_error *err) {
    PGresult *res = NULL;
    bo_status st = job__pg_run(store, "COMMIT", NULL, &res, "commit", err);
    /* The session says whether the transaction ended: a COMMIT whose reply never came
     * (not sent, or lost on a connection libpq still holds) may have left it open, and
     * the caller's rollback must then end it. */
    JOB__PG(store)->in_txn = in_transaction(JOB__PG(store)->conn);
    /* COMMIT of a transaction that had failed answers ROLLBACK: report it as the failure
     * it is (every caller rolls back on a failed statement, so this is a safety net). */
    if (st == BO_OK && strcmp(PQcmdStatus(res), "COMMIT") != 0) {
        st = bo_error_set(err, BO_ERR_IO, "job store: commit: the transaction was rolled back");
    }
    PQclear(res);
    return st;
}

void job__pg_rollback(job_store *store) {
    job__pg *pg = JOB__PG(store);
    if ((pg->in_txn || in_transaction(pg->conn)) && PQstatus(pg->conn) == CONNECTION_OK) {
        PQclear(PQexec(pg->conn, "ROLLBACK"));
    }
    pg->in_txn = false;
}

bool job__pg_retryable(const job_store *store) {
    const char *s = JOB__PG(store)->sqlstate;
    return strcmp(s, "40P01") == 0 || strcmp(s, "40001") == 0;
}

char *job__pg_dup(const PGresult *res, int row, int col, bool *ok) {
    if (PQgetisnull(res, row, col)) {
        return NULL;
    }
    char *s = job__store_strndup(PQgetvalue(res, row, col), (size_t)PQgetlength(res, row, col));
    if (s == NULL) {
        *ok = false;
    }
    return s;
}

int64_t job__pg_i64(const PGresult *res, int row, int col) {
    return PQgetisnull(res, row, col) ? 0 : (int64_t)strtoll(PQgetvalue(res, row, col), NULL, 10);
}

double job__pg_f64(const PGresult *res, int row, int col) {
    return PQgetisnull(res, row, col) ? 0.0 : strtod(PQgetvalue(res, row, col), NULL);
}

bool job__pg_bool(const PGresult *res, int row, int col) {
    return !PQgetisnull(res, row, col) && PQgetvalue(res, row, col)[0] == 't';
}

bo_status job__pg_read_record(const PGresult *res, int row, job_record *rec, bo_error *err) {
    memset(rec, 0, sizeof *rec);
    (void)snprintf(rec->id, sizeof rec->id, "%s", PQgetvalue(res, row, 0));
    rec->created_at = job__pg_i64(res, row, 1);
    rec->updated_at = job__pg_i64(res, row, 2);
    rec->priority = (int)job__pg_i64(res, row, 3);
    bool ok = true;
    rec->spec_json = job__pg_dup(res, row, 4, &ok);
    const char *state = PQgetvalue(res, row, 5);
    rec->reason = job__pg_dup(res, row, 6, &ok);
    rec->attempt = (int)job__pg_i64(res, row, 7);
    rec->max_attempts = (int)job__pg_i64(res, row, 8);
    rec->version = job__pg_i64(res, row, 9);
    rec->phase = job__pg_dup(res, row, 10, &ok);
    rec->progress = job__pg_f64(res, row, 11);
    rec->idempotency_key = job__pg_dup(res, row, 12, &ok);
    rec->body_hash = job__pg_dup(res, row, 13, &ok);
    rec->seq = job__pg_i64(res, row, 14);
    rec->artifacts_expired = job__pg_bool(res, row, 15);
    rec->batch_id = job__pg_dup(res, row, 16, &ok);
    rec->owner = job__pg_dup(res, row, 17, &ok);
    rec->lease_until = job__pg_i64(res, row, 18);
    bo_status status = BO_OK;
    if (!ok || !rec->spec_json) {
        status =
            bo_error_set(err, BO_ERR_NOMEM, "job store: out of memory reading job %s", rec->id);
    } else {
        status = job_state_parse(state, &rec->state, err);
    }
    if (status != BO_OK) {
        job__record_clear(rec);
    }
    return status;
}

bo_status job__pg_read_records(const PGresult *res, job_record **out, size_t *n_out,
                               bo_error *err) {
    *out = NULL;
    *n_out = 0;
    size_t rows = (size_t)PQntuples(res);
    job_record *recs = calloc(rows ? rows : 1, sizeof *recs);
    if (recs == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "job store: out of memory for %zu jobs", rows);
    }
    size_t n = 0;
    bo_status st = BO_OK;
    while (n < rows) {
        st = job__pg_read_record(res, (int)n, &recs[n], err);
        if (st != BO_OK) {
            job_record_array_free(recs, n); /* the failed one holds nothing */
            return st;
        }
        ++n;
    }
    *out = recs;
    *n_out = n;
    return BO_OK;
}

bo_status job__pg_state_of(job_store *store, const char *id, bool lock, job_state *out,
                           bo_error *err) {
    job__pg_params p = {0};
    job__pg_param_text(&p, id);
    PGresult *res = NULL;
    bo_status st = job__pg_run(store,
                               lock ? "SELECT state FROM jobs WHERE id = $1 FOR UPDATE"
                                    : "SELECT state FROM jobs WHERE id = $1",
                               &p, &res, "read job state", err);
    if (st == BO_OK && PQntuples(res) == 0) {
        st = bo_error_set(err, BO_ERR_NOT_FOUND, "job %s not found", id);
    } else if (st == BO_OK) {
        st = job_state_parse(PQgetvalue(res, 0, 0), out, err);
    }
    PQclear(res);
    return st;
}

bo_status job__pg_lock_submit(job_store *store, bo_error *err) {
    return job__pg_run(store, "SELECT pg_advisory_xact_lock(" JOB__PG_LOCK_SUBMIT ")", NULL, NULL,
                       "take the submit lock", err);
}

bo_status job__pg_key_lookup(job_store *store, const char *sql, const char *what, const char *key,
                             const char *hash, bool *found, char out_id[JOB_ID_SIZE],
                             bo_error *err) {
    *found = false;
    job__pg_params p = {0};
    job__pg_param_text(&p, key);
    PGresult *res = NULL;
    bo_status st = job__pg_run(store, sql, &p, &res, "look up idempotency key", err);
    if (st == BO_OK && PQntuples(res) > 0) {
        *found = true;
        (void)snprintf(out_id, JOB_ID_SIZE, "%s", PQgetvalue(res, 0, 0));
        if (PQgetisnull(res, 0, 1) || strcmp(PQgetvalue(res, 0, 1), hash) != 0) {
            st = bo_error_set(err, BO_ERR_CONFLICT,
                              "idempotency key '%.64s' was used for %s %s with a different body",
                              key, what, out_id);
        }
    }
    PQclear(res);
    return st;
}

bo_status job__pg_check_depth(job_store *store, size_t max_depth, size_t n_new, bo_error *err) {
    if (max_depth == 0) {
        return BO_OK;
    }
    PGresult *res = NULL;
    bo_status st = job__pg_run(store, "SELECT count(*) FROM jobs WHERE state = 'queued'",
                               &(job__pg_params){0}, &res, "count queued jobs", err);
    if (st == BO_OK) {
        int64_t n = job__pg_i64(res, 0, 0);
        if (n >= 0 && (uint64_t)n + n_new > (uint64_t)max_depth) {
            st = bo_error_set(err, BO_ERR_LIMIT,
                              "job queue is full (%" PRId64 " queued, %zu more asked, limit %zu)",
                              n, n_new, max_depth);
        }
    }
    PQclear(res);
    return st;
}

bo_status job__pg_insert_job(job_store *store, const char *spec_json, int priority, const char *key,
                             const char *hash, const char *batch_id, int64_t batch_pos,
                             char out_id[JOB_ID_SIZE], bo_error *err) {
    /* The submit lock is held: max(seq) + 1 is not drawn by anyone else until we commit. */
    static const char sql[] =
        "INSERT INTO jobs (id, created_at, updated_at, priority, spec_json, max_attempts,"
        " idempotency_key, body_hash, batch_id, batch_pos, seq)"
        " VALUES ($1, $2, $2, $3, $4, $5, $6, $7, $8, $9,"
        "  (SELECT coalesce(max(seq), 0) + 1 FROM jobs))"
        " ON CONFLICT (id) DO NOTHING";
    bo_status st = BO_OK;
    for (int tries = 0; st == BO_OK; ++tries) {
        st = job__store_random_id(out_id, err);
        if (st != BO_OK) {
            break;
        }
        job__pg_params p = {0};
        job__pg_param_text(&p, out_id);
        job__pg_param_i64(&p, job__store_now_ms());
        job__pg_param_i64(&p, priority);
        job__pg_param_text(&p, spec_json);
        job__pg_param_i64(&p, store->opts.max_attempts);
        job__pg_param_text(&p, key);
        job__pg_param_text(&p, hash);
        job__pg_param_text(&p, batch_id);
        if (batch_id) {
            job__pg_param_i64(&p, batch_pos);
        } else {
            job__pg_param_text(&p, NULL);
        }
        size_t n = 0;
        st = job__pg_exec_count(store, sql, &p, &n, "insert job", err);
        if (st == BO_OK && n == 1) {
            break;
        }
        if (st == BO_OK && tries >= 4) {
            st = bo_error_set(err, BO_ERR_INTERNAL, "job store: 5 random job ids in a row taken");
        }
    }
    if (st != BO_OK) {
        out_id[0] = '\0';
    }
    return st;
}

bo_status job__pg_submit(job_store *store, const char *spec_json, int priority, const char *key,
                         const char *hash, size_t max_depth, char out_id[JOB_ID_SIZE],
                         bool *replayed, bo_error *err) {
    bool found = false;
    bo_status st = job__pg_begin(store, false, err);
    if (st == BO_OK) {
        st = job__pg_lock_submit(store, err);
    }
    if (st == BO_OK && key) {
        st = job__pg_key_lookup(store, "SELECT id, body_hash FROM jobs WHERE idempotency_key = $1",
                                "job", key, hash, &found, out_id, err);
    }
    if (st == BO_OK && !found) {
        st = job__pg_check_depth(store, max_depth, 1, err);
        if (st == BO_OK) {
            st = job__pg_insert_job(store, spec_json, priority, key, hash, NULL, 0, out_id, err);
        }
    }
    if (st == BO_OK) {
        st = job__pg_commit(store, err);
    }
    *replayed = st == BO_OK && found;
    if (st != BO_OK) {
        job__pg_rollback(store);
    }
    return st;
}

bo_status job__pg_get(job_store *store, const char *id, job_record **out, bo_error *err) {
    job__pg_params p = {0};
    job__pg_param_text(&p, id);
    PGresult *res = NULL;
    bo_status st = job__pg_run(store, "SELECT " JOB__RECORD_COLS " FROM jobs WHERE id = $1", &p,
                               &res, "read job", err);
    job_record *rec = NULL;
    if (st == BO_OK && PQntuples(res) == 0) {
        st = bo_error_set(err, BO_ERR_NOT_FOUND, "job %s not found", id);
    } else if (st == BO_OK) {
        rec = malloc(sizeof *rec);
        st = rec ? job__pg_read_record(res, 0, rec, err)
                 : bo_error_set(err, BO_ERR_NOMEM, "job store: out of memory reading job %s", id);
    }
    PQclear(res);
    if (st != BO_OK) {
        free(rec);
        return st;
    }
    *out = rec;
    return BO_OK;
}

bo_status job__pg_open(job_store *store, const char *location, bo_error *err) {
    job__pg *pg = calloc(1, sizeof *pg);
    if (pg == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "job store: out of memory opening a store");
    }
    job__pg_describe_location(location, pg->where, sizeof pg->where);
    store->impl = pg;
    store->be = &job__pg_backend;
    /* expand_dbname: the location is a whole URI, whose values win over the timeouts
     * before it (libpq keeps a key's last value, and the URI's come where dbname is); the
     * fallback names us in pg_stat_activity unless the URI says otherwise. Without them a
     * silent network (no reset, no answer) holds a statement for as long as TCP retries
     * (15 minutes and more), and a connect for ever. */
    const char *keys[10], *vals[10];
    size_t k = 0;
    static const char *const timeouts[][2] = {
        {"connect_timeout", "10"},    {"keepalives", "1"},       {"keepalives_idle", "10"},
        {"keepalives_interval", "5"}, {"keepalives_count", "3"}, {"tcp_user_timeout", "30000"},
    };
    /* tcp_user_timeout (the last) came with libpq 12; an older one refuses a key it does
     * not know. */
    size_t n_timeouts = sizeof timeouts / sizeof timeouts[0] - (PQlibVersion() < 120000);
    for (size_t i = 0; i < n_timeouts; ++i) {
        keys[k] = timeouts[i][0];
        vals[k++] = timeouts[i][1];
    }
    keys[k] = "dbname";
    vals[k++] = location;
    keys[k] = "fallback_application_name";
    vals[k++] = "bvhopt";
    keys[k] = NULL;
    vals[k] = NULL;
    pg->conn = PQconnectdbParams(keys, vals, 1);
    bo_status st = BO_OK;
    if (pg->conn == NULL) {
        st = bo_error_set(err, BO_ERR_NOMEM, "job store: out of memory connecting");
    } else if (PQstatus(pg->conn) != CONNECTION_OK) {
        st = conn_fail(store, location, "cannot connect", err);
    } else {
        (void)PQsetNoticeProcessor(pg->conn, ignore_notice, NULL); /* kept across PQreset */
    }
    if (st == BO_OK) {
        st = session_setup(store, err);
    }
    if (st == BO_OK) {
        st = job__pg_schema_ensure(store, err);
    }
    if (st != BO_OK) {
        bo_error_prefix(err, "'%s': ", pg->where);
        job__pg_close(store);
    }
    return st;
}

bo_status job__pg_lock_node(job_store *store, const char *node, bo_error *err) {
    job__pg *pg = JOB__PG(store);
    if (pg->node[0] != '\0') {
        return BO_OK; /* this session holds it (a reset takes it again) */
    }
    (void)snprintf(pg->node, sizeof pg->node, "%s", node);
    bo_status st = take_node_lock(store, err);
    if (st != BO_OK) {
        pg->node[0] = '\0';
    }
    return st;
}

void job__pg_close(job_store *store) {
    job__pg *pg = JOB__PG(store);
    if (pg == NULL) {
        return;
    }
    PQfinish(pg->conn); /* NULL-safe */
    free(pg);
    store->impl = NULL;
}

const job_store_backend job__pg_backend = {
    .name = "postgresql",
    .close = job__pg_close,
    .submit = job__pg_submit,
    .get = job__pg_get,
    .claim = job__pg_claim,
    .set_progress = job__pg_set_progress,
    .heartbeat = job__pg_heartbeat,
    .renew_leases = job__pg_renew_leases,
    .finish_with_artifacts = job__pg_finish_with_artifacts,
    .cancel = job__pg_cancel,
    .recover = job__pg_recover,
    .requeue_running = job__pg_requeue_running,
    .list = job__pg_list,
    .add_artifact = job__pg_add_artifact,
    .list_artifacts = job__pg_list_artifacts,
    .count_by_state = job__pg_count_by_state,
    .get_version = job__pg_get_version,
    .get_artifact = job__pg_get_artifact,
    .submit_batch = job__pg_submit_batch,
    .get_batch = job__pg_get_batch,
    .list_expirable = job__pg_list_expirable,
    .expire_artifacts = job__pg_expire_artifacts,
    .is_expired = job__pg_is_expired,
    .scene_in_use = job__pg_scene_in_use,
    .lock_node = job__pg_lock_node,
};
