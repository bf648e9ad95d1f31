/* The MHD side: the listening socket, daemon options, the header deadline, the access
 * handler (headers, body chunks, dispatch) and the completion callback (access log,
 * metrics, cleanup). */
#include "svc_http.h"

#include "svc_log.h"
#include "svc_problem.h"
#include "svc_ui.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <netdb.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

/* How much of a refused body is read and dropped before the connection is cut: enough to
 * answer 413 to an honest client, not enough to stream forever. */
#define DISCARD_SLACK (1u << 20)

/* MHD's per-connection memory (request line, headers, read and write buffers). MHD
 * zeroes the pool between keep-alive requests, so its size is paid on every request
 * (128 KiB: about a third of the CPU time of a cached GET /v1/jobs/{id}); bodies are
 * streamed in chunks, never held whole, so MHD's default of 32 KiB is enough. */
#define SVC_CONNECTION_MEMORY (32 * 1024)

/* The header deadline. MHD_OPTION_CONNECTION_TIMEOUT is an idle timeout, and 0.9.75
 * restarts it on every byte received: a client that trickles a header line every few
 * seconds keeps its connection, and its slot of --per-ip and --max-connections, for
 * ever. So each connection also gets an absolute deadline for its request headers:
 * - accepted (MHD_OPTION_NOTIFY_CONNECTION, STARTED): now + --header-timeout;
 * - all headers in (the first call of the access handler): no deadline;
 * - a request done (NOTIFY_COMPLETED), the connection kept alive: now + --timeout +
 *   --header-timeout. An idle connection is MHD's to close after --timeout; one that
 *   trickles the next request gets --header-timeout more, never more.
 * A reaper thread sleeps until the earliest deadline and shuts a late connection down
 * (shutdown(2), both ways). MHD is woken by the shutdown, reads end of file and closes
 * and frees the connection on its own thread, as for a client that hung up; nothing
 * is written to the client (MHD may be writing an error response of its own). The
 * reaper never closes a descriptor, and touches a record only under `mu`, which
 * NOTIFY_CONNECTION CLOSED takes before MHD closes the socket: the descriptor it shuts
 * down is always still that connection's. One reaper serves every daemon of the
 * process (each record points to its server), so svc_server needs no field for it;
 * it starts with the first daemon, lives as long as the process, and sleeps without a
 * timeout while no deadline is pending. */
typedef struct conn_deadline {
    struct conn_deadline *prev, *next;
    struct MHD_Connection *conn;
    svc_server *srv;
    int fd;
    long long due_ms; /* svc_mono_ms(); 0: none (headers in) */
    bool expired;     /* shut down by the reaper */
} conn_deadline;

static struct {
    pthread_mutex_t mu;
    pthread_cond_t cv; /* CLOCK_MONOTONIC; initialized by reaper_start */
    conn_deadline *head;
    long long wake_ms; /* the reaper's next wake-up; LLONG_MAX: only when signaled */
    bool started;
} reaper = {.mu = PTHREAD_MUTEX_INITIALIZER, .wake_ms = LLONG_MAX};

