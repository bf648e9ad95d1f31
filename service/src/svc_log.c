/* JSON-lines logger and clocks of the daemon. */
#include "svc_log.h"

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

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
    /* One locked write per line; a failed log write has nowhere better to go. */
    flockfile(stderr);
    if (fputs(line, stderr) != EOF) {
        (void)fputc('\n', stderr);
    }
    funlockfile(stderr);
    free(line);
}
