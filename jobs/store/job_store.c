/* The job store's public functions: the location picks a back end, every argument is
 * checked here once, and the back end does the rest (store_backend.h). States, ids,
 * records and the owner name are the same for every back end. */
#include "store_backend.h"

#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>
#include <unistd.h>

#define LIST_LIMIT_MAX 1000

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
    memset(opts, 0, sizeof *opts);
    opts->busy_timeout_ms = 5000;
    opts->max_attempts = 3;
    opts->sync_full = true;
    opts->lease_ms = JOB_LEASE_MS_DEFAULT;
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

/* n random bytes from /dev/urandom as 2n lowercase hex characters and a terminator. */
static bo_status random_hex(char *out, size_t n, bo_error *err) {
    unsigned char bytes[32];
    if (n > sizeof bytes) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "random_hex: %zu bytes asked", n);
    }
    int fd = open("/dev/urandom", O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        int e = errno;
        bo_status st = bo_error_set(err, BO_ERR_IO, "cannot open '/dev/urandom': %s", strerror(e));
        if (err) {
            err->saved_errno = e;
        }
        return st;
    }
    ssize_t got = read(fd, bytes, n);
    int e = errno;
    (void)close(fd);
    if (got != (ssize_t)n) {
        return bo_error_set(err, BO_ERR_IO, "cannot read '/dev/urandom': %s",
                            got < 0 ? strerror(e) : "short read");
    }
    static const char hex[] = "0123456789abcdef";
    for (size_t i = 0; i < n; ++i) {
        out[2 * i] = hex[bytes[i] >> 4];
        out[2 * i + 1] = hex[bytes[i] & 15];
    }
    out[2 * n] = '\0';
    return BO_OK;
}

bo_status job__store_random_id(char out[JOB_ID_SIZE], bo_error *err) {
    return random_hex(out, JOB_ID_LEN / 2, err);
}

char *job__store_strndup(const char *s, size_t n) {
    char *d = malloc(n + 1);
    if (d != NULL) {
        memcpy(d, s, n);
        d[n] = '\0';
    }
    return d;
}

void job__record_clear(job_record *rec) {
    free(rec->spec_json);
    free(rec->reason);
    free(rec->phase);
    free(rec->idempotency_key);
    free(rec->body_hash);
    free(rec->batch_id);
    free(rec->owner);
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

void job_artifact_clear(job_artifact *art) {
    if (art) {
        free(art->path);
        memset(art, 0, sizeof *art);
    }
}

void job_artifact_array_free(job_artifact *arts, size_t n) {
    for (size_t i = 0; arts != NULL && i < n; ++i) {
        job_artifact_clear(&arts[i]);
    }
    free(arts);
}

void job_batch_record_clear(job_batch_record *rec) {
    if (rec != NULL) {
        free(rec->record_json);
        free(rec->job_ids);
        memset(rec, 0, sizeof *rec);
    }
}

/* [A-Za-z0-9._-], 1 to max characters, not starting with '.'. */
static bool name_ok(const char *name, size_t max) {
    size_t n = name ? strlen(name) : 0;
    if (n == 0 || n > max || name[0] == '.') {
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

static bo_status artifact_args_ok(const char *id, const char *name, const char *path,
                                  int64_t bytes, const char *sha256, bo_error *err) {
    if (!name_ok(name, 63) || !path || !*path || bytes < 0 || !sha256_ok(sha256)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "job %s: bad artifact record (name '%.64s', %lld bytes, sha256 "
                            "'%.70s')",
                            id, name ? name : "(null)", (long long)bytes,
                            sha256 ? sha256 : "(null)");
    }
    return BO_OK;
}

static bo_status key_args_ok(const char *key, const char *hash, bo_error *err) {
    if (key && (!*key || !hash || !*hash)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "an idempotency key must be non-empty and come with a body hash");
    }
    return BO_OK;
}

bool job_store_node_is_valid(const char *node) {
    return name_ok(node, JOB_OWNER_SIZE - 1);
}

/* The process's instance id: drawn once, so that every connection of one process (its
 * HTTP threads and workers) is the same owner, and a restarted process is a new one. */
static char instance_id[17];
static pthread_once_t instance_once = PTHREAD_ONCE_INIT;

static void draw_instance_id(void) {
    if (random_hex(instance_id, 8, NULL) != BO_OK) {
        (void)snprintf(instance_id, sizeof instance_id, "p%ld", (long)getpid());
    }
}

/* store->owner and owner_prefix from opts.node (the host name when ""). */
static bo_status set_owner(job_store *store, bo_error *err) {
    char node[JOB_OWNER_SIZE];
    (void)snprintf(node, sizeof node, "%s", store->opts.node);
    if (node[0] == '\0' && gethostname(node, sizeof node) != 0) {
        (void)snprintf(node, sizeof node, "localhost");
    }
    node[sizeof node - 1] = '\0';
    if (!job_store_node_is_valid(node)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "job store: node name '%.64s' is not 1-63 characters of "
                            "[A-Za-z0-9._-]",
                            node);
    }
    (void)pthread_once(&instance_once, draw_instance_id);
    (void)snprintf(store->owner, sizeof store->owner, "%s/%s", node, instance_id);
    (void)snprintf(store->owner_prefix, sizeof store->owner_prefix, "%s/", node);
    return BO_OK;
}

