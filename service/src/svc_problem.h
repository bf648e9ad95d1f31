/* svc_problem: RFC 9457 problem details (application/problem+json). Pure. */
#ifndef SERVICE_SVC_PROBLEM_H
#define SERVICE_SVC_PROBLEM_H

#include "core/status.h"

#include <jansson.h>

#define SVC_PROBLEM_TYPE_PREFIX "urn:bvhopt:problem:"

/* The reason phrase of an HTTP status ("Not Found"); "Error" for one not in the table. */
const char *svc_http_reason(unsigned status);

/* A new problem object {type, title, status, detail, instance, request_id}. slug is the
 * problem type without the prefix; detail, instance and request_id may be NULL. NULL when
 * out of memory. */
json_t *svc_problem_new(unsigned status, const char *slug, const char *detail, const char *instance,
                        const char *request_id);

/* Adds errors: [{file, line, column, message}] when err carries a source location (a
 * parse error). Returns 0, or -1 when out of memory. */
int svc_problem_add_location(json_t *problem, const bo_error *err);

/* The {file, line, column, message} array of err, or an empty array without a location. */
json_t *svc_problem_errors(const bo_error *err);

#endif
