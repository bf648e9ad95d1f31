/* Command line of bvhoptd -> svc_config. Every value is range-checked here so the
 * server never sees a nonsense setting. */
#include "service/svc_config.h"

#include "svc_query.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

#ifndef BO_BUNDLED_SCENES_DIR
#define BO_BUNDLED_SCENES_DIR "scenes/files"
#endif

static const char usage_text[] =
    "usage: bvhoptd [--listen HOST:PORT] [--data DIR] [--workers N] [--scenes DIR]\n"
    "               [--tokens FILE] [--max-queue N] [--max-body BYTES]\n"
    "               [--max-triangles N] [--max-pixels N] [--povray PATH]\n"
    "               [--http-threads N] [--max-connections N] [--per-ip N]\n"
    "               [--timeout SECONDS] [--max-attempts N] [--openapi FILE]\n"
    "               [--drain-timeout SECONDS] [--header-timeout SECONDS]\n"
    "               [--retain-days N] [--max-disk SIZE] [--sweep-interval SECONDS]\n"
    "               [--sync full|normal] [--store LOCATION] [--node NAME]\n"
    "               [--lease-seconds N]\n"
    "  --listen       address to bind (default 127.0.0.1:8080; port 0 = ephemeral)\n"
    "  --data         state folder: jobs.db, jobs/<id>/, scenes/ (default ./bvhoptd-data);\n"
    "                 daemons sharing a queue share this folder (a shared file system)\n"
    "  --tokens       bearer tokens, one per line (required for a non-loopback --listen)\n"
    "  --max-queue    queued jobs before 429 (default 1000; 0 = no cap)\n"
    "  --max-body     upload bytes before 413 (default 64 MiB)\n"
    "  --max-triangles, --max-pixels  per-job caps (default 50000000 and 8192*8192; 0 = none)\n"
    "  --drain-timeout  seconds SIGTERM waits for running jobs to stop before requeueing\n"
    "                 them and exiting anyway (default 10)\n"
    "  --header-timeout  seconds a client has to send its whole request headers before\n"
    "                 the connection is closed (default 10)\n"
    "  --retain-days  ended jobs' artifacts and unused uploads are removed after N days\n"
    "                 (default 0: kept)\n"
    "  --max-disk     artifacts and uploads past SIZE (e.g. 20G) are removed, ended jobs\n"
    "                 oldest first, then uploads no kept job uses (default 0: no cap)\n"
    "  --sweep-interval  seconds between retention sweeps (default 60; one runs at start)\n"
    "  --sync         full (default): a job is on disk before its 202, and survives a power\n"
    "                 loss; normal: no fsync per commit, so a power loss (not a crash) may\n"
    "                 lose the last accepted jobs\n"
    "  --store        the job queue: sqlite:PATH (default: sqlite:DATA/jobs.db, one daemon)\n"
    "                 or postgresql://... (a libpq URI; several daemons share the queue)\n"
    "  --node         this daemon's name on the jobs it claims (default: the host name);\n"
    "                 daemons sharing a queue need different names\n"
    "  --lease-seconds  a claimed job whose daemon sent no heartbeat this long goes back\n"
    "                 to the queue (default 30)\n"
    "On start, one JSON line {\"event\":\"listening\",...} is printed on stdout.\n";

const char *svc_config_usage(void) {
    return usage_text;
}

void svc_config_defaults(svc_config *cfg) {
    memset(cfg, 0, sizeof *cfg);
    svc_copy(cfg->host, sizeof cfg->host, "127.0.0.1");
    cfg->port = 8080;
    svc_copy(cfg->data_dir, sizeof cfg->data_dir, "bvhoptd-data");
    /* Compile-time path of the repository's scenes; Docker passes --scenes. */
    if (strlen(BO_BUNDLED_SCENES_DIR) < sizeof cfg->scenes_dir) {
        svc_copy(cfg->scenes_dir, sizeof cfg->scenes_dir, BO_BUNDLED_SCENES_DIR);
    }
    cfg->workers = 1;
    cfg->http_threads = 2;
    cfg->max_queue = 1000;
    cfg->max_body = UINT64_C(64) * 1024 * 1024;
    /* Caps a shared service wants by default: 50 M triangles is ~4 GB of tree and mesh;
     * 8192 x 8192 is 800 MB of float image. Both can be raised (0 = no cap). */
    cfg->max_triangles = 50000000u;
    cfg->max_pixels = 8192ull * 8192ull;
    cfg->max_connections = 256;
    cfg->per_ip_connections = 64;
    cfg->timeout_seconds = 30;
    cfg->max_attempts = 3;
    cfg->drain_timeout_seconds = 10;
    cfg->header_timeout_seconds = 10;
    cfg->sweep_interval_seconds = 60;
    cfg->lease_seconds = JOB_LEASE_MS_DEFAULT / 1000;
}