/* True when location has a URI scheme (letters, digits, '+', '-', '.' before a ':') that
 * starts with "postgres" in any case: a PostgreSQL location, well formed or not, which may
 * hold a password and is never printed. "postgres.db" has none: a file name. */
static bool has_postgres_scheme(const char *location) {
    size_t n = 0;
    while ((location[n] >= 'a' && location[n] <= 'z') ||
           (location[n] >= 'A' && location[n] <= 'Z') ||
           (location[n] >= '0' && location[n] <= '9') || location[n] == '+' || location[n] == '-' ||
           location[n] == '.') {
        ++n;
    }
    return location[n] == ':' && n >= 8 && strncasecmp(location, "postgres", 8) == 0;
}

/* The two spellings libpq reads as a connection URI. */
static bool is_postgres_uri(const char *location) {
    return strncmp(location, "postgresql://", 13) == 0 || strncmp(location, "postgres://", 11) == 0;
}

bo_status job_store_open(const char *location, const job_store_options *opts, job_store **out,
                         bo_error *err) {
    *out = NULL;
    job_store_options o;
    job_store_options_defaults(&o);
    if (opts) {
        o = *opts;
    }
    if (!location || !*location || o.busy_timeout_ms < 0 || o.max_attempts < 1 ||
        o.lease_ms < 1) {
        bool secret = location && has_postgres_scheme(location);
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "job store: bad open arguments (location '%.200s', busy_timeout_ms "
                            "%d, max_attempts %d, lease_ms %d)",
                            !location ? "(null)"
                            : secret  ? "(a postgresql location, not shown)"
                                      : location,
                            o.busy_timeout_ms, o.max_attempts, o.lease_ms);
    }
    if (has_postgres_scheme(location) && !is_postgres_uri(location)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "job store: a PostgreSQL location starts with postgresql:// or "
                            "postgres:// (a libpq connection URI; a socket folder goes in "
                            "?host=/path), and this one does not");
    }
    job_store *store = calloc(1, sizeof *store);
    if (!store) {
        return bo_error_set(err, BO_ERR_NOMEM, "job store: out of memory opening a store");
    }
    store->opts = o;
    bo_status st = set_owner(store, err);
    if (st == BO_OK) {
        if (is_postgres_uri(location)) {
            st = job__pg_open(store, location, err);
        } else {
            st = job__sqlite_open(store, strncmp(location, "sqlite:", 7) == 0 ? location + 7
                                                                                 : location,
                                  err);
        }
    }
    if (st != BO_OK) {
        free(store);
        return st;
    }
    *out = store;
    return BO_OK;
}

void job_store_close(job_store *store) {
    if (store) {
        store->be->close(store);
        free(store->claims);
        free(store);
    }
}

int job__store_claimed_attempt(const job_store *store, const char *id) {
    for (size_t i = 0; i < store->n_claims; ++i) {
        if (strcmp(store->claims[i].id, id) == 0) {
            return store->claims[i].attempt;
        }
    }
    return 0;
}

