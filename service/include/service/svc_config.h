/* svc_config: the settings of one bvhoptd process, from its command line. Pure: parsing
 * touches no file (the tokens file and folders are opened by svc_server_create). */
#ifndef SERVICE_SVC_CONFIG_H
#define SERVICE_SVC_CONFIG_H

#include "core/status.h"
#include "jobs/job_store.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SVC_PATH_SIZE 1024
#define SVC_HOST_SIZE 64

typedef struct svc_config {
    char host[SVC_HOST_SIZE]; /* numeric IPv4/IPv6 address, or "localhost" */
    uint16_t port;            /* 0 = ephemeral */
    char data_dir[SVC_PATH_SIZE];
    char scenes_dir[SVC_PATH_SIZE];   /* bundled scenes: name -> DIR/name.pov */
    char tokens_path[SVC_PATH_SIZE];  /* "" = no auth (loopback only) */
    char povray[SVC_PATH_SIZE];       /* "" = "povray" on PATH */
    char openapi_path[SVC_PATH_SIZE]; /* "" = the copy embedded at build time */
    uint32_t workers;                 /* 1; 0 = queue only */
    uint32_t http_threads;            /* MHD thread pool, 2 */
    size_t max_queue;                 /* queued jobs; 1000; 0 = no cap */
    uint64_t max_body;                /* upload bytes; 64 MiB */
    uint32_t max_triangles;           /* per job; 0 = none */
    uint64_t max_pixels;              /* width * height per job; 16384*16384 */
    uint32_t max_connections;         /* 256 */
    uint32_t per_ip_connections;      /* 64 */
    uint32_t timeout_seconds;         /* idle connection timeout, 30 */
    int max_attempts;                 /* per job before a crash fails it, 3 */
    uint32_t drain_timeout_seconds;   /* SIGTERM waits this long for workers, 10 */
    uint32_t header_timeout_seconds;  /* whole request headers within this, 10 */
    uint32_t retain_days;             /* ended jobs' artifacts kept this long; 0 = forever */
    uint64_t max_disk;                /* bytes of artifacts and uploads kept; 0 = no cap */
    uint32_t sweep_interval_seconds;  /* between retention sweeps, 60 */
    bool sync_normal;                 /* --sync normal: no fsync per commit (default full) */
    char store[SVC_PATH_SIZE];        /* --store; "" = sqlite:DATA/jobs.db */
    char node[JOB_OWNER_SIZE];        /* --node; "" = the host name */
    uint32_t lease_seconds;           /* a claim's lease without heartbeat, 30 */
} svc_config;

/* The defaults above; data_dir "./bvhoptd-data", scenes_dir the compile-time
 * ${CMAKE_SOURCE_DIR}/scenes/files. */
void svc_config_defaults(svc_config *cfg);

/* Parses argv[1..argc-1] over cfg. BO_ERR_INVALID_ARG names the bad option or value.
 * *show_help (may be NULL) is set for --help. */
bo_status svc_config_parse_args(svc_config *cfg, int argc, char **argv, bool *show_help /* out */,
                                bo_error *err);

/* Parses "HOST:PORT", "[V6]:PORT" or ":PORT" (host 127.0.0.1). */
bo_status svc_config_parse_listen(const char *text, char host[SVC_HOST_SIZE] /* out */,
                                  uint16_t *port /* out */, bo_error *err);

/* Parses a byte size: digits with an optional K, M, G or T (powers of 1024, optional
 * trailing "B" or "iB"), e.g. "500M", "20G", "1048576". */
bo_status svc_config_parse_size(const char *opt, const char *text, uint64_t *out /* out */,
                                bo_error *err);

/* True for 127.0.0.0/8, ::1 and "localhost". */
bool svc_config_host_is_loopback(const char *host);

/* The --help text. */
const char *svc_config_usage(void);

#ifdef __cplusplus
}
#endif

#endif
