/* Ray batches traced in packets on several threads: the runner of raycast_batch.c with
 * work items of whole packets, so that packet k is always rays[8k .. 8k+8) and the
 * output does not depend on the thread count or chunk size. A width-2 tree has no packet
 * kernel: its batches are ray_bvh_*_batch. */
#include "core/raycast_packet.h"

#include "raycast_packet_internal.h"

typedef struct pbatch {
    const ray_bvh *rb;
    const ray *rays;
    bool occlusion; /* occluded[] instead of hits[] */
    ray_hit *hits;
    uint8_t *occluded;
} pbatch;

static void packets(void *ctx, void *stack_mem, size_t begin0, size_t end, ray_counters *total) {
    const pbatch *b = ctx;
    ray__pkt_entry *stack = stack_mem;
    for (size_t begin = begin0; begin < end; begin += RAY__PKT) {
        ray__pkt p;
        p.n = end - begin < RAY__PKT ? (uint32_t)(end - begin) : RAY__PKT;
        p.live = 0;
        for (uint32_t l = 0; l < p.n; ++l) {
            ray__pkt_lane_plain(&p, l, &b->rays[begin + l]);
        }
        unsigned solo = ray__pkt_take_solo(&p);
        if (b->occlusion) {
            ray__pkt_occluded(b->rb, &p, stack, &b->occluded[begin], total);
            for (; solo != 0; solo &= solo - 1) {
                size_t i = begin + (size_t)__builtin_ctz(solo);
                b->occluded[i] = ray_bvh_occluded(b->rb, &b->rays[i], total) ? 1 : 0;
            }
            continue;
        }
        ray__pkt_intersect(b->rb, &p, stack, &b->hits[begin], total);
        for (; solo != 0; solo &= solo - 1) {
            size_t i = begin + (size_t)__builtin_ctz(solo);
            (void)ray_bvh_intersect(b->rb, &b->rays[i], &b->hits[i], total);
        }
    }
}

static bo_status run_batch(const pbatch *b, size_t n_rays, const ray_batch_config *cfg,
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
        return bo_error_set(err, BO_ERR_INVALID_ARG, "ray packet batch: NULL ray or result array");
    }
    if (b->rb->width == 2) {
        return b->occlusion ? ray_bvh_occluded_batch(b->rb, b->rays, n_rays, cfg, b->occluded,
                                                     NULL, total, err)
                            : ray_bvh_intersect_batch(b->rb, b->rays, n_rays, cfg, b->hits,
                                                      NULL, total, err);
    }
    size_t need = b->rb->stack_need > 0 ? b->rb->stack_need : 1;
    return ray__batch_run(n_rays, cfg, RAY__PKT, need * sizeof(ray__pkt_entry), packets,
                          (void *)b, total, err);
}

bo_status ray_bvh_intersect_batch_packets(const ray_bvh *rb, const ray *rays, size_t n_rays,
                                          const ray_batch_config *cfg, ray_hit *hits,
                                          ray_counters *total, bo_error *err) {
    pbatch b = {.rb = rb, .rays = rays, .hits = hits};
    return run_batch(&b, n_rays, cfg, total, err);
}

bo_status ray_bvh_occluded_batch_packets(const ray_bvh *rb, const ray *rays, size_t n_rays,
                                         const ray_batch_config *cfg, uint8_t *occluded,
                                         ray_counters *total, bo_error *err) {
    pbatch b = {.rb = rb, .rays = rays, .occlusion = true, .occluded = occluded};
    return run_batch(&b, n_rays, cfg, total, err);
}