/* Remembers (or updates) this connection's claim of id at attempt. Out of memory leaves
 * the claim unremembered: the checks then fall back to the owner alone. */
static void remember_claim(job_store *store, const char *id, int attempt) {
    for (size_t i = 0; i < store->n_claims; ++i) {
        if (strcmp(store->claims[i].id, id) == 0) {
            store->claims[i].attempt = attempt;
            return;
        }
    }
    if (store->n_claims == store->cap_claims) {
        size_t cap = store->cap_claims ? 2 * store->cap_claims : 4;
        job__claim *grown = realloc(store->claims, cap * sizeof *grown);
        if (grown == NULL) {
            return;
        }
        store->claims = grown;
        store->cap_claims = cap;
    }
    job__claim *c = &store->claims[store->n_claims++];
    (void)snprintf(c->id, sizeof c->id, "%s", id);
    c->attempt = attempt;
}

static void forget_claim(job_store *store, const char *id) {
    for (size_t i = 0; i < store->n_claims; ++i) {
        if (strcmp(store->claims[i].id, id) == 0) {
            store->claims[i] = store->claims[--store->n_claims];
            return;
        }
    }
}

const char *job_store_backend_name(const job_store *store) {
    return store->be->name;
}

const char *job_store_owner(const job_store *store) {
    return store->owner;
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
    bo_status st = key_args_ok(idempotency_key, body_hash, err);
    if (st == BO_OK) {
        bool again = false;
        st = store->be->submit(store, spec_json, priority, idempotency_key, body_hash,
                               max_queue_depth, out_id, &again, err);
        if (st == BO_OK && replayed != NULL) {
            *replayed = again;
        }
        if (st != BO_OK && st != BO_ERR_CONFLICT) {
            out_id[0] = '\0';
        }
    }
    return st;
}

bo_status job_store_get(job_store *store, const char *id, job_record **out, bo_error *err) {
    *out = NULL;
    bo_status st = job__store_check_id(id, err);
    return st == BO_OK ? store->be->get(store, id, out, err) : st;
}

bo_status job_store_claim(job_store *store, job_record **out, bo_error *err) {
    *out = NULL;
    bo_status st = store->be->claim(store, out, err);
    if (st == BO_OK) {
        remember_claim(store, (*out)->id, (*out)->attempt);
    }
    return st;
}

bo_status job_store_heartbeat(job_store *store, const char *id, job_state *state,
                              bo_error *err) {
    job_state s = JOB_STATE_QUEUED;
    bo_status st = job__store_check_id(id, err);
    if (st == BO_OK) {
        st = store->be->heartbeat(store, id, &s, err);
    }
    if (state != NULL) {
        *state = s;
    }
    return st;
}

bo_status job_store_renew_leases(job_store *store, size_t *n_renewed, bo_error *err) {
    size_t n = 0;
    bo_status st = store->be->renew_leases(store, &n, err);
    if (n_renewed != NULL) {
        *n_renewed = n;
    }
    return st;
}

/* The three counts of a recovery to the caller's out parameters (each may be NULL). */
static bo_status recover_counts(job_store *store, bool expired_only, size_t *n_requeued,
                                size_t *n_failed, size_t *n_canceled, bo_error *err) {
    size_t r = 0, f = 0, c = 0;
    bo_status st = store->be->recover(store, expired_only, &r, &f, &c, err);
    if (st == BO_OK) {
        if (n_requeued) {
            *n_requeued = r;
        }
        if (n_failed) {
            *n_failed = f;
        }
        if (n_canceled) {
            *n_canceled = c;
        }
    }
    return st;
}

bo_status job_store_requeue_expired(job_store *store, size_t *n_requeued, size_t *n_failed,
                                    size_t *n_canceled, bo_error *err) {
    return recover_counts(store, true, n_requeued, n_failed, n_canceled, err);
}

bo_status job_store_lock_node(job_store *store, bo_error *err) {
    char node[JOB_OWNER_SIZE];
    size_t n = strlen(store->owner_prefix); /* "NODE/" */
    (void)snprintf(node, sizeof node, "%.*s", (int)(n > 0 ? n - 1 : 0), store->owner_prefix);
    return store->be->lock_node(store, node, err);
}

