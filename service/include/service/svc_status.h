/* The one table that maps bo_status to HTTP: every error response of bvhoptd takes
 * its status code and problem type from here. */
#ifndef SERVICE_SVC_STATUS_H
#define SERVICE_SVC_STATUS_H

#include "core/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct svc_http_status {
    int code;            /* 400, 404, 413, 422, 500, ... */
    const char *reason;  /* "Not Found" */
    const char *problem; /* the problem+json "type" slug, e.g. "scene-parse-error" */
} svc_http_status;

/* The HTTP status for a failed operation. BO_OK maps to 200. */
svc_http_status svc_status_http(bo_status status);

#ifdef __cplusplus
}
#endif

#endif
