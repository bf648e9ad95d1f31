/* What the PostgreSQL back end may show of a location, whose URI may hold passwords: the
 * description that names it in messages (built from what libpq parsed, so no spelling of a
 * password gets through), and libpq's own messages with every password scrubbed out. */
#include "job_store_pg_internal.h"

#include <stdio.h>
#include <string.h>

/* Appends s to out (size bytes, n used), truncating. */
static void append(char *out, size_t size, size_t *n, const char *s) {
    while (*s && *n + 1 < size) {
        out[(*n)++] = *s++;
    }
    out[*n] = '\0';
}

/* The non-empty value libpq parsed for key, or NULL. */
static const char *option(const PQconninfoOption *opts, const char *key) {
    for (const PQconninfoOption *o = opts; o->keyword; ++o) {
        if (strcmp(o->keyword, key) == 0) {
            return o->val && o->val[0] ? o->val : NULL;
        }
    }
    return NULL;
}

void job__pg_describe_location(const char *location, char *out, size_t size) {
    char *errmsg = NULL;
    PQconninfoOption *opts = PQconninfoParse(location, &errmsg);
    PQfreemem(errmsg);
    out[0] = '\0';
    if (opts == NULL) {
        (void)snprintf(out, size, "(unparseable postgresql location)");
        return;
    }
    const char *host = option(opts, "host");
    const char *port = option(opts, "port");
    const char *dbname = option(opts, "dbname");
    const char *user = option(opts, "user");
    bool pass = option(opts, "password") != NULL;
    /* A socket folder (or an abstract socket name) goes in ?host=, as the URI would say. */
    bool socket = host && (host[0] == '/' || host[0] == '@');
    size_t n = 0;
    append(out, size, &n, "postgresql://");
    if (user || pass) {
        append(out, size, &n, user ? user : "");
        append(out, size, &n, pass ? ":***@" : "@");
    }
    if (host && !socket) {
        append(out, size, &n, host);
    }
    if (port && !socket) {
        append(out, size, &n, ":");
        append(out, size, &n, port);
    }
    append(out, size, &n, "/");
    append(out, size, &n, dbname ? dbname : "");
    if (socket) {
        append(out, size, &n, "?host=");
        append(out, size, &n, host);
        if (port) {
            append(out, size, &n, "&port=");
            append(out, size, &n, port);
        }
    }
    PQconninfoFree(opts);
}

/* Where a location's passwords are, as written. */
typedef struct secret_span {
    const char *at;
    size_t len;
} secret_span;

#define MAX_SECRETS 16

static int hex_digit(char c) {
    return c >= '0' && c <= '9'   ? c - '0'
           : c >= 'a' && c <= 'f' ? c - 'a' + 10
           : c >= 'A' && c <= 'F' ? c - 'A' + 10
                                  : -1;
}

/* Whether the query key k (len bytes, as written) names a secret once %-decoded, as libpq
 * decodes it: password or sslpassword. */
static bool key_is_secret(const char *k, size_t len) {
    char key[16];
    size_t n = 0;
    for (size_t i = 0; i < len; ++i) {
        if (n + 1 >= sizeof key) {
            return false;
        }
        int hi = k[i] == '%' && i + 2 < len ? hex_digit(k[i + 1]) : -1;
        int lo = hi >= 0 ? hex_digit(k[i + 2]) : -1;
        if (lo >= 0) {
            key[n++] = (char)(hi * 16 + lo);
            i += 2;
        } else {
            key[n++] = k[i];
        }
    }
    key[n] = '\0';
    return strcmp(key, "password") == 0 || strcmp(key, "sslpassword") == 0;
}

/* The user info's password ("user:PASSWORD@host") and the value of every query parameter
 * whose key is a secret ("?password=A&pass%77ord=B": libpq takes the last one). */
static size_t find_secrets(const char *loc, secret_span spans[MAX_SECRETS]) {
    size_t n = 0;
    const char *scheme = strstr(loc, "://");
    const char *auth = scheme ? scheme + 3 : loc;
    const char *auth_end = auth + strcspn(auth, "/?");
    const char *at = NULL;
    for (const char *c = auth; c < auth_end; ++c) {
        at = *c == '@' ? c : at; /* the last '@': a password may hold one */
    }
    const char *colon = at ? memchr(auth, ':', (size_t)(at - auth)) : NULL;
    if (colon && at > colon + 1) {
        spans[n++] = (secret_span){colon + 1, (size_t)(at - colon - 1)};
    }
    const char *q = strchr(auth_end, '?');
    for (const char *param = q ? q + 1 : NULL; param && n < MAX_SECRETS;) {
        size_t len = strcspn(param, "&");
        const char *eq = memchr(param, '=', len);
        if (eq && eq + 1 < param + len && key_is_secret(param, (size_t)(eq - param))) {
            spans[n++] = (secret_span){eq + 1, (size_t)(param + len - eq - 1)};
        }
        param = param[len] == '&' ? param + len + 1 : NULL;
    }
    return n;
}

void job__pg_scrub(char *dst, size_t size, const char *src, const char *loc, const char *pass) {
    secret_span spans[MAX_SECRETS + 1];
    size_t n_spans = loc ? find_secrets(loc, spans) : 0;
    if (pass && *pass) {
        spans[n_spans++] = (secret_span){pass, strlen(pass)};
    }
    size_t n = 0;
    for (const char *s = src ? src : ""; *s && n + 1 < size;) {
        bool masked = false;
        for (size_t i = 0; i < n_spans && !masked; ++i) {
            if (strncmp(s, spans[i].at, spans[i].len) == 0) {
                for (const char *m = "***"; *m && n + 1 < size; ++m) {
                    dst[n++] = *m;
                }
                s += spans[i].len;
                masked = true;
            }
        }
        if (!masked) {
            dst[n++] = *s++;
        }
    }
    while (n > 0 && (dst[n - 1] == '\n' || dst[n - 1] == ' ' || dst[n - 1] == '\r')) {
        --n;
    }
    dst[n] = '\0';
}
