/* Request value parsers. Strict: anything unexpected is rejected, and the caller
 * answers 400 naming the parameter. */
#include "svc_query.h"

#include <ctype.h>
#include <string.h>
#include <strings.h>

bool svc_parse_uint(const char *text, uint64_t lo, uint64_t hi, uint64_t *out) {
    if (text == NULL || text[0] == '\0' || strlen(text) > 19) {
        return false;
    }
    uint64_t v = 0;
    for (const char *p = text; *p; p++) {
        if (*p < '0' || *p > '9') {
            return false;
        }
        v = v * 10 + (uint64_t)(*p - '0');
    }
    if (v < lo || v > hi) {
        return false;
    }
    *out = v;
    return true;
}

svc_media svc_media_parse(const char *content_type) {
    if (content_type == NULL) {
        return SVC_MEDIA_NONE;
    }
    while (*content_type == ' ' || *content_type == '\t') {
        content_type++;
    }
    size_t n = strcspn(content_type, "; \t");
    static const struct {
        const char *name;
        svc_media media;
    } table[] = {
        {"application/json", SVC_MEDIA_JSON},   {"text/x-povray", SVC_MEDIA_POV},
        {"application/x-tar", SVC_MEDIA_TAR},   {"application/gzip", SVC_MEDIA_GZIP},
        {"application/x-gzip", SVC_MEDIA_GZIP}, {"application/tar+gzip", SVC_MEDIA_GZIP},
    };
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++) {
        if (strlen(table[i].name) == n && strncasecmp(content_type, table[i].name, n) == 0) {
            return table[i].media;
        }
    }
    return n == 0 ? SVC_MEDIA_NONE : SVC_MEDIA_OTHER;
}

/* Parses one entity tag at *p ("\"...\"" or W/"..."), advancing *p past it. Sets
 * *version to its digits' value, or -1 when it is not all digits. False at malformed text. */
static bool next_tag(const char **p, int64_t *version) {
    const char *s = *p;
    while (*s == ' ' || *s == '\t' || *s == ',') {
        s++;
    }
    if (*s == '\0') {
        return false;
    }
    if (s[0] == 'W' && s[1] == '/') {
        s += 2;
    }
    if (*s != '"') {
        return false;
    }
    s++;
    int64_t v = 0;
    bool digits = *s != '"';
    while (*s && *s != '"') {
        if (!isdigit((unsigned char)*s) || v > INT64_MAX / 10 - 10) {
            digits = false;
        } else {
            v = v * 10 + (*s - '0');
        }
        s++;
    }
    if (*s != '"') {
        return false;
    }
    *p = s + 1;
    *version = digits ? v : -1;
    return true;
}

bool svc_etag_matches(const char *if_none_match, int64_t version) {
    if (if_none_match == NULL) {
        return false;
    }
    const char *p = if_none_match;
    while (*p == ' ') {
        p++;
    }
    if (p[0] == '*') {
        return true;
    }
    int64_t v = 0;
    while (next_tag(&p, &v)) {
        if (v == version) {
            return true;
        }
    }
    return false;
}

int64_t svc_etag_version(const char *if_none_match) {
    if (if_none_match == NULL) {
        return -1;
    }
    const char *p = if_none_match;
    int64_t v = -1;
    if (!next_tag(&p, &v)) {
        return -1;
    }
    return v;
}

void svc_copy(char *dst, size_t size, const char *src) {
    size_t n = strlen(src);
    if (n >= size) {
        n = size - 1;
    }
    memcpy(dst, src, n);
    dst[n] = '\0';
}

static int hex_value(char c) {
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

size_t svc_unescape(char *s) {
    char *out = s;
    for (const char *in = s; *in;) {
        int hi = in[0] == '%' ? hex_value(in[1]) : -1;
        int lo = hi >= 0 ? hex_value(in[2]) : -1;
        if (lo >= 0 && (hi | lo) != 0) {
            *out++ = (char)(hi * 16 + lo);
            in += 3;
        } else {
            *out++ = *in++;
        }
    }
    *out = '\0';
    return (size_t)(out - s);
}

bool svc_accepts_event_stream(const char *accept) {
    if (accept == NULL) {
        return false;
    }
    for (const char *p = accept; *p; p++) {
        if (strncasecmp(p, "text/event-stream", 17) == 0) {
            return true;
        }
    }
    return false;
}
