/* The dashboard's routes and its browser credential (svc_ui.h). */
#include "svc_ui.h"

#include "svc_auth.h"
#include "svc_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* No inline script or style, nothing from elsewhere, no framing. Scripts set styles
 * through the DOM (element.style), which the policy allows. The one hash is the one style
 * attribute dygraphs sets (its em-width probe, calculateEmWidthInDiv):
 * "margin: 0; padding: 0 0 0 1em; border: 0;" and nothing else. */
#define CSP                                                                                        \
    "default-src 'none'; script-src 'self'; "                                                      \
    "style-src 'self' 'unsafe-hashes' 'sha256-MJyOH6fkfzWPCLv2CfAAYjOtxkqoLBYZsmiMyy1D4sc='; "     \
    "img-src 'self'; connect-src 'self'; base-uri 'none'; form-action 'none'; "                    \
    "frame-ancestors 'none'"

/* The longest token svc_auth accepts; the cookie holds its hex, twice that. */
#define TOKEN_MAX SVC_TOKEN_MAX_LEN

typedef struct ui_lib {
    const char *name; /* under /ui/ */
    const char *path; /* fixed: never built from the URL */
    const char *type;
} ui_lib;

static const ui_lib libs[] = {
    {"lib/dygraph.min.js", SVC_UI_DYGRAPHS_DIR "/dygraph.min.js", "text/javascript; charset=utf-8"},
    {"lib/dygraph.min.css", SVC_UI_DYGRAPHS_DIR "/dygraph.min.css", "text/css; charset=utf-8"},
};

static const svc_ui_file *find_embedded(const char *rest) {
    const char *name = rest[0] == '\0' ? "index.html" : rest;
    for (size_t i = 0; i < svc_ui_n_files; i++) {
        if (strcmp(svc_ui_files[i].name, name) == 0) {
            return &svc_ui_files[i];
        }
    }
    return NULL;
}

static const ui_lib *find_lib(const char *rest) {
    for (size_t i = 0; i < sizeof libs / sizeof libs[0]; i++) {
        if (strcmp(libs[i].name, rest) == 0) {
            return &libs[i];
        }
    }
    return NULL;
}

bool svc_ui_path_is_known(const char *rest) {
    return find_embedded(rest) != NULL || find_lib(rest) != NULL;
}

static const char *type_of(const char *name) {
    const char *dot = strrchr(name, '.');
    if (dot != NULL && strcmp(dot, ".js") == 0) {
        return "text/javascript; charset=utf-8";
    }
    if (dot != NULL && strcmp(dot, ".css") == 0) {
        return "text/css; charset=utf-8";
    }
    return "text/html; charset=utf-8";
}

static void add_headers(struct MHD_Response *resp, const char *type, const char *cache) {
    if (type != NULL) {
        (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, type);
    }
    (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL, cache);
    (void)MHD_add_response_header(resp, "Content-Security-Policy", CSP);
    (void)MHD_add_response_header(resp, "X-Content-Type-Options", "nosniff");
    (void)MHD_add_response_header(resp, "X-Frame-Options", "DENY");
    (void)MHD_add_response_header(resp, "Referrer-Policy", "no-referrer");
}

/* The token as svc_tokens_check takes it: false for NULL, an empty or an overlong one. */
static bool token_ok(const svc_server *srv, const char *token) {
    char header[TOKEN_MAX + 16];
    if (token == NULL || token[0] == '\0' || strlen(token) > TOKEN_MAX) {
        return false;
    }
    (void)snprintf(header, sizeof header, "Bearer %s", token);
    return svc_tokens_check(srv->tokens, header);
}

static int hex_digit(char c) {
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    return -1;
}

/* The cookie's value back to the token (lowercase hex, as set); false when malformed. */
static bool cookie_token(const char *hex, char *out, size_t size) {
    size_t n = strlen(hex);
    if (n == 0 || n % 2 != 0 || n / 2 >= size) {
        return false;
    }
    for (size_t i = 0; i < n / 2; i++) {
        int hi = hex_digit(hex[2 * i]), lo = hex_digit(hex[2 * i + 1]);
        if (hi < 0 || lo < 0 || (hi | lo) == 0) {
            return false;
        }
        out[i] = (char)(hi * 16 + lo);
    }
    out[n / 2] = '\0';
    return true;
}

bool svc_ui_is_authorized(svc_request *req) {
    const svc_server *srv = req->srv;
    svc_method m = req->route.method;
    if (srv->tokens == NULL || (m != SVC_METHOD_GET && m != SVC_METHOD_HEAD)) {
        return false;
    }
    if (req->route.id == SVC_ROUTE_UI && token_ok(srv, svc_query_arg(req, "token"))) {
        return true;
    }
    const char *cookie = MHD_lookup_connection_value(req->conn, MHD_COOKIE_KIND, SVC_UI_COOKIE);
    char token[TOKEN_MAX + 1];
    return cookie != NULL && cookie_token(cookie, token, sizeof token) && token_ok(srv, token);
}

/* The query string rebuilt (percent-encoded), without `token` when drop_token. */
typedef struct query_buf {
    char *s;
    size_t n, size;
    bool drop_token, overflow;
    bool has_args; /* a first argument was written (then '&' separates the next) */
} query_buf;

