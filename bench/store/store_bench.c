/* store_bench: the job store's own queue throughput on one back end, without HTTP or the
 * pipeline: N jobs submitted on one connection, then T threads (one connection each)
 * claiming and finishing them (job_store_claim, then job_store_finish_with_artifacts with
 * four artifact records, as a bvhoptd worker ends a successful job) until the queue is
 * empty. Prints one JSON object on stdout (driven by bench/service.py --backends).
 *
 *   store_bench LOCATION [--jobs N] [--threads T] [--sync full|normal]
 *
 * LOCATION is what bvhoptd --store takes (an SQLite path or a postgresql:// URI); it
 * should hold an empty queue: every job found queued is claimed and counted. */
#include "core/status.h"
#include "jobs/job_store.h"

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <threads.h>
#include <time.h>

#define MAX_THREADS 64
#define N_ARTIFACTS 4

static const char spec_json[] =
    "{\"scene\":\"a_flat_mesh2_shadows\",\"render\":{\"width\":32,\"height\":24},"
    "\"limits\":{\"time_limit\":0.2}}";

typedef struct claimer {
    const char *location;
    const job_store_options *opts;
    size_t n_done; /* jobs claimed and finished */
    bo_status status;
    bo_error err;
} claimer;

static double now_seconds(void) {
    struct timespec ts;
    timespec_get(&ts, TIME_UTC);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* Claims and finishes jobs on its own connection until none is queued. */
static int claim_loop(void *arg) {
    claimer *c = arg;
    static const char sha[] = "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";
    static const char *const names[N_ARTIFACTS] = {"image.exr", "preview.png", "convergence.json",
                                                   "report.json"};
    job_artifact_record arts[N_ARTIFACTS];
    for (size_t i = 0; i < N_ARTIFACTS; i++) {
        arts[i] = (job_artifact_record){
            .name = names[i], .path = names[i], .bytes = 1000 + (int64_t)i, .sha256 = sha};
    }
    job_store *store = NULL;
    c->status = job_store_open(c->location, c->opts, &store, &c->err);
    while (c->status == BO_OK) {
        job_record *rec = NULL;
        bo_status st = job_store_claim(store, &rec, &c->err);
        if (st == BO_ERR_NOT_FOUND) {
            bo_error_clear(&c->err);
            break;
        }
        c->status = st;
        if (st == BO_OK) {
            c->status = job_store_finish_with_artifacts(store, rec->id, JOB_STATE_SUCCEEDED, NULL,
                                                        arts, N_ARTIFACTS, &c->err);
            c->n_done += c->status == BO_OK ? 1u : 0u;
        }
        job_record_free(rec);
    }
    job_store_close(store);
    return 0;
}

static bool parse_count(const char *text, long max, long *out) {
    char *end = NULL;
    long v = strtol(text, &end, 10);
    if (end == text || *end != '\0' || v < 1 || v > max) {
        return false;
    }
    *out = v;
    return true;
}

static int usage(void) {
    (void)fprintf(stderr, "usage: store_bench LOCATION [--jobs N] [--threads T] "
                          "[--sync full|normal]\n");
    return 2;
}

/* Submits n jobs on one connection; the seconds it took in *seconds. */
static bo_status submit_all(const char *location, const job_store_options *opts, long n,
                            double *seconds, bo_error *err) {
    job_store *store = NULL;
    bo_status st = job_store_open(location, opts, &store, err);
    double t0 = now_seconds();
    for (long i = 0; st == BO_OK && i < n; i++) {
        char id[JOB_ID_SIZE];
        st = job_store_submit(store, spec_json, JOB_PRIORITY_DEFAULT, NULL, NULL, 0, id, NULL, err);
    }
    *seconds = now_seconds() - t0;
    job_store_close(store);
    return st;
}

int main(int argc, char **argv) {
    if (argc < 2 || argv[1][0] == '-') {
        return usage();
    }
    const char *location = argv[1];
    long n_jobs = 1000, n_threads = 1;
    bool sync_full = true;
    for (int i = 2; i < argc; i++) {
        if (strcmp(argv[i], "--jobs") == 0 && i + 1 < argc) {
            if (!parse_count(argv[++i], 10000000, &n_jobs)) {
                return usage();
            }
        } else if (strcmp(argv[i], "--threads") == 0 && i + 1 < argc) {
            if (!parse_count(argv[++i], MAX_THREADS, &n_threads)) {
                return usage();
            }
        } else if (strcmp(argv[i], "--sync") == 0 && i + 1 < argc) {
            ++i;
            if (strcmp(argv[i], "full") != 0 && strcmp(argv[i], "normal") != 0) {
                return usage();
            }
            sync_full = strcmp(argv[i], "full") == 0;
        } else {
            return usage();
        }
    }
    job_store_options opts;
    job_store_options_defaults(&opts);
    opts.sync_full = sync_full;
    (void)snprintf(opts.node, sizeof opts.node, "%s", "store-bench");

    bo_error err;
    bo_error_clear(&err);
    double submit_s = 0;
    if (submit_all(location, &opts, n_jobs, &submit_s, &err) != BO_OK) {
        (void)fprintf(stderr, "store_bench: submit to %s: %s\n", location, err.message);
        return 1;
    }

    claimer cs[MAX_THREADS];
    thrd_t ts[MAX_THREADS];
    long n_started = 0;
    double t0 = now_seconds();
    for (long i = 0; i < n_threads; i++) {
        cs[i] = (claimer){.location = location, .opts = &opts, .status = BO_OK};
        bo_error_clear(&cs[i].err);
        if (thrd_create(&ts[i], claim_loop, &cs[i]) != thrd_success) {
            (void)fprintf(stderr, "store_bench: cannot start thread %ld\n", i);
            break;
        }
        n_started++;
    }
    for (long i = 0; i < n_started; i++) {
        (void)thrd_join(ts[i], NULL);
    }
    double claim_s = now_seconds() - t0;
    size_t n_done = 0;
    int rc = n_started == n_threads ? 0 : 1;
    for (long i = 0; i < n_started; i++) {
        n_done += cs[i].n_done;
        if (cs[i].status != BO_OK) {
            (void)fprintf(stderr, "store_bench: claimer %ld on %s: %s: %s\n", i, location,
                          bo_status_name(cs[i].status), cs[i].err.message);
            rc = 1;
        }
    }
    if (n_done != (size_t)n_jobs) {
        (void)fprintf(stderr, "store_bench: %zu jobs claimed and finished, %ld submitted\n", n_done,
                      n_jobs);
        rc = 1;
    }
    job_store *probe = NULL;
    const char *backend = "?";
    if (job_store_open(location, &opts, &probe, &err) == BO_OK) {
        backend = job_store_backend_name(probe);
    }
    printf("{\"backend\":\"%s\",\"jobs\":%ld,\"threads\":%ld,\"sync\":\"%s\","
           "\"submit_seconds\":%.6f,\"submit_per_s\":%.1f,\"claim_finish_seconds\":%.6f,"
           "\"claim_finish_per_s\":%.1f,\"finished\":%zu}\n",
           backend, n_jobs, n_threads, sync_full ? "full" : "normal", submit_s,
           (double)n_jobs / submit_s, claim_s, (double)n_done / claim_s, n_done);
    job_store_close(probe);
    if (fflush(stdout) != 0) {
        rc = 1;
    }
    return rc;
}
