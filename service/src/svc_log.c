/* JSON-lines logger and clocks of the daemon. */
#include "svc_log.h"

#include <errno.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

long long svc_now_ms(void) {
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (long long)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

long long svc_mono_ms(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long long)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

double svc_mono_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static void format_ts(char buf[32]) {
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    struct tm tm;
    gmtime_r(&ts.tv_sec, &tm);
    size_t n = strftime(buf, 32, "%Y-%m-%dT%H:%M:%S", &tm);
    if (n == 0 || n + 6 > 32) {
        buf[0] = '\0';
        return;
    }
    /* Milliseconds after the seconds; 3 digits always fit. */
    int ms = (int)(ts.tv_nsec / 1000000) % 1000;
    buf[n] = '.';
    buf[n + 1] = (char)('0' + ms / 100);
    buf[n + 2] = (char)('0' + ms / 10 % 10);
    buf[n + 3] = (char)('0' + ms % 10);
    buf[n + 4] = 'Z';
    buf[n + 5] = '\0';
}

/* One write(2) of a whole line to stderr: lines of different threads never interleave
 * (Linux keeps one write to a file or pipe whole), and there is one system call per
 * line. A failed log write has nowhere better to go. */
static void write_line(const char *p, size_t n) {
    while (n > 0) {
        ssize_t k = write(STDERR_FILENO, p, n);
        if (k < 0 && errno == EINTR) {
            continue;
        }
        if (k <= 0) {
            return;
        }
        p += k;
        n -= (size_t)k;
    }
}

void svc_log(const char *level, const char *event, json_t *fields) {
    json_t *obj = json_object();
    if (obj == NULL) {
        json_decref(fields);
        return;
    }
    char ts[32];
    format_ts(ts);
    json_object_set_new(obj, "ts", json_string(ts));
    json_object_set_new(obj, "level", json_string(level));
    json_object_set_new(obj, "event", json_string(event));
    if (fields != NULL) {
        json_object_update(obj, fields);
        json_decref(fields);
    }
    char *line = json_dumps(obj, JSON_COMPACT);
    json_decref(obj);
    if (line == NULL) {
        return;
    }
    size_t n = strlen(line);
    char *with_nl = realloc(line, n + 2);
    if (with_nl == NULL) {
        free(line);
        return;
    }
    with_nl[n] = '\n';
    write_line(with_nl, n + 1);
    free(with_nl);
}

/* Appends s as the body of a JSON string (no quotes) to buf at *pos, keeping room for
 * the terminator; stops early (dropping the rest of s) when buf is full. */
static void put_escaped(char *buf, size_t size, size_t *pos, const char *s) {
    static const char hex[] = "0123456789abcdef";
    for (; *s != '\0'; s++) {
        unsigned char c = (unsigned char)*s;
        char esc[7];
        size_t k = 0;
        if (c == '"' || c == '\\') {
            esc[k++] = '\\';
            esc[k++] = (char)c;
        } else if (c < 0x20 || c >= 0x7f) {
            memcpy(esc, "\\u00", 4);
            esc[4] = hex[c >> 4];
            esc[5] = hex[c & 15];
            k = 6;
        } else {
            esc[k++] = (char)c;
        }
        if (*pos + k + 1 > size) {
            return;
        }
        memcpy(buf + *pos, esc, k);
        *pos += k;
    }
}

/* Appends formatted text; false when it does not fit. */
#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
static bool
put_fmt(char *buf, size_t size, size_t *pos, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    int k = vsnprintf(buf + *pos, size - *pos, fmt, ap);
    va_end(ap);
    if (k < 0 || (size_t)k >= size - *pos) {
        return false;
    }
    *pos += (size_t)k;
    return true;
}

void svc_log_request(const char *request_id, const char *method, const char *path, unsigned status,
                     double ms, int aborted, const char *job_id) {
    char buf[4096];
    size_t pos = 0;
    char ts[32];
    format_ts(ts);
    bool ok = put_fmt(buf, sizeof buf, &pos,
                      "{\"ts\":\"%s\",\"level\":\"info\",\"event\":\"request\","
                      "\"request_id\":\"",
                      ts);
    put_escaped(buf, sizeof buf, &pos, request_id);
    ok = ok && put_fmt(buf, sizeof buf, &pos, "\",\"method\":\"");
    put_escaped(buf, sizeof buf, &pos, method);
    ok = ok && put_fmt(buf, sizeof buf, &pos, "\",\"path\":\"");
    /* The path may be long: leave room for the fields after it. */
    put_escaped(buf, sizeof buf - 160, &pos, path);
    ok = ok && put_fmt(buf, sizeof buf, &pos, "\",\"status\":%u,\"ms\":%.3f", status, ms);
    if (ok && aborted >= 0) {
        ok = put_fmt(buf, sizeof buf, &pos, ",\"aborted\":%d", aborted);
    }
    if (ok && job_id != NULL && job_id[0] != '\0') {
        ok = put_fmt(buf, sizeof buf, &pos, ",\"job_id\":\"");
        put_escaped(buf, sizeof buf - 4, &pos, job_id);
        ok = ok && put_fmt(buf, sizeof buf, &pos, "\"");
    }
    ok = ok && put_fmt(buf, sizeof buf, &pos, "}\n");
    if (ok) {
        write_line(buf, pos);
    }
}
