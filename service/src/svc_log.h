/* svc_log: JSON-lines logs on stderr, one object per line. Stateless (stderr is the only
 * shared thing, and one write(2) per line keeps lines whole between threads). */
#ifndef SERVICE_SVC_LOG_H
#define SERVICE_SVC_LOG_H

#include <jansson.h>

/* Writes {"ts": "...Z", "level": level, "event": event, ...fields}. fields is stolen
 * (may be NULL). Never fails loudly: a log line that cannot be built is dropped. */
void svc_log(const char *level, const char *event, json_t *fields);

/* The access log line of one request, formatted without building a JSON object:
 * {"ts", "level": "info", "event": "request", "request_id", "method", "path", "status",
 * "ms", ["aborted": aborted when >= 0], ["job_id" when non-empty]}. Bytes of method and
 * path outside printable ASCII are written as \u00XX escapes. */
void svc_log_request(const char *request_id, const char *method, const char *path, unsigned status,
                     double ms, int aborted, const char *job_id);

/* Milliseconds since the Unix epoch (CLOCK_REALTIME) and a monotonic clock in ms. */
long long svc_now_ms(void);
long long svc_mono_ms(void);
double svc_mono_seconds(void);

#endif
