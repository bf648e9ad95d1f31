/* Embree 3 on the benchmark's rays: one scene of one triangle geometry, traced with
 * rtcIntersect1/rtcOccluded1 or the 8-wide packet calls, on N threads that take chunks
 * of 256 rays from an atomic counter (the scheme of ray_bvh_intersect_batch). */
#ifndef BENCH_EMBREE_H
#define BENCH_EMBREE_H

#include "core/mesh.h"
#include "core/raycast.h"

#include <stddef.h>
#include <stdint.h>

typedef struct bench_embree bench_embree;

/* Builds the scene (build quality high when `high`, else Embree's default). Returns NULL
 * and fills msg on failure. */
bench_embree *bench_embree_create(const mesh *m, int high, char *msg, size_t msg_cap);
void bench_embree_destroy(bench_embree *e);

/* width 1: rtcIntersect1; width 8: rtcIntersect8 on groups of 8 consecutive rays.
 * hits get t, u, v and prim_idx (RAY_NO_HIT for a miss). */
void bench_embree_intersect(bench_embree *e, const ray *rays, size_t n, int width,
                            uint32_t n_threads, ray_hit *hits);
/* The same for rtcOccluded1/8: occluded[i] = 1 or 0. */
void bench_embree_occluded(bench_embree *e, const ray *rays, size_t n, int width,
                           uint32_t n_threads, uint8_t *occluded);

/* Runs fn(ctx, item) for item in [0, n_items) on n_threads threads (the caller's among
 * them), items handed out through an atomic counter. */
void bench_parallel(size_t n_items, uint32_t n_threads, void (*fn)(void *, size_t), void *ctx);

#endif
