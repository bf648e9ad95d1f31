/* svc_route: the URL table of bvhoptd /v1. Pure: a method and a decoded path in, the
 * route and its parameters out. Ids are validated here, so no malformed id reaches a
 * store (a bad job id or artifact name is simply "no such route": 404). */
#ifndef SERVICE_SVC_ROUTE_H
#define SERVICE_SVC_ROUTE_H

#include "jobs/job_store.h"

#include <stdbool.h>

typedef enum svc_route_id {
    SVC_ROUTE_NONE, /* 404 */
    SVC_ROUTE_HEALTHZ,
    SVC_ROUTE_READYZ,
    SVC_ROUTE_METRICS,
    SVC_ROUTE_OPENAPI,
    SVC_ROUTE_SCENES,
    SVC_ROUTE_SCENE, /* GET /v1/scenes/{scene_id} */
    SVC_ROUTE_JOBS,
    SVC_ROUTE_JOB,
    SVC_ROUTE_JOB_REPORT,
    SVC_ROUTE_JOB_EVENTS,
    SVC_ROUTE_JOB_ARTIFACT,
    SVC_ROUTE_BATCHES,      /* POST /v1/batches */
    SVC_ROUTE_BATCH,        /* GET /v1/batches/{id} (id in job_id: the same form) */
    SVC_ROUTE_BATCH_REPORT, /* GET /v1/batches/{id}/report */
    SVC_ROUTE_UI,           /* GET /ui and the dashboard's files under /ui/ (svc_ui.h) */
} svc_route_id;

typedef enum svc_method {
    SVC_METHOD_GET,
    SVC_METHOD_HEAD,
    SVC_METHOD_POST,
    SVC_METHOD_DELETE,
    SVC_METHOD_OTHER,
} svc_method;

#define SVC_ARTIFACT_NAME_SIZE 64

typedef struct svc_route {
    svc_route_id id;
    svc_method method;
    bool method_allowed;      /* false: answer 405 with `allow` */
    const char *allow;        /* "GET, HEAD", ... (static) */
    char job_id[JOB_ID_SIZE]; /* for the job routes */
    char artifact[SVC_ARTIFACT_NAME_SIZE];
    char scene_id[65];
    char ui_path[32]; /* SVC_ROUTE_UI: "/ui" or "/ui/<file>" as requested */
} svc_route;

svc_method svc_method_parse(const char *method);

/* Matches path (already percent-decoded by MHD, without the query). */
void svc_route_match(const char *method, const char *path, svc_route *out /* out */);

/* True for 1-63 characters of [A-Za-z0-9._-] not starting with '.' (as job_store). */
bool svc_artifact_name_is_valid(const char *name);

/* True for the routes that answer without a bearer token. */
bool svc_route_is_public(svc_route_id id);

/* True for the routes with a request body (POST /v1/scenes, POST /v1/jobs). */
bool svc_route_has_body(const svc_route *route);

#endif
