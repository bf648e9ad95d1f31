/* Embree 3 on the benchmark's rays: one scene of one triangle geometry (build quality
 * medium or high), traced with rtcIntersect1/rtcOccluded1 or the 8-wide packet calls,
 * on N threads that take chunks of 256 rays from an atomic counter (the scheme of
 * ray_bvh_intersect_batch). */
#ifndef BENCH_EMBREE_H
#define BENCH_EMBREE_H

#include "core/mesh.h"
#include "core/raycast.h"

#include <stddef.h>
#include <stdint.h>

typedef struct bench_embree bench_embree;

/* Builds the scene (build quality high when `high`, else medium, Embree's default).
 * Returns NULL and fills msg on failure. */
bench_embree *bench_embree_create(const mesh *m, int high, char *msg, size_t msg_cap);
void bench_embree_destroy(bench_embree *e);
/* Wall seconds of rtcCommitScene (the BVH build, on Embree's own TBB threads). */
double bench_embree_build_seconds(const bench_embree *e);

/* Flags of the packet calls (width 8). */
enum {
    /* The intersect context says RTC_INTERSECT_CONTEXT_FLAG_COHERENT (else the default,
     * incoherent): Embree then traces a packet together through the tree instead of
     * ray by ray. No effect on rtcIntersect1/rtcOccluded1. */
    BENCH_EMBREE_COHERENT = 1,
    /* The 8 lanes are a 4x2 pixel block of an 8x8 tile instead of 8 consecutive rays
     * (one row of a tile): needs the tile order of bench_primary_rays and n a multiple
     * of 64. */
    BENCH_EMBREE_BLOCK4X2 = 2
};

/* width 1: rtcIntersect1; width 8: rtcIntersect8 on groups of 8 rays (flags above).
 * hits get t, u, v and prim_idx (RAY_NO_HIT for a miss). */
void bench_embree_intersect(bench_embree *e, const ray *rays, size_t n, int width, int flags,
                            uint32_t n_threads, ray_hit *hits);
/* The same for rtcOccluded1/8: occluded[i] = 1 or 0. */
void bench_embree_occluded(bench_embree *e, const ray *rays, size_t n, int width, int flags,
                           uint32_t n_threads, uint8_t *occluded);

/* Runs fn(ctx, item) for item in [0, n_items) on n_threads threads (the caller's among
 * them), items handed out through an atomic counter. */
void bench_parallel(size_t n_items, uint32_t n_threads, void (*fn)(void *, size_t), void *ctx);

#endif
