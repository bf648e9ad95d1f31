/* Response helpers: every answer of the daemon goes through svc_respond, which adds
 * the request id and remembers the status for the access log and the metrics. */
#include "service/svc_status.h"
#include "svc_internal.h"
#include "svc_problem.h"

#include <stdlib.h>
#include <string.h>

const char *svc_header(svc_request *req, const char *name) {
    return MHD_lookup_connection_value(req->conn, MHD_HEADER_KIND, name);
}

const char *svc_query_arg(svc_request *req, const char *name) {
    return MHD_lookup_connection_value(req->conn, MHD_GET_ARGUMENT_KIND, name);
}

enum MHD_Result svc_respond(svc_request *req, unsigned status, struct MHD_Response *resp) {
    if (resp == NULL) {
        /* Out of memory building the answer: closing the connection is all that is left. */
        req->status = 500;
        return MHD_NO;
    }
    (void)MHD_add_response_header(resp, "X-Request-Id", req->id);
    enum MHD_Result r = MHD_queue_response(req->conn, status, resp);
    MHD_destroy_response(resp);
    if (r == MHD_YES) {
        req->status = status;
    }
    return r;
}

char *svc_json_text(json_t *body, size_t *n) {
    *n = 0;
    char *text = body ? json_dumps(body, JSON_COMPACT | JSON_REAL_PRECISION(12)) : NULL;
    json_decref(body);
    if (text == NULL) {
        return NULL;
    }
    size_t len = strlen(text);
    /* A trailing newline makes curl output and line-based clients happier. */
    char *with_nl = realloc(text, len + 2);
    if (with_nl == NULL) {
        free(text);
        return NULL;
    }
    with_nl[len] = '\n';
    with_nl[len + 1] = '\0';
    *n = len + 1;
    return with_nl;
}

struct MHD_Response *svc_response_json_text(char *text, size_t n) {
    if (text == NULL) {
        return NULL;
    }
    struct MHD_Response *resp = MHD_create_response_from_buffer(n, text, MHD_RESPMEM_MUST_FREE);
    if (resp == NULL) {
        free(text);
        return NULL;
    }
    (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, "application/json");
    return resp;
}

struct MHD_Response *svc_response_json(json_t *body) {
    size_t n = 0;
    char *text = svc_json_text(body, &n);
    return svc_response_json_text(text, n);
}

enum MHD_Result svc_respond_json(svc_request *req, unsigned status, json_t *body) {
    return svc_respond(req, status, svc_response_json(body));
}

struct MHD_Response *svc_response_problem(svc_request *req, unsigned status, const char *slug,
                                          const char *detail, const bo_error *err) {
    json_t *p = svc_problem_new(status, slug, detail, req->path, req->id);
    if (p != NULL && svc_problem_add_location(p, err) != 0) {
        json_decref(p);
        p = NULL;
    }
    struct MHD_Response *resp = svc_response_json(p);
    if (resp == NULL) {
        return NULL;
    }
    (void)MHD_del_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, "application/json");
    (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, "application/problem+json");
    if (status == 401) {
        (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_WWW_AUTHENTICATE, "Bearer");
    } else if (status == 429) {
        (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_RETRY_AFTER, SVC_RETRY_QUEUE_S);
    } else if (status == 503) {
        (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_RETRY_AFTER, SVC_RETRY_DRAIN_S);
    }
    return resp;
}

enum MHD_Result svc_respond_problem(svc_request *req, unsigned status, const char *slug,
                                    const char *detail, const bo_error *err) {
    return svc_respond(req, status, svc_response_problem(req, status, slug, detail, err));
}

enum MHD_Result svc_respond_error(svc_request *req, bo_status st, const bo_error *err) {
    svc_http_status h = svc_status_http(st);
    return svc_respond_problem(req, (unsigned)h.code, h.problem,
                               err && err->message[0] ? err->message : bo_status_text(st), err);
}
