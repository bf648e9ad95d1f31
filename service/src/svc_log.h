/* svc_log: JSON-lines logs on stderr, one object per line. Stateless (stderr is the only
 * shared thing, and one fputs per line keeps lines whole between threads). */
#ifndef SERVICE_SVC_LOG_H
#define SERVICE_SVC_LOG_H

#include <jansson.h>

/* Writes {"ts": "...Z", "level": level, "event": event, ...fields}. fields is stolen
 * (may be NULL). Never fails loudly: a log line that cannot be built is dropped. */
void svc_log(const char *level, const char *event, json_t *fields);

/* Milliseconds since the Unix epoch (CLOCK_REALTIME) and a monotonic clock in ms. */
long long svc_now_ms(void);
long long svc_mono_ms(void);
double svc_mono_seconds(void);

#endif