bool svc_config_host_is_loopback(const char *host) {
    if (strcmp(host, "localhost") == 0 || strcmp(host, "::1") == 0) {
        return true;
    }
    return strncmp(host, "127.", 4) == 0;
}

static bo_status parse_u64(const char *opt, const char *text, uint64_t lo, uint64_t hi,
                           uint64_t *out, bo_error *err) {
    if (text == NULL || text[0] < '0' || text[0] > '9') {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "%s: expected a number, got '%s'", opt,
                            text ? text : "");
    }
    errno = 0;
    char *end = NULL;
    unsigned long long v = strtoull(text, &end, 10);
    if (errno != 0 || *end != '\0' || v < lo || v > hi) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "%s: expected %llu..%llu, got '%s'", opt,
                            (unsigned long long)lo, (unsigned long long)hi, text);
    }
    *out = v;
    return BO_OK;
}

bo_status svc_config_parse_listen(const char *text, char host[SVC_HOST_SIZE], uint16_t *port,
                                  bo_error *err) {
    const char *colon = strrchr(text, ':');
    if (colon == NULL) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "--listen: expected HOST:PORT, got '%s'",
                            text);
    }
    const char *h = text;
    size_t n = (size_t)(colon - text);
    if (n >= 2 && h[0] == '[' && h[n - 1] == ']') {
        h++;
        n -= 2;
    } else if (memchr(h, ':', n) != NULL) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "--listen: an IPv6 address goes in brackets, got '%s'", text);
    }
    if (n >= SVC_HOST_SIZE) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "--listen: host too long in '%s'", text);
    }
    uint64_t p = 0;
    bo_status st = parse_u64("--listen port", colon + 1, 0, 65535, &p, err);
    if (st != BO_OK) {
        return st;
    }
    if (n == 0) {
        svc_copy(host, SVC_HOST_SIZE, "127.0.0.1");
    } else {
        memcpy(host, h, n);
        host[n] = '\0';
    }
    *port = (uint16_t)p;
    return BO_OK;
}

bo_status svc_config_parse_size(const char *opt, const char *text, uint64_t *out, bo_error *err) {
    if (text == NULL || text[0] < '0' || text[0] > '9') {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "%s: expected a size like 500M or 20G, got '%s'", opt,
                            text ? text : "");
    }
    errno = 0;
    char *end = NULL;
    unsigned long long v = strtoull(text, &end, 10);
    static const char units[] = "KMGT";
    unsigned shift = 0;
    const char *unit = *end != '\0' ? strchr(units, *end & ~0x20) : NULL;
    if (unit != NULL) {
        shift = 10u * (unsigned)(unit - units + 1);
        end++;
    }
    if (shift > 0 && end[0] == 'i' && end[1] == 'B') {
        end += 2;
    } else if (end[0] == 'B') {
        end++;
    }
    if (errno != 0 || *end != '\0' || v > (UINT64_C(1) << 50) >> shift) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "%s: expected a size like 500M or 20G, got '%s'", opt, text);
    }
    *out = (uint64_t)v << shift;
    return BO_OK;
}

static bo_status set_path(char *dst, const char *opt, const char *value, bo_error *err) {
    if (value == NULL || value[0] == '\0' || strlen(value) >= SVC_PATH_SIZE) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "%s: expected a path of 1-%d bytes", opt,
                            SVC_PATH_SIZE - 1);
    }
    svc_copy(dst, SVC_PATH_SIZE, value);
    return BO_OK;
}