static void query_put(query_buf *q, const char *text, bool encode) {
    static const char hex[] = "0123456789ABCDEF";
    for (const unsigned char *p = (const unsigned char *)text; *p; p++) {
        bool plain = !encode || (*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') ||
                     (*p >= '0' && *p <= '9') || *p == '-' || *p == '_' || *p == '.' || *p == '~';
        size_t need = plain ? 1 : 3;
        if (q->n + need >= q->size) {
            q->overflow = true;
            return;
        }
        if (plain) {
            q->s[q->n++] = (char)*p;
        } else {
            q->s[q->n++] = '%';
            q->s[q->n++] = hex[*p >> 4];
            q->s[q->n++] = hex[*p & 15];
        }
    }
    q->s[q->n] = '\0';
}

static enum MHD_Result query_arg(void *cls, enum MHD_ValueKind kind, const char *key,
                                 const char *value) {
    (void)kind;
    query_buf *q = cls;
    if (key == NULL || (q->drop_token && strcmp(key, "token") == 0)) {
        return MHD_YES;
    }
    query_put(q, q->has_args ? "&" : "?", false);
    q->has_args = true;
    query_put(q, key, true);
    if (value != NULL) {
        query_put(q, "=", false);
        query_put(q, value, true);
    }
    return MHD_YES;
}

/* A redirect to path plus the request's query, without its token when drop_token; with
 * the cookie holding that token when set_cookie. */
static enum MHD_Result redirect(svc_request *req, unsigned status, const char *path,
                                bool drop_token, bool set_cookie) {
    char location[2048];
    query_buf q = {location, 0, sizeof location, drop_token, false, false};
    query_put(&q, path, false);
    (void)MHD_get_connection_values(req->conn, MHD_GET_ARGUMENT_KIND, query_arg, &q);
    if (q.overflow) {
        return svc_respond_problem(req, 414, "invalid-request", "the query string is too long",
                                   NULL);
    }
    struct MHD_Response *resp = MHD_create_response_from_buffer(0, NULL, MHD_RESPMEM_PERSISTENT);
    if (resp == NULL) {
        return MHD_NO;
    }
    add_headers(resp, NULL, "no-store");
    (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_LOCATION, location);
    if (set_cookie) {
        const char *token = svc_query_arg(req, "token");
        char cookie[2 * TOKEN_MAX + 96];
        int n = snprintf(cookie, sizeof cookie, "%s=", SVC_UI_COOKIE);
        for (const unsigned char *p = (const unsigned char *)token; *p && n > 0; p++) {
            n += snprintf(cookie + n, sizeof cookie - (size_t)n, "%02x", *p);
        }
        (void)snprintf(cookie + n, sizeof cookie - (size_t)n,
                       "; Path=/; HttpOnly; SameSite=Strict");
        (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_SET_COOKIE, cookie);
    }
    return svc_respond(req, status, resp);
}

static enum MHD_Result serve_lib(svc_request *req, const ui_lib *lib) {
    int fd = open(lib->path, O_RDONLY | O_CLOEXEC);
    struct stat st;
    if (fd < 0 || fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        int e = fd < 0 ? errno : EINVAL;
        if (fd >= 0) {
            close(fd);
        }
        char detail[256];
        (void)snprintf(detail, sizeof detail,
                       "the charting library is not installed (%s: %s): install Debian's "
                       "libjs-dygraphs",
                       lib->path, strerror(e));
        return svc_respond_problem(req, 404, "not-found", detail, NULL);
    }
    struct MHD_Response *resp = MHD_create_response_from_fd64((uint64_t)st.st_size, fd);
    if (resp == NULL) {
        close(fd);
        return MHD_NO;
    }
    add_headers(resp, lib->type, "private, max-age=3600");
    return svc_respond(req, 200, resp);
}

enum MHD_Result svc_handle_ui(svc_request *req) {
    const char *token = svc_query_arg(req, "token");
    const char *path = req->route.ui_path;
    if (strcmp(path, "/ui") == 0) {
        return redirect(req, 308, "/ui/", false, false);
    }
    if (token != NULL && req->srv->tokens == NULL) {
        return redirect(req, 303, path, true, false); /* no auth: nothing to trade */
    }
    if (token != NULL) {
        if (!token_ok(req->srv, token)) {
            return svc_respond_problem(req, 401, "unauthorized", "the token is not valid", NULL);
        }
        return redirect(req, 303, path, true, true);
    }
    const char *rest = path + 4; /* after "/ui/" (the route matched it) */
    const ui_lib *lib = find_lib(rest);
    if (lib != NULL) {
        return serve_lib(req, lib);
    }
    const svc_ui_file *f = find_embedded(rest);
    if (f == NULL) {
        return svc_respond_problem(req, 404, "not-found", "no such page", NULL);
    }
    /* Embedded: static memory that outlives every response. */
    struct MHD_Response *resp =
        MHD_create_response_from_buffer(f->len, (void *)f->data, MHD_RESPMEM_PERSISTENT);
    if (resp == NULL) {
        return MHD_NO;
    }
    add_headers(resp, type_of(f->name), "no-cache");
    return svc_respond(req, 200, resp);
}