static conn_deadline *deadline_of(struct MHD_Connection *conn) {
    const union MHD_ConnectionInfo *ci =
        MHD_get_connection_info(conn, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    return ci != NULL ? ci->socket_context : NULL;
}

/* Sets d's deadline (0: none); wakes the reaper when it is due before its wake-up.
 * Holds reaper.mu. */
static void deadline_set_locked(conn_deadline *d, long long due_ms) {
    d->due_ms = d->expired ? 0 : due_ms;
    if (d->due_ms != 0 && d->due_ms < reaper.wake_ms) {
        reaper.wake_ms = d->due_ms;
        pthread_cond_signal(&reaper.cv);
    }
}

/* Shuts a late connection down, counts and logs it. Holds reaper.mu. */
static void deadline_expire_locked(conn_deadline *d) {
    d->expired = true;
    d->due_ms = 0;
    (void)shutdown(d->fd, SHUT_RDWR);
    svc_metrics_observe_header_timeout(d->srv->metrics);
    char peer[INET6_ADDRSTRLEN] = "?";
    const union MHD_ConnectionInfo *ci =
        MHD_get_connection_info(d->conn, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
    if (ci != NULL && ci->client_addr != NULL) {
        const struct sockaddr *sa = ci->client_addr;
        socklen_t len =
            sa->sa_family == AF_INET6 ? sizeof(struct sockaddr_in6) : sizeof(struct sockaddr_in);
        (void)getnameinfo(sa, len, peer, sizeof peer, NULL, 0, NI_NUMERICHOST);
    }
    svc_log(
        "warn", "header_timeout",
        json_pack("{s:s, s:i}", "peer", peer, "seconds", (int)d->srv->cfg.header_timeout_seconds));
}

static void *reaper_main(void *arg) {
    (void)arg;
    pthread_mutex_lock(&reaper.mu);
    for (;;) {
        long long now = svc_mono_ms(), next = LLONG_MAX;
        for (conn_deadline *d = reaper.head; d != NULL; d = d->next) {
            if (d->due_ms == 0) {
                continue;
            }
            if (d->due_ms <= now) {
                deadline_expire_locked(d);
            } else if (d->due_ms < next) {
                next = d->due_ms;
            }
        }
        reaper.wake_ms = next;
        if (next == LLONG_MAX) {
            pthread_cond_wait(&reaper.cv, &reaper.mu);
        } else {
            struct timespec ts = {.tv_sec = (time_t)(next / 1000),
                                  .tv_nsec = (long)(next % 1000) * 1000000L};
            (void)pthread_cond_timedwait(&reaper.cv, &reaper.mu, &ts);
        }
    }
    return NULL;
}

/* Starts the reaper once per process; it runs until the process exits. */
static bo_status reaper_start(bo_error *err) {
    pthread_mutex_lock(&reaper.mu);
    int rc = 0;
    if (!reaper.started) {
        pthread_condattr_t ca;
        rc = pthread_condattr_init(&ca);
        if (rc == 0) {
            rc = pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
            rc = rc == 0 ? pthread_cond_init(&reaper.cv, &ca) : rc;
            pthread_condattr_destroy(&ca);
        }
        pthread_t t;
        pthread_attr_t ta;
        if (rc == 0 && (rc = pthread_attr_init(&ta)) == 0) {
            (void)pthread_attr_setdetachstate(&ta, PTHREAD_CREATE_DETACHED);
            rc = pthread_create(&t, &ta, reaper_main, NULL);
            pthread_attr_destroy(&ta);
            if (rc != 0) {
                pthread_cond_destroy(&reaper.cv);
            }
        }
        reaper.started = rc == 0;
    }
    pthread_mutex_unlock(&reaper.mu);
    if (rc != 0) {
        return bo_error_set(err, BO_ERR_INTERNAL, "cannot start the header deadline thread: %s",
                            strerror(rc));
    }
    return BO_OK;
}

static void on_connection(void *cls, struct MHD_Connection *conn, void **socket_context,
                          enum MHD_ConnectionNotificationCode toe) {
    svc_server *srv = cls;
    if (toe == MHD_CONNECTION_NOTIFY_CLOSED) {
        conn_deadline *d = *socket_context;
        if (d == NULL) {
            return;
        }
        *socket_context = NULL;
        pthread_mutex_lock(&reaper.mu);
        *(d->prev != NULL ? &d->prev->next : &reaper.head) = d->next;
        if (d->next != NULL) {
            d->next->prev = d->prev;
        }
        pthread_mutex_unlock(&reaper.mu);
        free(d);
        return;
    }
    const union MHD_ConnectionInfo *ci =
        MHD_get_connection_info(conn, MHD_CONNECTION_INFO_CONNECTION_FD);
    conn_deadline *d = calloc(1, sizeof *d);
    if (d == NULL || ci == NULL) {
        /* No deadline can be kept: refuse the connection rather than let it linger. */
        if (ci != NULL) {
            (void)shutdown(ci->connect_fd, SHUT_RDWR);
        }
        free(d);
        return;
    }
    d->conn = conn;
    d->srv = srv;
    d->fd = ci->connect_fd;
    pthread_mutex_lock(&reaper.mu);
    d->next = reaper.head;
    if (reaper.head != NULL) {
        reaper.head->prev = d;
    }
    reaper.head = d;
    deadline_set_locked(d, svc_mono_ms() + 1000LL * srv->cfg.header_timeout_seconds);
    pthread_mutex_unlock(&reaper.mu);
    *socket_context = d;
}

/* All headers of a request are in: lifts the deadline. False when the reaper has just
 * shut the connection down (the request is then dropped). */
static bool deadline_headers_in(struct MHD_Connection *conn) {
    conn_deadline *d = deadline_of(conn);
    if (d == NULL) {
        return true;
    }
    pthread_mutex_lock(&reaper.mu);
    bool alive = !d->expired;
    d->due_ms = 0;
    pthread_mutex_unlock(&reaper.mu);
    return alive;
}

/* A request ended; if the connection stays open, the next one's headers are due. */
static void deadline_next_request(struct MHD_Connection *conn, const svc_server *srv) {
    conn_deadline *d = deadline_of(conn);
    if (d == NULL) {
        return;
    }
    long long wait_s = (long long)srv->cfg.timeout_seconds + srv->cfg.header_timeout_seconds;
    pthread_mutex_lock(&reaper.mu);
    deadline_set_locked(d, svc_mono_ms() + 1000LL * wait_s);
    pthread_mutex_unlock(&reaper.mu);
}

static svc_request *request_new(svc_server *srv, struct MHD_Connection *conn, const char *url,
                                const char *method) {
    svc_request *req = calloc(1, sizeof *req);
    if (req == NULL) {
        return NULL;
    }
    req->srv = srv;
    req->conn = conn;
    req->body_fd = -1;
    req->t0 = svc_mono_seconds();
    req->t0_wall_ms = svc_now_ms();
    unsigned long long n = (unsigned long long)atomic_fetch_add(&srv->n_requests, 1) + 1;
    (void)snprintf(req->id, sizeof req->id, "r%llx-%llu", (unsigned long long)srv->port, n);
    (void)snprintf(req->method, sizeof req->method, "%s", method);
    /* The path for logs and problem "instance"; a longer one is cut (and 404s anyway). */
    size_t len = strlen(url);
    if (len >= sizeof req->path) {
        len = sizeof req->path - 1;
    }
    memcpy(req->path, url, len);
    req->path[len] = '\0';
    return req;
}

static void request_free(svc_request *req) {
    if (req->body_fd >= 0) {
        close(req->body_fd);
    }
    if (req->body_path[0] != '\0') {
        (void)unlink(req->body_path);
    }
    free(req->json);
    svc_sse_free(req->sse);
    free(req);
}

static bool is_authorized(svc_request *req) {
    const svc_server *srv = req->srv;
    if (srv->tokens == NULL || svc_route_is_public(req->route.id)) {
        return true;
    }
    return svc_tokens_check(srv->tokens, svc_header(req, MHD_HTTP_HEADER_AUTHORIZATION)) ||
           svc_ui_is_authorized(req); /* the dashboard's cookie: GET and HEAD only */
}

/* Opens the sink of a body route: a JSON buffer or a temp file in DATA/uploads. */
static enum MHD_Result open_body(svc_request *req) {
    svc_server *srv = req->srv;
    bool json = req->media == SVC_MEDIA_JSON;
    /* A batch carries many specs and maybe a baseline: a larger JSON cap. */
    uint64_t json_max =
        req->route.id == SVC_ROUTE_BATCHES ? 16 * SVC_JSON_BODY_MAX : SVC_JSON_BODY_MAX;
    req->body_cap = json && srv->cfg.max_body > json_max ? json_max : srv->cfg.max_body;
    const char *cl = svc_header(req, MHD_HTTP_HEADER_CONTENT_LENGTH);
    uint64_t length = 0;
    if (cl != NULL && svc_parse_uint(cl, 0, UINT64_MAX, &length) && length > req->body_cap) {
        char detail[128];
        (void)snprintf(detail, sizeof detail, "the body (%llu bytes) is larger than %llu bytes",
                       (unsigned long long)length, (unsigned long long)req->body_cap);
        return svc_respond_problem(req, 413, "too-large", detail, NULL);
    }
    req->body_expected = true;
    if (json) {
        return MHD_YES;
    }
    bo_error err;
    bo_error_clear(&err);
    if (svc_path_join(req->body_path, sizeof req->body_path, srv->uploads_root, "upload-XXXXXX",
                      &err) != BO_OK) {
        return svc_respond_error(req, BO_ERR_INTERNAL, &err);
    }
    req->body_fd = mkstemp(req->body_path);
    if (req->body_fd < 0) {
        int e = errno;
        req->body_path[0] = '\0';
        bo_error_set(&err, BO_ERR_IO, "cannot create an upload file in %s: %s", srv->uploads_root,
                     strerror(e));
        return svc_respond_error(req, BO_ERR_IO, &err);
    }
    return MHD_YES;
}

static bool media_ok(svc_route_id id, svc_media m) {
    bool scene = m == SVC_MEDIA_POV || m == SVC_MEDIA_TAR || m == SVC_MEDIA_GZIP;
    if (id == SVC_ROUTE_BATCHES) {
        return m == SVC_MEDIA_JSON;
    }
    return scene || (id == SVC_ROUTE_JOBS && m == SVC_MEDIA_JSON);
}

/* 401, 404, 405: decided from the request line and headers. True when answered. */
static bool refuse_route(svc_request *req, enum MHD_Result *r) {
    svc_route *rt = &req->route;
    if (!is_authorized(req)) {
        *r = svc_respond_problem(req, 401, "unauthorized",
                                 rt->id == SVC_ROUTE_UI
                                     ? "a valid bearer token is required (a browser: open "
                                       "/ui/?token=TOKEN once)"
                                     : "a valid bearer token is required",
                                 NULL);
    } else if (rt->id == SVC_ROUTE_NONE) {
        *r = svc_respond_problem(req, 404, "not-found", "no such resource", NULL);
    } else if (!rt->method_allowed) {
        struct MHD_Response *resp = svc_response_problem(
            req, 405, "method-not-allowed", "this resource does not take that method", NULL);
        if (resp != NULL) {
            (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_ALLOW, rt->allow);
        }
        *r = svc_respond(req, 405, resp);
    } else {
        return false;
    }
    return true;
}

/* The first call of a request. Only a body route answers here (before reading the
 * body: 401, 503, 415, 413 from Content-Length), which makes MHD close the connection;
 * everything else is answered on the last call, so keep-alive connections survive. */
static enum MHD_Result on_headers(svc_request *req) {
    svc_route *r = &req->route;
    if (!svc_route_has_body(r)) {
        return MHD_YES;
    }
    enum MHD_Result result = MHD_YES;
    if (refuse_route(req, &result)) {
        return result;
    }
    if (atomic_load(&req->srv->draining)) {
        return svc_respond_problem(req, 503, "draining", "the daemon is shutting down", NULL);
    }
    req->media = svc_media_parse(svc_header(req, MHD_HTTP_HEADER_CONTENT_TYPE));
    if (!media_ok(r->id, req->media)) {
        return svc_respond_problem(
            req, 415, "unsupported-media-type",
            r->id == SVC_ROUTE_JOBS
                ? "expected application/json, text/x-povray, application/x-tar or application/gzip"
            : r->id == SVC_ROUTE_BATCHES
                ? "expected application/json"
                : "expected text/x-povray, application/x-tar or application/gzip",
            NULL);
    }
    return open_body(req);
}

static bool write_all(int fd, const char *p, size_t n) {
    while (n > 0) {
        ssize_t k = write(fd, p, n);
        if (k < 0 && errno == EINTR) {
            continue;
        }
        if (k <= 0) {
            return false;
        }
        p += k;
        n -= (size_t)k;
    }
    return true;
}

/* Stops keeping a body: the sink is dropped and the rest only counted. */
static void drop_body(svc_request *req) {
    if (req->body_fd >= 0) {
        close(req->body_fd);
        req->body_fd = -1;
    }
    free(req->json);
    req->json = NULL;
}

/* One chunk of the body. MHD_NO cuts the connection (a refused body that goes on). */
static enum MHD_Result on_body(svc_request *req, const char *data, size_t n) {
    req->body_bytes += n;
    if (req->too_large || req->body_failed) {
        return req->body_bytes > req->body_cap * 2 + DISCARD_SLACK ? MHD_NO : MHD_YES;
    }
    if (!req->body_expected) {
        return MHD_YES; /* a body on a route that takes none is ignored */
    }
    if (req->body_bytes > req->body_cap) {
        req->too_large = true;
        drop_body(req);
        return MHD_YES;
    }
    if (req->media == SVC_MEDIA_JSON) {
        char *p = realloc(req->json, req->json_len + n + 1);
        if (p == NULL) {
            req->body_failed = true;
            drop_body(req);
            return MHD_YES;
        }
        memcpy(p + req->json_len, data, n);
        req->json = p;
        req->json_len += n;
        req->json[req->json_len] = '\0';
        return MHD_YES;
    }
    if (!write_all(req->body_fd, data, n)) {
        req->body_failed = true;
        drop_body(req);
    }
    return MHD_YES;
}

enum MHD_Result svc_http__dispatch(svc_request *req) {
    enum MHD_Result refused = MHD_YES;
    if (!req->body_expected && refuse_route(req, &refused)) {
        return refused;
    }
    if (req->too_large) {
        char detail[96];
        (void)snprintf(detail, sizeof detail, "the body is larger than %llu bytes",
                       (unsigned long long)req->body_cap);
        return svc_respond_problem(req, 413, "too-large", detail, NULL);
    }
    if (req->body_failed) {
        return svc_respond_problem(req, 500, "storage-error", "cannot store the request body",
                                   NULL);
    }
    switch (req->route.id) {
        case SVC_ROUTE_HEALTHZ:
            return svc_handle_healthz(req);
        case SVC_ROUTE_READYZ:
            return svc_handle_readyz(req);
        case SVC_ROUTE_METRICS:
            return svc_handle_metrics(req);
        case SVC_ROUTE_OPENAPI:
            return svc_handle_openapi(req);
        case SVC_ROUTE_SCENES:
            return svc_handle_post_scene(req);
        case SVC_ROUTE_SCENE:
            return svc_handle_get_scene(req);
        case SVC_ROUTE_JOBS:
            return req->route.method == SVC_METHOD_POST ? svc_handle_post_job(req)
                                                        : svc_handle_list_jobs(req);
        case SVC_ROUTE_JOB:
            return req->route.method == SVC_METHOD_DELETE ? svc_handle_delete_job(req)
                                                          : svc_handle_get_job(req);
        case SVC_ROUTE_JOB_REPORT:
            return svc_handle_report(req);
        case SVC_ROUTE_JOB_EVENTS:
            return svc_handle_events(req);
        case SVC_ROUTE_JOB_ARTIFACT:
            return svc_handle_artifact(req);
        case SVC_ROUTE_BATCHES:
            return svc_handle_post_batch(req);
        case SVC_ROUTE_BATCH:
            return svc_handle_get_batch(req);
        case SVC_ROUTE_BATCH_REPORT:
            return svc_handle_batch_report(req);
        case SVC_ROUTE_UI:
            return svc_handle_ui(req);
        case SVC_ROUTE_NONE:
            break;
    }
    return svc_respond_problem(req, 404, "not-found", "no such resource", NULL);
}

typedef struct framing_scan {
    const char *length; /* the first Content-Length */
    bool lengths_differ, chunked;
} framing_scan;

static enum MHD_Result scan_framing(void *cls, enum MHD_ValueKind kind, const char *key,
                                    const char *value) {
    (void)kind;
    framing_scan *s = cls;
    if (key == NULL || value == NULL) {
        return MHD_YES;
    }
    if (strcasecmp(key, MHD_HTTP_HEADER_CONTENT_LENGTH) == 0) {
        s->lengths_differ = s->lengths_differ || (s->length != NULL && strcmp(s->length, value));
        if (s->length == NULL) {
            s->length = value;
        }
    } else if (strcasecmp(key, MHD_HTTP_HEADER_TRANSFER_ENCODING) == 0) {
        s->chunked = true;
    }
    return MHD_YES;
}

/* Where a body ends must be beyond doubt (RFC 9112 6.3), or a proxy in front and this
 * daemon may split the stream into different requests (request smuggling). MHD 0.9.75
 * takes the first of several Content-Length headers and lets Transfer-Encoding win
 * over Content-Length, both silently; here either is a 400, and the connection is
 * closed after it, since where the next request would start is unknown. Identical
 * repeated Content-Length values are accepted, as RFC 9110 8.6 allows. True when
 * answered. */
static bool refuse_framing(svc_request *req, enum MHD_Result *r) {
    framing_scan s = {0};
    (void)MHD_get_connection_values(req->conn, MHD_HEADER_KIND, scan_framing, &s);
    const char *detail = s.lengths_differ ? "conflicting Content-Length headers"
                         : s.chunked && s.length != NULL
                             ? "both Content-Length and Transfer-Encoding"
                             : NULL;
    if (detail == NULL) {
        return false;
    }
    struct MHD_Response *resp = svc_response_problem(req, 400, "invalid-request", detail, NULL);
    if (resp != NULL) {
        (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CONNECTION, "close");
    }
    *r = svc_respond(req, 400, resp);
    return true;
}

static enum MHD_Result on_access(void *cls, struct MHD_Connection *conn, const char *url,
                                 const char *method, const char *version, const char *upload_data,
                                 size_t *upload_data_size, void **req_cls) {
    (void)version;
    svc_request *req = *req_cls;
    if (req == NULL) {
        if (!deadline_headers_in(conn)) {
            return MHD_NO;
        }
        req = request_new(cls, conn, url, method);
        if (req == NULL) {
            return MHD_NO;
        }
        *req_cls = req;
        svc_route_match(method, url, &req->route);
        enum MHD_Result refused = MHD_YES;
        if (refuse_framing(req, &refused)) {
            return refused;
        }
        return on_headers(req);
    }
    if (*upload_data_size != 0) {
        size_t n = *upload_data_size;
        *upload_data_size = 0;
        return on_body(req, upload_data, n);
    }
    if (req->status != 0) {
        return MHD_YES; /* answered from the headers; MHD drains the rest */
    }
    return svc_http__dispatch(req);
}

static size_t on_unescape(void *cls, struct MHD_Connection *conn, char *s) {
    (void)cls;
    (void)conn;
    return svc_unescape(s);
}

/* The status logged and counted for a request that ended unanswered. A client that
 * hangs up mid-request (an aborted upload) or goes quiet is not a server error: 499
 * (nginx's "client closed request") and 408. */
static unsigned unanswered_status(const svc_request *req, enum MHD_RequestTerminationCode toe) {
    if (req->too_large) {
        return 413; /* cut while its refused body went on */
    }
    switch (toe) {
        case MHD_REQUEST_TERMINATED_CLIENT_ABORT:
        case MHD_REQUEST_TERMINATED_READ_ERROR:
            return 499;
        case MHD_REQUEST_TERMINATED_TIMEOUT_REACHED:
            return 408;
        case MHD_REQUEST_TERMINATED_DAEMON_SHUTDOWN:
            return 503;
        default:
            return 500;
    }
}

static void on_completed(void *cls, struct MHD_Connection *conn, void **req_cls,
                         enum MHD_RequestTerminationCode toe) {
    svc_server *srv = cls;
    deadline_next_request(conn, srv);
    svc_request *req = *req_cls;
    if (req == NULL) {
        return;
    }
    *req_cls = NULL;
    double seconds = svc_mono_seconds() - req->t0;
    unsigned status = req->status ? req->status : unanswered_status(req, toe);
    svc_metrics_observe_request(srv->metrics, status, seconds);
    svc_log_request(req->id, req->method, req->path, status, seconds * 1000.0,
                    toe != MHD_REQUEST_TERMINATED_COMPLETED_OK ? (int)toe : -1, req->route.job_id);
    request_free(req);
}

/* A listening socket on host:port (numeric addresses and "localhost"). */
static bo_status open_listener(svc_server *srv, bo_error *err) {
    const char *host = srv->cfg.host;
    if (strcmp(host, "localhost") == 0) {
        host = "127.0.0.1";
    }
    char port[8];
    (void)snprintf(port, sizeof port, "%u", (unsigned)srv->cfg.port);
    struct addrinfo hints = {0}, *ai = NULL;
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_NUMERICHOST | AI_NUMERICSERV | AI_PASSIVE;
    int rc = getaddrinfo(host, port, &hints, &ai);
    if (rc != 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "--listen %s: %s", host, gai_strerror(rc));
    }
    int fd = socket(ai->ai_family, SOCK_STREAM | SOCK_CLOEXEC, 0);
    int one = 1;
    bo_status st = BO_OK;
    if (fd < 0 || setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0 ||
        bind(fd, ai->ai_addr, ai->ai_addrlen) != 0 || listen(fd, 128) != 0) {
        int e = errno;
        st = bo_error_set(err, BO_ERR_IO, "cannot listen on %s:%s: %s", host, port, strerror(e));
    }
    freeaddrinfo(ai);
    struct sockaddr_storage ss;
    socklen_t len = sizeof ss;
    if (st == BO_OK && getsockname(fd, (struct sockaddr *)&ss, &len) != 0) {
        int e = errno;
        st = bo_error_set(err, BO_ERR_IO, "getsockname: %s", strerror(e));
    }
    if (st != BO_OK) {
        if (fd >= 0) {
            close(fd);
        }
        return st;
    }
    srv->port = ntohs(ss.ss_family == AF_INET6 ? ((struct sockaddr_in6 *)&ss)->sin6_port
                                               : ((struct sockaddr_in *)&ss)->sin_port);
    srv->listen_fd = fd;
    return BO_OK;
}

bo_status svc_http__start(svc_server *srv, bo_error *err) {
    bo_status st = open_listener(srv, err);
    if (st != BO_OK) {
        return st;
    }
    st = reaper_start(err);
    if (st != BO_OK) {
        close(srv->listen_fd);
        srv->listen_fd = -1;
        return st;
    }
    const svc_config *c = &srv->cfg;
    /* A pool of --http-threads threads, each with its own epoll set: a connection costs
     * no thread, so many slow or idle clients take memory and a slot of the connection
     * limits, not throughput, and the header deadline bounds how long they keep them. */
    unsigned flags =
        MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL | MHD_ALLOW_SUSPEND_RESUME | MHD_USE_ITC;
    srv->mhd = MHD_start_daemon(
        flags, 0, NULL, NULL, on_access, srv, MHD_OPTION_LISTEN_SOCKET, srv->listen_fd,
        MHD_OPTION_THREAD_POOL_SIZE, (unsigned)c->http_threads, MHD_OPTION_CONNECTION_LIMIT,
        (unsigned)c->max_connections, MHD_OPTION_PER_IP_CONNECTION_LIMIT,
        (unsigned)c->per_ip_connections, MHD_OPTION_CONNECTION_TIMEOUT,
        (unsigned)c->timeout_seconds, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
        (size_t)SVC_CONNECTION_MEMORY, MHD_OPTION_STRICT_FOR_CLIENT, 1, MHD_OPTION_NOTIFY_COMPLETED,
        on_completed, srv, MHD_OPTION_NOTIFY_CONNECTION, on_connection, srv,
        MHD_OPTION_UNESCAPE_CALLBACK, on_unescape, NULL, MHD_OPTION_END);
    if (srv->mhd == NULL) {
        close(srv->listen_fd);
        srv->listen_fd = -1;
        return bo_error_set(err, BO_ERR_INTERNAL, "MHD_start_daemon failed on port %u",
                            (unsigned)srv->port);
    }
    srv->listen_fd = -1; /* MHD owns and closes it now */
    return BO_OK;
}

void svc_http__stop(svc_server *srv) {
    if (srv->mhd != NULL) {
        MHD_stop_daemon(srv->mhd);
        srv->mhd = NULL;
    }
}
