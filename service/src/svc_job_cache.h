/* svc_job_cache: the rendered JSON of GET /v1/jobs/{id}, kept per (job id, version).
 * A job's version goes up on every change to it, in any process sharing the database, so
 * a copy whose version matches the stored one (job_store_get_version, one indexed read)
 * is current. Direct-mapped by job id: a newer entry replaces an older one in its slot.
 * Only resources that do not change with time go in (not a running job: its eta does). */
#ifndef SERVICE_SVC_JOB_CACHE_H
#define SERVICE_SVC_JOB_CACHE_H

#include "core/status.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct svc_job_cache svc_job_cache;

/* A cache of n_slots entries (at least 1). */
bo_status svc_job_cache_create(size_t n_slots, svc_job_cache **out /* out */, bo_error *err);
/* NULL-safe. */
void svc_job_cache_destroy(svc_job_cache *c);

/* Copies the body cached for (id, version) into a new malloc'd buffer: true and
 * *body / *n set (the caller frees *body), or false when not cached (or out of memory). */
bool svc_job_cache_get(svc_job_cache *c, const char *id, int64_t version, char **body /* out */,
                       size_t *n /* out */);

/* Keeps a copy of body (n bytes) for (id, version); best effort (dropped when out of
 * memory). An entry of an older version of the same job is replaced. */
void svc_job_cache_put(svc_job_cache *c, const char *id, int64_t version, const char *body,
                       size_t n);

#endif
