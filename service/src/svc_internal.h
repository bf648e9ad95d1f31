/* The server context and the per-request state, shared by the HTTP files of the service
 * (svc_http.c, svc_respond.c and the route files). Not a public header. */
#ifndef SERVICE_SVC_INTERNAL_H
#define SERVICE_SVC_INTERNAL_H

#include "jobs/job_spec.h"
#include "jobs/job_store.h"
#include "jobs/scene_store.h"
#include "service/svc_config.h"
#include "svc_auth.h"
#include "svc_dbpool.h"
#include "svc_events.h"
#include "svc_job_cache.h"
#include "svc_lease_keeper.h"
#include "svc_metrics.h"
#include "svc_query.h"
#include "svc_retention.h"
#include "svc_route.h"
#include "svc_scene_check.h"
#include "svc_waiters.h"
#include "svc_workers.h"

#include <jansson.h>
#include <microhttpd.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>

#define SVC_FS_PATH_SIZE  4096
#define SVC_JSON_BODY_MAX (64u * 1024u)
#define SVC_RETRY_QUEUE_S "2"
#define SVC_RETRY_DRAIN_S "5"

/* How often a long-poll or an idle event stream re-reads a shared store. */
#define SVC_SHARED_RECHECK_MS 1000

typedef struct svc_server {
    svc_config cfg;
    char db_path[SVC_FS_PATH_SIZE];
    char scenes_root[SVC_FS_PATH_SIZE];  /* DATA/scenes */
    char jobs_root[SVC_FS_PATH_SIZE];    /* DATA/jobs */
    char uploads_root[SVC_FS_PATH_SIZE]; /* DATA/uploads: request bodies in flight */
    char batches_root[SVC_FS_PATH_SIZE]; /* DATA/batches/<id>.json */
    job_store_options store_opts;
    svc_tokens *tokens; /* NULL: no auth */
    svc_dbpool *db;
    job_store *node_store; /* holds this node's lock (job_store_lock_node); closed last */
    svc_events *events;
    svc_waiters *waiters;
    svc_metrics *metrics;
    svc_workers *workers;
    svc_lease_keeper *leases;
    /* The queue is shared with other daemons (PostgreSQL): a job may change without a
     * notify here, so waits re-read the store every SVC_SHARED_RECHECK_MS. */
    bool store_shared;
    svc_job_cache *job_cache; /* rendered GET /v1/jobs/{id} bodies */
    svc_scene_checks *scene_checks; /* scenes that parsed at submission */
    /* Submissions read-lock it from the scene lookup to the job insert; retention
     * write-locks it to remove a scene (svc_retention.h). */
    pthread_rwlock_t scene_lock;
    bool scene_lock_made;
    svc_retention_config retention_cfg;
    svc_retention *retention; /* NULL without --retain-days or --max-disk */
    struct MHD_Daemon *mhd;
    int listen_fd;
    uint16_t port;
    atomic_bool draining;
    bool workers_running; /* a worker outlived the drain timeout */
    atomic_uint_fast64_t n_requests;
    char *openapi; /* --openapi file contents, or NULL for the embedded copy */
    size_t openapi_len;
} svc_server;

typedef struct svc_sse svc_sse;

typedef struct svc_request {
    svc_server *srv;
    struct MHD_Connection *conn;
    char id[24];
    char method[16];
    char path[512];
    double t0;
    long long t0_wall_ms;
    unsigned status; /* 0 until a response is queued */
    svc_route route;
    svc_media media;
    /* Body: JSON in memory (capped at SVC_JSON_BODY_MAX), anything else to a file. */
    bool body_expected;
    int body_fd;
    char body_path[SVC_FS_PATH_SIZE];
    char *json;
    size_t json_len;
    uint64_t body_bytes, body_cap;
    bool too_large, body_failed;
    /* GET /v1/jobs/{id}?wait=N */
    bool poll_started;
    long long poll_deadline_ms;
    int64_t poll_version;
    svc_sse *sse; /* GET /v1/jobs/{id}/events as SSE */
} svc_request;