bo_status job_store_recover(job_store *store, size_t *n_requeued, size_t *n_failed,
                            size_t *n_canceled, bo_error *err) {
    return recover_counts(store, false, n_requeued, n_failed, n_canceled, err);
}

bo_status job_store_set_progress(job_store *store, const char *id, const char *phase,
                                 double progress, bo_error *err) {
    bo_status st = job__store_check_id(id, err);
    if (st == BO_OK && !(progress >= 0.0 && progress <= 1.0)) {
        st = bo_error_set(err, BO_ERR_INVALID_ARG, "job %s: progress %g is outside 0-1", id,
                          progress);
    }
    return st == BO_OK ? store->be->set_progress(store, id, phase, progress, err) : st;
}

bo_status job_store_finish_with_artifacts(job_store *store, const char *id, job_state final,
                                          const char *reason, const job_artifact_record *arts,
                                          size_t n_arts, bo_error *err) {
    bo_status st = job__store_check_id(id, err);
    if (st == BO_OK && !job_state_is_terminal(final)) {
        st = bo_error_set(err, BO_ERR_INVALID_ARG, "job %s: cannot finish as '%s'", id,
                          job_state_name(final));
    }
    if (st == BO_OK && final == JOB_STATE_FAILED && (!reason || !*reason)) {
        st = bo_error_set(err, BO_ERR_INVALID_ARG, "job %s: a failure needs a reason", id);
    }
    if (st == BO_OK && n_arts > 0 && arts == NULL) {
        st = bo_error_set(err, BO_ERR_INVALID_ARG, "job %s: %zu artifacts without records", id,
                          n_arts);
    }
    for (size_t i = 0; st == BO_OK && i < n_arts; ++i) {
        const job_artifact_record *a = &arts[i];
        st = artifact_args_ok(id, a->name, a->path, a->bytes, a->sha256, err);
    }
    if (st == BO_OK) {
        st = store->be->finish_with_artifacts(store, id, final, reason, arts, n_arts, err);
    }
    if (st == BO_OK || st == BO_ERR_CONFLICT) {
        forget_claim(store, id); /* ended, or not ours any more */
    }
    return st;
}

bo_status job_store_finish(job_store *store, const char *id, job_state final, const char *reason,
                           bo_error *err) {
    return job_store_finish_with_artifacts(store, id, final, reason, NULL, 0, err);
}

bo_status job_store_cancel(job_store *store, const char *id, job_state *out_state, bo_error *err) {
    bo_status st = job__store_check_id(id, err);
    return st == BO_OK ? store->be->cancel(store, id, out_state, err) : st;
}

bo_status job_store_requeue_running(job_store *store, size_t *n_requeued, bo_error *err) {
    size_t n = 0;
    bo_status st = store->be->requeue_running(store, &n, err);
    if (st == BO_OK && n_requeued) {
        *n_requeued = n;
    }
    return st;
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
    bo_status st = parse_cursor(cursor, &after_seq, err);
    return st == BO_OK
               ? store->be->list(store, state, limit, after_seq, out, n_out, next_cursor, err)
               : st;
}

bo_status job_store_add_artifact(job_store *store, const char *id, const char *name,
                                 const char *path, int64_t bytes, const char *sha256,
                                 bo_error *err) {
    bo_status st = job__store_check_id(id, err);
    if (st == BO_OK) {
        st = artifact_args_ok(id, name, path, bytes, sha256, err);
    }
    return st == BO_OK ? store->be->add_artifact(store, id, name, path, bytes, sha256, err) : st;
}

bo_status job_store_list_artifacts(job_store *store, const char *id, job_artifact **out,
                                   size_t *n_out, bo_error *err) {
    *out = NULL;
    *n_out = 0;
    bo_status st = job__store_check_id(id, err);
    return st == BO_OK ? store->be->list_artifacts(store, id, out, n_out, err) : st;
}

