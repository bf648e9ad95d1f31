/* The packet entry points of raycast_packet.h: each ray set up exactly as the single-ray
 * query sets it up (raycast_traverse.c), then the packet kernel of the tree's width and
 * instruction set, or the single-ray queries where a packet cannot run (width 2, or no
 * memory for a deep tree's stack). */
#include "core/raycast_packet.h"

#include "raycast_packet_internal.h"

#include <math.h>
#include <stdlib.h>

/* Lane l of p for ray_bvh_intersect_query(rb, rp, q): live unless that query misses
 * before any traversal. */
static void lane_query(ray__pkt *p, uint32_t l, const ray_precise *rp, const ray_query *q) {
    ray__aux *aux = &p->aux[l];
    if (!ray__aux_precise(rp, &p->r[l], aux)) {
        return;
    }
    aux->test = q->test;
    aux->test_ctx = q->test_ctx;
    aux->keyed = q->keyed;
    aux->key_lo = q->key_lo;
    aux->key_hi = q->key_hi;
    if (q->test != NULL || q->slack > 0.0f) {
        for (int k = 0; k < 3; ++k) {
            /* Widened outwards, rounding included: org_lo up, org_hi down. */
            aux->org_lo[k] = nextafterf(aux->org_lo[k] + q->slack, INFINITY);
            aux->org_hi[k] = nextafterf(aux->org_hi[k] - q->slack, -INFINITY);
        }
    }
    if (ray__prepare(&p->r[l], &p->tmin[l], &p->tmax[l])) {
        p->live |= 1u << l;
    }
}

/* A stack for rb's packets: the local one, or NULL when a heap one was needed and
 * could not be had (*heap is what to free). */
static ray__pkt_entry *pkt_stack(const ray_bvh *rb, ray__pkt_entry *local, ray__pkt_entry **heap) {
    *heap = NULL;
    if (rb->stack_need <= RAY__STACK_LOCAL) {
        return local;
    }
    *heap = malloc(sizeof **heap * rb->stack_need);
    return *heap;
}

void ray_bvh_intersect_packet(const ray_bvh *rb, const ray_precise *rays, uint32_t n,
                              const ray_query *q, ray_hit *hits, ray_counters *cnt) {
    ray_query def;
    if (q == NULL) {
        ray_query_defaults(&def);
        q = &def;
    }
    ray__pkt_entry local[RAY__STACK_LOCAL], *heap = NULL;
    ray__pkt_entry *stack = rb->width == 2 ? NULL : pkt_stack(rb, local, &heap);
    /* The query's own checks, as ray_bvh_intersect_query makes them. */
    bool q_ok = q->slack >= 0.0f && !(q->keyed && rb->slot_key == NULL);
    for (uint32_t begin = 0; begin < n; begin += RAY__PKT) {
        uint32_t m = n - begin < RAY__PKT ? n - begin : RAY__PKT;
        if (stack == NULL) { /* width 2, or no memory: the same hits, one ray at a time */
            for (uint32_t l = 0; l < m; ++l) {
                (void)ray_bvh_intersect_query(rb, &rays[begin + l], q, &hits[begin + l], cnt);
            }
            continue;
        }
        ray__pkt p;
        p.n = m;
        p.live = 0;
        for (uint32_t l = 0; l < m && q_ok; ++l) {
            lane_query(&p, l, &rays[begin + l], q);
        }
        unsigned solo = ray__pkt_take_solo(&p);
        ray__pkt_intersect(rb, &p, stack, &hits[begin], cnt);
        for (; solo != 0; solo &= solo - 1) {
            uint32_t i = begin + (uint32_t)__builtin_ctz(solo);
            (void)ray_bvh_intersect_query(rb, &rays[i], q, &hits[i], cnt);
        }
    }
    free(heap);
}

void ray_bvh_occluded_packet(const ray_bvh *rb, const ray *rays, uint32_t n, uint8_t *occluded,
                             ray_counters *cnt) {
    ray__pkt_entry local[RAY__STACK_LOCAL], *heap = NULL;
    ray__pkt_entry *stack = rb->width == 2 ? NULL : pkt_stack(rb, local, &heap);
    for (uint32_t begin = 0; begin < n; begin += RAY__PKT) {
        uint32_t m = n - begin < RAY__PKT ? n - begin : RAY__PKT;
        if (stack == NULL) {
            for (uint32_t l = 0; l < m; ++l) {
                occluded[begin + l] = ray_bvh_occluded(rb, &rays[begin + l], cnt) ? 1 : 0;
            }
            continue;
        }
        ray__pkt p;
        p.n = m;
        p.live = 0;
        for (uint32_t l = 0; l < m; ++l) {
            ray__pkt_lane_plain(&p, l, &rays[begin + l]);
        }
        unsigned solo = ray__pkt_take_solo(&p);
        ray__pkt_occluded(rb, &p, stack, &occluded[begin], cnt);
        for (; solo != 0; solo &= solo - 1) {
            uint32_t i = begin + (uint32_t)__builtin_ctz(solo);
            occluded[i] = ray_bvh_occluded(rb, &rays[i], cnt) ? 1 : 0;
        }
    }
    free(heap);
}