/* One option with its value; *handled false for an unknown option. */
static bo_status parse_option(svc_config *cfg, const char *opt, const char *val, bool *handled,
                              bo_error *err) {
    uint64_t v = 0;
    bo_status st = BO_OK;
    *handled = true;
    if (strcmp(opt, "--listen") == 0) {
        return svc_config_parse_listen(val ? val : "", cfg->host, &cfg->port, err);
    } else if (strcmp(opt, "--data") == 0) {
        return set_path(cfg->data_dir, opt, val, err);
    } else if (strcmp(opt, "--scenes") == 0) {
        return set_path(cfg->scenes_dir, opt, val, err);
    } else if (strcmp(opt, "--tokens") == 0) {
        return set_path(cfg->tokens_path, opt, val, err);
    } else if (strcmp(opt, "--povray") == 0) {
        return set_path(cfg->povray, opt, val, err);
    } else if (strcmp(opt, "--openapi") == 0) {
        return set_path(cfg->openapi_path, opt, val, err);
    } else if (strcmp(opt, "--workers") == 0) {
        /* 0 is a queue-only daemon (tests of a full queue, a front end for another host). */
        st = parse_u64(opt, val, 0, 64, &v, err);
        cfg->workers = (uint32_t)v;
    } else if (strcmp(opt, "--http-threads") == 0) {
        st = parse_u64(opt, val, 1, 16, &v, err);
        cfg->http_threads = (uint32_t)v;
    } else if (strcmp(opt, "--max-queue") == 0) {
        st = parse_u64(opt, val, 0, 1000000, &v, err);
        cfg->max_queue = (size_t)v;
    } else if (strcmp(opt, "--max-body") == 0) {
        st = parse_u64(opt, val, 1, UINT64_C(1) << 40, &v, err);
        cfg->max_body = v;
    } else if (strcmp(opt, "--max-triangles") == 0) {
        st = parse_u64(opt, val, 0, UINT32_MAX, &v, err);
        cfg->max_triangles = (uint32_t)v;
    } else if (strcmp(opt, "--max-pixels") == 0) {
        st = parse_u64(opt, val, 0, UINT64_C(1) << 40, &v, err);
        cfg->max_pixels = v;
    } else if (strcmp(opt, "--max-connections") == 0) {
        st = parse_u64(opt, val, 4, 100000, &v, err);
        cfg->max_connections = (uint32_t)v;
    } else if (strcmp(opt, "--per-ip") == 0) {
        st = parse_u64(opt, val, 1, 100000, &v, err);
        cfg->per_ip_connections = (uint32_t)v;
    } else if (strcmp(opt, "--timeout") == 0) {
        st = parse_u64(opt, val, 1, 3600, &v, err);
        cfg->timeout_seconds = (uint32_t)v;
    } else if (strcmp(opt, "--drain-timeout") == 0) {
        st = parse_u64(opt, val, 0, 3600, &v, err);
        cfg->drain_timeout_seconds = (uint32_t)v;
    } else if (strcmp(opt, "--header-timeout") == 0) {
        st = parse_u64(opt, val, 1, 3600, &v, err);
        cfg->header_timeout_seconds = (uint32_t)v;
    } else if (strcmp(opt, "--retain-days") == 0) {
        st = parse_u64(opt, val, 0, 36500, &v, err);
        cfg->retain_days = (uint32_t)v;
    } else if (strcmp(opt, "--sweep-interval") == 0) {
        st = parse_u64(opt, val, 1, 86400, &v, err);
        cfg->sweep_interval_seconds = (uint32_t)v;
    } else if (strcmp(opt, "--sync") == 0) {
        if (strcmp(val, "full") != 0 && strcmp(val, "normal") != 0) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "%s: expected full or normal, got '%s'",
                                opt, val);
        }
        cfg->sync_normal = strcmp(val, "normal") == 0;
    } else if (strcmp(opt, "--max-disk") == 0) {
        return svc_config_parse_size(opt, val, &cfg->max_disk, err);
    } else if (strcmp(opt, "--store") == 0) {
        return set_path(cfg->store, opt, val, err);
    } else if (strcmp(opt, "--node") == 0) {
        if (!job_store_node_is_valid(val)) {
            return bo_error_set(err, BO_ERR_INVALID_ARG,
                                "%s: expected 1-%zu characters of [A-Za-z0-9._-], got '%.80s'", opt,
                                sizeof cfg->node - 1, val ? val : "");
        }
        svc_copy(cfg->node, sizeof cfg->node, val);
    } else if (strcmp(opt, "--lease-seconds") == 0) {
        st = parse_u64(opt, val, 1, 3600, &v, err);
        cfg->lease_seconds = (uint32_t)v;
    } else if (strcmp(opt, "--max-attempts") == 0) {
        st = parse_u64(opt, val, 1, 100, &v, err);
        cfg->max_attempts = (int)v;
    } else {
        *handled = false;
    }
    return st;
}

bo_status svc_config_parse_args(svc_config *cfg, int argc, char **argv, bool *show_help,
                                bo_error *err) {
    if (show_help) {
        *show_help = false;
    }
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        if (arg == NULL) {
            break; /* argv[argc] is NULL; a short argc never reads past it */
        }
        if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            if (show_help) {
                *show_help = true;
            }
            return BO_OK;
        }
        /* Both "--opt value" and "--opt=value". */
        char opt[64];
        const char *val = NULL;
        const char *eq = strchr(arg, '=');
        if (eq != NULL && (size_t)(eq - arg) < sizeof opt) {
            memcpy(opt, arg, (size_t)(eq - arg));
            opt[eq - arg] = '\0';
            val = eq + 1;
        } else if (strlen(arg) < sizeof opt) {
            svc_copy(opt, sizeof opt, arg);
            val = i + 1 < argc ? argv[i + 1] : NULL;
            if (val != NULL) {
                i++;
            }
        } else {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "unknown option '%.60s...'", arg);
        }
        bool handled = false;
        bo_status st = parse_option(cfg, opt, val, &handled, err);
        if (st != BO_OK) {
            return st;
        }
        if (!handled) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "unknown option '%s'", opt);
        }
    }
    return BO_OK;
}
