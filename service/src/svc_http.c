/* The MHD side: the listening socket, daemon options, the access handler (headers,
 * body chunks, dispatch) and the completion callback (access log, metrics, cleanup). */
#include "svc_http.h"

#include "svc_log.h"
#include "svc_problem.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

/* How much of a refused body is read and dropped before the connection is cut: enough to
 * answer 413 to an honest client, not enough to stream forever. */
#define DISCARD_SLACK (1u << 20)

/* MHD's per-connection memory (request line, headers, read and write buffers). MHD
 * zeroes the pool between keep-alive requests, so its size is paid on every request
 * (128 KiB: about a third of the CPU time of a cached GET /v1/jobs/{id}); bodies are
 * streamed in chunks, never held whole, so MHD's default of 32 KiB is enough. */
#define SVC_CONNECTION_MEMORY (32 * 1024)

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
    return svc_tokens_check(srv->tokens, svc_header(req, MHD_HTTP_HEADER_AUTHORIZATION));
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
        *r =
            svc_respond_problem(req, 401, "unauthorized", "a valid bearer token is required", NULL);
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
        case SVC_ROUTE_NONE:
            break;
    }
    return svc_respond_problem(req, 404, "not-found", "no such resource", NULL);
}

static enum MHD_Result on_access(void *cls, struct MHD_Connection *conn, const char *url,
                                 const char *method, const char *version, const char *upload_data,
                                 size_t *upload_data_size, void **req_cls) {
    (void)version;
    svc_request *req = *req_cls;
    if (req == NULL) {
        req = request_new(cls, conn, url, method);
        if (req == NULL) {
            return MHD_NO;
        }
        *req_cls = req;
        svc_route_match(method, url, &req->route);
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

static void on_completed(void *cls, struct MHD_Connection *conn, void **req_cls,
                         enum MHD_RequestTerminationCode toe) {
    (void)conn;
    svc_server *srv = cls;
    svc_request *req = *req_cls;
    if (req == NULL) {
        return;
    }
    *req_cls = NULL;
    double seconds = svc_mono_seconds() - req->t0;
    unsigned status = req->status ? req->status : 500;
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
    const svc_config *c = &srv->cfg;
    unsigned flags =
        MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL | MHD_ALLOW_SUSPEND_RESUME | MHD_USE_ITC;
    srv->mhd = MHD_start_daemon(
        flags, 0, NULL, NULL, on_access, srv, MHD_OPTION_LISTEN_SOCKET, srv->listen_fd,
        MHD_OPTION_THREAD_POOL_SIZE, (unsigned)c->http_threads, MHD_OPTION_CONNECTION_LIMIT,
        (unsigned)c->max_connections, MHD_OPTION_PER_IP_CONNECTION_LIMIT,
        (unsigned)c->per_ip_connections, MHD_OPTION_CONNECTION_TIMEOUT,
        (unsigned)c->timeout_seconds, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
        (size_t)SVC_CONNECTION_MEMORY, MHD_OPTION_STRICT_FOR_CLIENT, 1, MHD_OPTION_NOTIFY_COMPLETED,
        on_completed, srv, MHD_OPTION_UNESCAPE_CALLBACK, on_unescape, NULL, MHD_OPTION_END);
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
