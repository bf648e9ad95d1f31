/* svc_server: one bvhoptd instance. create does the whole start-up (folders, store
 * recovery, scene store, stale *.tmp removal, workers, the HTTP listener); drain is the
 * graceful stop of SIGTERM (POSTs answer 503, running pipelines are interrupted and
 * their jobs requeued, waiting connections resumed); destroy stops HTTP and frees. */
#ifndef SERVICE_SVC_SERVER_H
#define SERVICE_SVC_SERVER_H

#include "core/status.h"
#include "service/svc_config.h"

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct svc_server svc_server;

/* cfg is copied. On failure *out is NULL and err says which step failed. */
bo_status svc_server_create(const svc_config *cfg, svc_server **out /* out */, bo_error *err);

/* The port actually bound (the ephemeral one for port 0). */
uint16_t svc_server_port(const svc_server *srv);

/* Graceful drain; idempotent. Returns the store's error if requeueing failed. */
bo_status svc_server_drain(svc_server *srv, bo_error *err);

/* True after a drain whose timeout passed with a worker still inside a pipeline phase
 * that polls no cancel hook. Its job is requeued already; the process should exit with
 * _exit (no atexit work while that thread runs). */
bool svc_server_workers_running(const svc_server *srv);

/* Drains if needed, stops HTTP, frees (all but what a still-running worker uses).
 * NULL-safe. */
void svc_server_destroy(svc_server *srv);

#ifdef __cplusplus
}
#endif

#endif
