/* Ray batches on several threads: work items of chunk_rays consecutive rays are handed
 * out through one atomic counter; every ray's result goes to its own slot, so the output
 * is the same for any thread count and chunk size. The caller's thread works too. */
#include "core/raycast.h"
#include "raycast_internal.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>

#define MAX_THREADS 1024u

/* The runner shared with the packet batches (raycast_packet_batch.c). */
typedef struct runner {
    size_t n_rays, chunk, n_items;
    ray__batch_item item;
    void *ctx;
    atomic_size_t next; /* next work item */
} runner;

typedef struct worker {
    runner *run;
    void *stack;
    ray_counters total;
    pthread_t thread;
    bool started;
} worker;

static void run_items(worker *w) {
    runner *run = w->run;
    ray_counters total = {0, 0}; /* local: neighbouring workers' totals share a line */
    for (;;) {
        size_t item = atomic_fetch_add_explicit(&run->next, 1, memory_order_relaxed);
        if (item >= run->n_items) {
            w->total = total;
            return;
        }
        size_t begin = item * run->chunk;
        size_t end = begin + run->chunk < run->n_rays ? begin + run->chunk : run->n_rays;
        run->item(run->ctx, w->stack, begin, end, &total);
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

bo_status ray__batch_check(const ray_batch_config *cfg, bo_error *err) {
    if (cfg->n_threads == 0 || cfg->chunk_rays == 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "ray batch: n_threads (%u) and chunk_rays (%u) must be >= 1",
                            cfg->n_threads, cfg->chunk_rays);
    }
    if (cfg->n_threads > MAX_THREADS) {
        return bo_error_set(err, BO_ERR_LIMIT, "ray batch: %u threads (at most %u)", cfg->n_threads,
                            MAX_THREADS);
    }
    return BO_OK;
}

bo_status ray__batch_run(size_t n_rays, const ray_batch_config *cfg, size_t chunk_align,
                         size_t stack_bytes, ray__batch_item item, void *ctx,
                         ray_counters *total, bo_error *err) {
    runner run = {.n_rays = n_rays, .item = item, .ctx = ctx};
    run.chunk = ((size_t)cfg->chunk_rays + chunk_align - 1) / chunk_align * chunk_align;
    run.n_items = (n_rays + run.chunk - 1) / run.chunk;
    uint32_t n_threads = cfg->n_threads;
    if ((size_t)n_threads > run.n_items) {
        n_threads = (uint32_t)run.n_items; /* >= 1: n_rays > 0 */
    }
    atomic_init(&run.next, 0);
    stack_bytes = (stack_bytes + 63) / 64 * 64; /* each thread's stack on its own lines */
    worker *w = calloc(n_threads, sizeof *w);
    unsigned char *stacks = malloc(stack_bytes * n_threads);
    if (!w || !stacks) {
        free(w);
        free(stacks);
        return bo_error_set(err, BO_ERR_NOMEM, "ray batch: no memory for %u threads' stacks",
                            n_threads);
    }
    for (uint32_t i = 0; i < n_threads; ++i) {
        w[i].run = &run;
        w[i].stack = stacks + stack_bytes * i;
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

typedef struct batch {
    const ray_bvh *rb;
    const ray *rays;
    bool occlusion; /* occluded[] instead of hits[] */
    ray_hit *hits;
    uint8_t *occluded;
    ray_counters *per_ray;
} batch;

static void single_rays(void *ctx, void *stack, size_t begin, size_t end, ray_counters *total) {
    const batch *b = ctx;
    for (size_t i = begin; i < end; ++i) {
        ray_counters c = {0, 0};
        ray__aux aux;
        ray__aux_plain(&b->rays[i], &aux);
        if (b->occlusion) {
            b->occluded[i] = ray__occluded_stack(b->rb, &b->rays[i], &aux, stack, &c) ? 1 : 0;
        } else {
            ray__intersect_stack(b->rb, &b->rays[i], &aux, stack, &b->hits[i], &c);
        }
        if (b->per_ray) {
            b->per_ray[i] = c;
        }
        total->node_visits += c.node_visits;
        total->tri_tests += c.tri_tests;
    }
}

static bo_status run_batch(batch *b, size_t n_rays, const ray_batch_config *cfg,
                           ray_counters *total, bo_error *err) {
    ray_batch_config def;
    if (!cfg) {
        ray_batch_config_defaults(&def);
        cfg = &def;
    }
    bo_status st = ray__batch_check(cfg, err);
    if (st != BO_OK || n_rays == 0) {
        return st;
    }
    if (!b->rays || (b->occlusion ? !b->occluded : !b->hits)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "ray batch: NULL ray or result array");
    }
    size_t need = b->rb->stack_need > 0 ? b->rb->stack_need : 1; /* >= 2 by construction */
    return ray__batch_run(n_rays, cfg, 1, need * sizeof(ray__entry), single_rays, b, total, err);
}

bo_status ray_bvh_intersect_batch(const ray_bvh *rb, const ray *rays, size_t n_rays,
                                  const ray_batch_config *cfg, ray_hit *hits, ray_counters *per_ray,
                                  ray_counters *total, bo_error *err) {
    batch b = {.rb = rb, .rays = rays, .hits = hits, .per_ray = per_ray};
    return run_batch(&b, n_rays, cfg, total, err);
}

bo_status ray_bvh_occluded_batch(const ray_bvh *rb, const ray *rays, size_t n_rays,
                                 const ray_batch_config *cfg, uint8_t *occluded,
                                 ray_counters *per_ray, ray_counters *total, bo_error *err) {
    batch b = {.rb = rb, .rays = rays, .occlusion = true, .occluded = occluded,
               .per_ray = per_ray};
    return run_batch(&b, n_rays, cfg, total, err);
}
