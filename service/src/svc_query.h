/* svc_query: small pure parsers for request values: numbers in query strings, media
 * types, If-None-Match. */
#ifndef SERVICE_SVC_QUERY_H
#define SERVICE_SVC_QUERY_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Decimal digits only (no sign, no spaces), value in [lo, hi]. */
bool svc_parse_uint(const char *text, uint64_t lo, uint64_t hi, uint64_t *out /* out */);

typedef enum svc_media {
    SVC_MEDIA_NONE, /* no Content-Type */
    SVC_MEDIA_JSON,
    SVC_MEDIA_POV,
    SVC_MEDIA_TAR,
    SVC_MEDIA_GZIP,
    SVC_MEDIA_OTHER,
} svc_media;

/* The media type of a Content-Type value (parameters and case ignored). */
svc_media svc_media_parse(const char *content_type);

/* True when an If-None-Match value (a list, "*", weak tags allowed) names version. */
bool svc_etag_matches(const char *if_none_match, int64_t version);

/* The version of the first entity tag of an If-None-Match value made of digits
 * ("\"7\"" or W/"7"); -1 when there is none. */
int64_t svc_etag_version(const char *if_none_match);

/* Decodes %XX escapes of s in place and returns the new length, for MHD's
 * MHD_OPTION_UNESCAPE_CALLBACK. "%00" stays as it is: a decoded NUL would cut the C
 * string and turn "report.json%00.png" into "report.json". Malformed escapes stay too. */
size_t svc_unescape(char *s);

/* Copies src into dst[size] (size > 0), cut to fit and always NUL-terminated: the one
 * string copy of the service (callers have checked lengths; the cut is a backstop). */
void svc_copy(char *dst, size_t size, const char *src);

/* True when an Accept value lists text/event-stream. */
bool svc_accepts_event_stream(const char *accept);

#endif
