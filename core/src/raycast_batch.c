/* Ray batches on several threads: work items of chunk_rays consecutive rays are handed
 * out through one atomic counter; every ray's result goes to its own slot, so the output
 * is the same for any thread count and chunk size. The caller's thread works too. */
#include "core/raycast.h"
#include "raycast_internal.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#define MAX_THREADS 1024u

typedef struct batch {
    const ray_bvh *rb;
    const ray *rays;
    size_t n_rays;
    size_t chunk;
    bool occlusion; /* occluded[] instead of hits[] */
    ray_hit *hits;
    uint8_t *occluded;
    ray_counters *per_ray;
    atomic_size_t next; /* next work item */
} batch;

typedef struct worker {
    batch *b;
    ray__entry *stack; /* rb->stack_need entries */
    ray_counters total;
    pthread_t thread;
    bool started;
} worker;

static void run_items(worker *w) {
    batch *b = w->b;
    ray_counters total = {0, 0}; /* local: neighbouring workers' totals share a line */
    for (;;) {
        size_t item = atomic_fetch_add_explicit(&b->next, 1, memory_order_relaxed);
        if (item >= (b->n_rays + b->chunk - 1) / b->chunk) {
            w->total = total;
            return;
        }
        size_t begin = item * b->chunk;
        size_t end = begin + b->chunk < b->n_rays ? begin + b->chunk : b->n_rays;
        for (size_t i = begin; i < end; ++i) {
            ray_counters c = {0, 0};
            if (b->occlusion) {
                ray__aux aux;
                ray__aux_plain(&b->rays[i], &aux);
                b->occluded[i] =
                    ray__occluded_stack(b->rb, &b->rays[i], &aux, w->stack, &c) ? 1 : 0;
            } else {
                ray__aux aux;
                ray__aux_plain(&b->rays[i], &aux);
                ray__intersect_stack(b->rb, &b->rays[i], &aux, w->stack, &b->hits[i], &c);
            }
            if (b->per_ray) {
                b->per_ray[i] = c;
            }
            total.node_visits += c.node_visits;
            total.tri_tests += c.tri_tests;
        }
    }
}

static void *thread_main(void *arg) {
    run_items(arg);
    return NULL;
}

void ray_batch_config_defaults(ray_batch_config *cfg) {
    cfg->n_threads = 1;
    cfg->chunk_rays = 256;
}

static bo_status run_batch(batch *b, const ray_batch_config *cfg, ray_counters *total,
                           bo_error *err) {
    ray_batch_config def;
    if (!cfg) {
        ray_batch_config_defaults(&def);
        cfg = &def;
    }
    if (cfg->n_threads == 0 || cfg->chunk_rays == 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "ray batch: n_threads (%u) and chunk_rays (%u) must be >= 1",
                            cfg->n_threads, cfg->chunk_rays);
    }
    if (cfg->n_threads > MAX_THREADS) {
        return bo_error_set(err, BO_ERR_LIMIT, "ray batch: %u threads (at most %u)", cfg->n_threads,
                            MAX_THREADS);
    }
    if (b->n_rays == 0) {
        return BO_OK;
    }
    if (!b->rays || (b->occlusion ? !b->occluded : !b->hits)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "ray batch: NULL ray or result array");
    }
    size_t n_items = (b->n_rays + cfg->chunk_rays - 1) / cfg->chunk_rays;
    uint32_t n_threads = cfg->n_threads;
    if ((size_t)n_threads > n_items) {
        n_threads = (uint32_t)n_items; /* >= 1: n_rays > 0 */
    }
    b->chunk = cfg->chunk_rays;
    atomic_init(&b->next, 0);
    size_t need = b->rb->stack_need > 0 ? b->rb->stack_need : 1; /* >= 2 by construction */
    worker *w = n_threads > 0 ? calloc(n_threads, sizeof *w) : NULL;
    size_t n_entries = need * n_threads;
    ray__entry *stacks = malloc(sizeof *stacks * (n_entries > 0 ? n_entries : 1));
    if (!w || !stacks) {
        free(w);
        free(stacks);
        return bo_error_set(err, BO_ERR_NOMEM, "ray batch: no memory for %u threads' stacks",
                            n_threads);
    }
    for (uint32_t i = 0; i < n_threads; ++i) {
        w[i].b = b;
        w[i].stack = stacks + need * i;
    }
    for (uint32_t i = 1; i < n_threads; ++i) {
        w[i].started = pthread_create(&w[i].thread, NULL, thread_main, &w[i]) == 0;
    }
    run_items(&w[0]);
    ray_counters sum = w[0].total;
    for (uint32_t i = 1; i < n_threads; ++i) {
        if (w[i].started) {
            pthread_join(w[i].thread, NULL);
            sum.node_visits += w[i].total.node_visits;
            sum.tri_tests += w[i].total.tri_tests;
        }
    }
    if (total) {
        total->node_visits += sum.node_visits;
        total->tri_tests += sum.tri_tests;
    }
    free(stacks);
    free(w);
    return BO_OK;
}

bo_status ray_bvh_intersect_batch(const ray_bvh *rb, const ray *rays, size_t n_rays,
                                  const ray_batch_config *cfg, ray_hit *hits, ray_counters *per_ray,
                                  ray_counters *total, bo_error *err) {
    batch b;
    memset(&b, 0, sizeof b);
    b.rb = rb;
    b.rays = rays;
    b.n_rays = n_rays;
    b.hits = hits;
    b.per_ray = per_ray;
    return run_batch(&b, cfg, total, err);
}

bo_status ray_bvh_occluded_batch(const ray_bvh *rb, const ray *rays, size_t n_rays,
                                 const ray_batch_config *cfg, uint8_t *occluded,
                                 ray_counters *per_ray, ray_counters *total, bo_error *err) {
    batch b;
    memset(&b, 0, sizeof b);
    b.rb = rb;
    b.rays = rays;
    b.n_rays = n_rays;
    b.occlusion = true;
    b.occluded = occluded;
    b.per_ray = per_ray;
    return run_batch(&b, cfg, total, err);
}