/* Response helpers (svc_respond.c). Each queues the response, records the status for
 * the log and metrics, and returns MHD's answer. */
enum MHD_Result svc_respond(svc_request *req, unsigned status, struct MHD_Response *resp);
/* body is stolen. */
enum MHD_Result svc_respond_json(svc_request *req, unsigned status, json_t *body);
struct MHD_Response *svc_response_json(json_t *body);
/* body (stolen) as compact JSON text with a trailing newline (malloc'd, *n bytes without
 * the terminator), or NULL. */
char *svc_json_text(json_t *body, size_t *n /* out */);
/* A JSON response over text (stolen, freed by MHD; NULL gives NULL). */
struct MHD_Response *svc_response_json_text(char *text, size_t n);
/* A problem+json response; detail may be NULL; err (may be NULL) adds errors[] when it
 * holds a source location. 401 adds WWW-Authenticate, 429 and 503 Retry-After. */
struct MHD_Response *svc_response_problem(svc_request *req, unsigned status, const char *slug,
                                          const char *detail, const bo_error *err);
enum MHD_Result svc_respond_problem(svc_request *req, unsigned status, const char *slug,
                                    const char *detail, const bo_error *err);
/* A failed operation: status and slug from svc_status_http, detail the message. */
enum MHD_Result svc_respond_error(svc_request *req, bo_status st, const bo_error *err);

/* A request header or query value (NULL when absent). */
const char *svc_header(svc_request *req, const char *name);
const char *svc_query_arg(svc_request *req, const char *name);

/* Route handlers. */
enum MHD_Result svc_handle_healthz(svc_request *req);
enum MHD_Result svc_handle_readyz(svc_request *req);
enum MHD_Result svc_handle_metrics(svc_request *req);
enum MHD_Result svc_handle_openapi(svc_request *req);
enum MHD_Result svc_handle_post_scene(svc_request *req);
enum MHD_Result svc_handle_get_scene(svc_request *req);
enum MHD_Result svc_handle_post_job(svc_request *req);
enum MHD_Result svc_handle_list_jobs(svc_request *req);
enum MHD_Result svc_handle_get_job(svc_request *req);
enum MHD_Result svc_handle_delete_job(svc_request *req);
enum MHD_Result svc_handle_report(svc_request *req);
enum MHD_Result svc_handle_artifact(svc_request *req);
enum MHD_Result svc_handle_events(svc_request *req);
enum MHD_Result svc_handle_post_batch(svc_request *req);
enum MHD_Result svc_handle_get_batch(svc_request *req);
enum MHD_Result svc_handle_batch_report(svc_request *req);

/* The SSE state of a request, freed when the request completes (svc_sse.c). */
void svc_sse_free(svc_sse *sse);

/* Stores the request's uploaded body as a scene (svc_scenes.c). */
bo_status svc_scene_store_body(svc_request *req, scene_store_info *info /* out */, bo_error *err);

/* A failed scene upload: unsafe or unusable content 422, caps 413 (svc_scenes.c). */
enum MHD_Result svc_scenes__respond_failure(svc_request *req, bo_status st, const bo_error *err);
/* {scene_id, files, bytes, main_file, existed}. */
json_t *svc_scenes__info_json(const scene_store_info *info);

/* Whether an Idempotency-Key header value is acceptable: 1-200 printable ASCII. */
bool svc_jobs__key_is_valid(const char *key);

/* Submission checks that need the server (pixel cap, scene exists and parses): false with
 * the HTTP status and problem slug to answer (svc_jobs.c). */
bool svc_jobs__check_spec(svc_server *srv, const job_spec *spec, unsigned *status,
                          const char **slug, bo_error *err);

/* Job resources (svc_job_view.c). */
json_t *svc_job_summary_json(const job_record *rec);
/* The full resource; events (may be NULL) gives eta_seconds of a running job. */
json_t *svc_job_json(job_store *store, svc_events *events, const job_record *rec);

/* The embedded openapi.yaml (generated at build time). */
extern const unsigned char svc_openapi_yaml[];
extern const size_t svc_openapi_yaml_len;

#endif