bo_status job_store_count_by_state(job_store *store, uint64_t counts[JOB_STATE_COUNT],
                                   bo_error *err) {
    memset(counts, 0, JOB_STATE_COUNT * sizeof counts[0]);
    return store->be->count_by_state(store, counts, err);
}

bo_status job_store_get_version(job_store *store, const char *id, int64_t *version,
                                job_state *state, bo_error *err) {
    *version = 0;
    *state = JOB_STATE_QUEUED;
    bo_status st = job__store_check_id(id, err);
    return st == BO_OK ? store->be->get_version(store, id, version, state, err) : st;
}

bo_status job_store_get_artifact(job_store *store, const char *id, const char *name,
                                 job_artifact *out, bo_error *err) {
    memset(out, 0, sizeof *out);
    bo_status st = job__store_check_id(id, err);
    if (st == BO_OK && !name_ok(name, 63)) {
        st = bo_error_set(err, BO_ERR_INVALID_ARG, "job %s: bad artifact name '%.64s'", id,
                          name ? name : "(null)");
    }
    return st == BO_OK ? store->be->get_artifact(store, id, name, out, err) : st;
}

bo_status job_store_submit_batch(job_store *store, const char *record_json,
                                 job_store_batch_job *jobs, size_t n, const char *idempotency_key,
                                 const char *body_hash, size_t max_queue_depth,
                                 char batch_id[JOB_ID_SIZE], bool *replayed, bo_error *err) {
    batch_id[0] = '\0';
    if (replayed != NULL) {
        *replayed = false;
    }
    if (!record_json || !*record_json || n == 0 || jobs == NULL) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "a batch needs a record and 1 or more jobs");
    }
    for (size_t i = 0; i < n; ++i) {
        jobs[i].id[0] = '\0';
        if (!jobs[i].spec_json || !*jobs[i].spec_json || jobs[i].priority < JOB_PRIORITY_MIN ||
            jobs[i].priority > JOB_PRIORITY_MAX) {
            return bo_error_set(err, BO_ERR_INVALID_ARG,
                                "batch job %zu: empty spec or priority outside %d-%d", i,
                                JOB_PRIORITY_MIN, JOB_PRIORITY_MAX);
        }
    }
    bo_status st = key_args_ok(idempotency_key, body_hash, err);
    bool again = false;
    if (st == BO_OK) {
        st = store->be->submit_batch(store, record_json, jobs, n, idempotency_key, body_hash,
                                     max_queue_depth, batch_id, &again, err);
    }
    if (st == BO_OK && replayed != NULL) {
        *replayed = again;
    }
    return st;
}

bo_status job_store_get_batch(job_store *store, const char *id, job_batch_record *out,
                              bo_error *err) {
    memset(out, 0, sizeof *out);
    bo_status st = job__store_check_id(id, err);
    if (st == BO_OK) {
        st = store->be->get_batch(store, id, out, err);
    }
    if (st != BO_OK) {
        job_batch_record_clear(out);
    }
    return st;
}

bo_status job_store_list_expirable(job_store *store, int64_t ended_before, size_t limit,
                                   job_record **out, size_t *n_out, bo_error *err) {
    *out = NULL;
    *n_out = 0;
    if (limit < 1 || limit > LIST_LIMIT_MAX) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "list_expirable: limit %zu is outside 1-%d",
                            limit, LIST_LIMIT_MAX);
    }
    return store->be->list_expirable(store, ended_before, limit, out, n_out, err);
}

bo_status job_store_expire_artifacts(job_store *store, const char *id, job_state *state,
                                     bo_error *err) {
    bo_status st = job__store_check_id(id, err);
    return st == BO_OK ? store->be->expire_artifacts(store, id, state, err) : st;
}

bo_status job_store_is_expired(job_store *store, const char *id, bool *expired, bo_error *err) {
    *expired = false;
    bo_status st = job__store_check_id(id, err);
    return st == BO_OK ? store->be->is_expired(store, id, expired, err) : st;
}

bo_status job_store_scene_in_use(job_store *store, const char *scene, bool *in_use,
                                 bo_error *err) {
    *in_use = false;
    return store->be->scene_in_use(store, scene, in_use, err);
}
