/* The flattened BVH of raycast.h: node and triangle layout, per-ray setup, and the
 * traversal kernels shared by the single-ray and batch entry points. Private to core. */
#ifndef CORE_RAYCAST_INTERNAL_H
#define CORE_RAYCAST_INTERNAL_H

#include "core/raycast.h"

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* count of a child reference that is an inner node (ref is then a node index). */
#define RAY__INNER UINT32_MAX

/* Entries of the stack on the C stack; trees up to this depth need no other. */
#define RAY__STACK_LOCAL 256u

/* A binary inner node with both children's boxes, one cache line. bounds[axis] holds
 * {min of child 0, min of child 1, max of child 0, max of child 1}. A child is an inner
 * node (count == RAY__INNER, ref = node index) or a leaf (ref = first slot in tris,
 * count = number of triangles, possibly 0 when all of its triangles are degenerate). */
typedef struct ray__node {
    float bounds[3][4];
    uint32_t ref[2];
    uint32_t count[2];
} ray__node;

/* A 4-wide inner node, two cache lines: bounds[2k] holds the four children's minima on
 * axis k and bounds[2k+1] their maxima, ready for one SSE load each. Children as in
 * ray__node; an unused slot has the empty box (min +FLT_MAX, max -FLT_MAX, which no ray
 * enters) and count 0. */
typedef struct ray__node4 {
    float bounds[6][4];
    uint32_t ref[4];
    uint32_t count[4];
} ray__node4;

/* An 8-wide inner node, four cache lines, as ray__node4 with eight lanes per row: one
 * AVX load per row, or two SSE loads. */
typedef struct ray__node8 {
    float bounds[6][8];
    uint32_t ref[8];
    uint32_t count[8];
} ray__node8;

/* The instruction sets the 8-wide kernels are built for (raycast_traverse8_*.c). */
typedef enum ray__isa {
    RAY__ISA_SSE2,
    RAY__ISA_AVX2,
    RAY__ISA_AVX512,
} ray__isa;

/* A leaf slot: the triangle's corners as the mesh has them, and its id. */
typedef struct ray__tri {
    float v[9];
    uint32_t prim_idx;
} ray__tri;

struct ray_bvh {
    uint32_t width;     /* 2: nodes; 4: nodes4; 8: nodes8 */
    ray__isa isa;       /* width 8: the kernels it runs */
    ray__node *nodes;   /* nodes[0] is the root (always an inner node) */
    ray__node4 *nodes4; /* likewise */
    ray__node8 *nodes8; /* likewise */
    ray__tri *tris;
    /* ray_bvh_set_keys: each slot's key, and per node and child (node * width + c) the
     * smallest and largest key below it (lo > hi: no triangle); NULL until then. */
    uint32_t *slot_key;
    uint32_t *key_lo, *key_hi;
    uint32_t n_nodes;
    uint32_t n_leaves;
    uint32_t n_tris;
    uint32_t depth;      /* longest root-to-leaf path of the flattened tree, in edges */
    uint32_t stack_need; /* traversal stack entries any ray can need */
};

/* Per-ray constants of the watertight test (Woop, Benthin, Wald 2013), in double. */
typedef struct ray__tri_ray {
    double org[3];
    double sx, sy, sz;
    int kx, ky, kz;
} ray__tri_ray;

/* A pushed child: its reference and its entry distance. */
typedef struct ray__entry {
    uint32_t ref;
    uint32_t count;
    float tnear;
} ray__entry;

/* Fills tr for a ray with a non-zero finite direction. */
void ray__tri_setup(const float org[3], const float dir[3], ray__tri_ray *tr);

/* What a kernel needs of a ray besides the float ray itself: the triangle tests' origin,
 * and the box tests' origins. A box [min, max] widened by slack on every side is tested
 * with (min - org_lo) and (max - org_hi), org_lo = org + slack, org_hi = org - slack, on
 * whichever side is near. slack is 0 (org_lo = org_hi = org) for a plain float ray. */
typedef struct ray__aux {
    ray__tri_ray tr;
    float org_lo[3], org_hi[3];
    ray_tri_test test; /* NULL: the watertight test on the leaf's corners */
    void *test_ctx;
    bool keyed; /* only triangles whose key is in [key_lo, key_hi] (ray_query) */
    uint32_t key_lo, key_hi;
} ray__aux;

/* Closest-hit update over a leaf, by aux->test when set, else ray__tri_closest; with
 * keys (the leaf's slot keys, NULL when the query is not keyed) only the triangles whose
 * key is in aux's range. */
bool ray__leaf_closest(const ray__aux *aux, const ray__tri *tris, const uint32_t *keys,
                       uint32_t n, float tmin, ray_hit *best);

/* For a keyed query: bit c set when child c of node has a key in aux's range. */
static inline unsigned ray__key_mask(const ray_bvh *rb, uint32_t node, const ray__aux *aux) {
    const uint32_t *lo = rb->key_lo + (size_t)node * rb->width;
    const uint32_t *hi = rb->key_hi + (size_t)node * rb->width;
    unsigned mask = 0;
    for (uint32_t c = 0; c < rb->width; ++c) {
        mask |= (unsigned)(lo[c] <= aux->key_hi && hi[c] >= aux->key_lo) << c;
    }
    return mask;
}

/* aux for the float ray r (its own origin, no slack). */
void ray__aux_plain(const ray *r, ray__aux *aux);

/* The float ray of a precise one (origin rounded to nearest) and its aux: triangle tests
 * from the double origin, boxes widened by 2 ulp of the rounded origin where it is not
 * exact. Returns false when the origin is not finite or does not fit a float. */
bool ray__aux_precise(const ray_precise *rp, ray *r, ray__aux *aux);

/* Closest-hit update over tris[0..n): a triangle replaces *best when its t (float) is in
 * [tmin, best->t] and it is nearer, or equally near with a lower id. best->t starts at
 * the ray's tmax (finite). Returns whether *best changed. */
bool ray__tri_closest(const ray__tri_ray *tr, const ray__tri *tris, uint32_t n, float tmin,
                      ray_hit *best);

/* A closest-hit update over a run of triangles: ray__tri_closest, or the four-lane
 * ray__tri_closest4 (tri_watertight4.h) of the kernels built for AVX2. */
typedef bool (*ray__tri_closest_fn)(const ray__tri_ray *tr, const ray__tri *tris, uint32_t n,
                                    float tmin, ray_hit *best);

/* The leaf call of a closest-hit kernel for the leaf at slot ref; `closest` (a constant
 * at every call, so it inlines) is the watertight test the kernel uses. */
static inline void ray__leaf_closest_at(const ray_bvh *rb, const ray__aux *aux, uint32_t ref,
                                        uint32_t n, float tmin, ray_hit *best,
                                        ray__tri_closest_fn closest) {
    if (!aux->keyed && aux->test == NULL) { /* the common case: straight to the test */
        (void)closest(&aux->tr, rb->tris + ref, n, tmin, best);
        return;
    }
    (void)ray__leaf_closest(aux, rb->tris + ref, aux->keyed ? rb->slot_key + ref : NULL, n,
                            tmin, best);
}

/* Whether some triangle of tris[0..n) has a hit with t in [tmin, tmax]. */
bool ray__tri_any(const ray__tri_ray *tr, const ray__tri *tris, uint32_t n, float tmin, float tmax);

/* The single-triangle test on raw corners (no degenerate check). */
bool ray__tri_one(const ray__tri_ray *tr, const float *v, float tmin, float tmax, double *t,
                  double *u, double *v_out);

/* True when the cross product of the corners is exactly zero (in double). */
bool ray__tri_degenerate(const float *v);

/* Normalizes a ray's window and checks its numbers. Returns false when the ray can
 * never hit (non-finite origin or direction, zero direction, NaN or empty window). */
bool ray__prepare(const ray *r, float *tmin, float *tmax);

/* The traversal kernels, for rb->width 2 and 4, and the dispatch between them. stack
 * has rb->stack_need entries at least. */
bool ray__intersect2(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray__entry *stack,
                     ray_hit *hit, ray_counters *cnt);
bool ray__occluded2(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray__entry *stack,
                    ray_counters *cnt);
bool ray__intersect4(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray__entry *stack,
                     ray_hit *hit, ray_counters *cnt);
bool ray__occluded4(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray__entry *stack,
                    ray_counters *cnt);

#define RAY__DECLARE_KERNELS8(isa)                                                             \
    bool ray__intersect8_##isa(const ray_bvh *rb, const ray *r, const ray__aux *aux,          \
                               ray__entry *stack, ray_hit *hit, ray_counters *cnt);            \
    bool ray__occluded8_##isa(const ray_bvh *rb, const ray *r, const ray__aux *aux,           \
                              ray__entry *stack, ray_counters *cnt);
RAY__DECLARE_KERNELS8(sse2)
RAY__DECLARE_KERNELS8(avx2)
RAY__DECLARE_KERNELS8(avx512)

/* The best instruction set of this CPU that the build has kernels for. */
ray__isa ray__isa_best(void);

static inline bool ray__intersect_stack(const ray_bvh *rb, const ray *r, const ray__aux *aux,
                                        ray__entry *stack, ray_hit *hit, ray_counters *cnt) {
    if (rb->width == 8) {
        return rb->isa == RAY__ISA_AVX512 ? ray__intersect8_avx512(rb, r, aux, stack, hit, cnt)
               : rb->isa == RAY__ISA_AVX2 ? ray__intersect8_avx2(rb, r, aux, stack, hit, cnt)
                                          : ray__intersect8_sse2(rb, r, aux, stack, hit, cnt);
    }
    return rb->width == 4 ? ray__intersect4(rb, r, aux, stack, hit, cnt)
                          : ray__intersect2(rb, r, aux, stack, hit, cnt);
}

static inline bool ray__occluded_stack(const ray_bvh *rb, const ray *r, const ray__aux *aux,
                                       ray__entry *stack, ray_counters *cnt) {
    if (rb->width == 8) {
        return rb->isa == RAY__ISA_AVX512 ? ray__occluded8_avx512(rb, r, aux, stack, cnt)
               : rb->isa == RAY__ISA_AVX2 ? ray__occluded8_avx2(rb, r, aux, stack, cnt)
                                          : ray__occluded8_sse2(rb, r, aux, stack, cnt);
    }
    return rb->width == 4 ? ray__occluded4(rb, r, aux, stack, cnt)
                          : ray__occluded2(rb, r, aux, stack, cnt);
}

/* The box tests' direction scale s, a power of two: 1 for every direction whose nonzero
 * components' reciprocals are finite floats; for one with a component below 2^-126
 * (1/d would overflow to infinity and the slab test would cull boxes the ray enters,
 * found with directions of 1e-30 coordinates), the one that takes the largest component
 * into [1, 2). The box tests then use dir * s, and measure distances in t * t_scale,
 * t_scale = 1 / s (exact: powers of two). A component more than 2^127 below the largest
 * still counts as zero. */
static inline float ray__box_dir_scale(const float dir[3], float *t_scale) {
    float lo = INFINITY, hi = 0.0f;
    for (int k = 0; k < 3; ++k) {
        float a = fabsf(dir[k]);
        if (a > 0.0f) {
            lo = a < lo ? a : lo;
            hi = a > hi ? a : hi;
        }
    }
    *t_scale = 1.0f;
    if (!(lo < 0x1p-126f)) {
        return 1.0f;
    }
    int e;
    (void)frexpf(hi, &e); /* hi = m 2^e, m in [0.5, 1) */
    int k = 1 - e < 127 ? 1 - e : 127;
    *t_scale = ldexpf(1.0f, -k);
    return ldexpf(1.0f, k);
}

/* 1 + 4 gamma_3 (Ize 2013): the widening of a box's far distance that makes the float
 * slab test conservative. */
#define RAY__GAMMA3 (3.0f * 0x1p-24f / (1.0f - 3.0f * 0x1p-24f))
#define RAY__PAD    (1.0f + 4.0f * RAY__GAMMA3)

/* One ray's constants for the slab tests of the 4- and 8-wide nodes (raycast_box.h):
 * for a positive direction component (sign bit of inv = 1/dir clear) the near plane is
 * the min row 2k of a node's bounds, else the max row 2k+1; the min row is tested from
 * org_lo, the max row from org_hi (ray__aux). Distances are in t * t_scale. */
typedef struct ray__box_ray {
    float org_near[3], org_far[3], inv[3];
    int near_row[3], far_row[3];
    float t_scale;
} ray__box_ray;

static inline void ray__box_setup(const ray *r, const ray__aux *aux, ray__box_ray *br) {
    float s = ray__box_dir_scale(r->dir, &br->t_scale);
    for (int k = 0; k < 3; ++k) {
        float inv = 1.0f / (r->dir[k] * s); /* +-inf for +-0 */
        bool neg = signbit(inv);
        br->org_near[k] = neg ? aux->org_hi[k] : aux->org_lo[k];
        br->org_far[k] = neg ? aux->org_lo[k] : aux->org_hi[k];
        br->inv[k] = inv;
        br->near_row[k] = 2 * k + (neg ? 1 : 0);
        br->far_row[k] = 2 * k + (neg ? 0 : 1);
    }
}

/* The thread runner of the batches (raycast_batch.c): work items of cfg->chunk_rays rays
 * rounded up to a multiple of chunk_align, handed out through one atomic counter to
 * cfg->n_threads threads (the caller's among them; the ones that do not start leave
 * their share to the others), each with a stack of stack_bytes; item(ctx, stack, begin,
 * end, total) traces rays [begin, end) and adds to the thread's total, summed into
 * *total (NULL allowed). cfg must have passed ray__batch_check and n_rays be > 0.
 * BO_ERR_NOMEM. */
typedef void (*ray__batch_item)(void *ctx, void *stack, size_t begin, size_t end,
                                ray_counters *total);
bo_status ray__batch_run(size_t n_rays, const ray_batch_config *cfg, size_t chunk_align,
                         size_t stack_bytes, ray__batch_item item, void *ctx,
                         ray_counters *total, bo_error *err);

/* BO_ERR_INVALID_ARG for no threads or empty chunks, BO_ERR_LIMIT for more than 1024
 * threads. */
bo_status ray__batch_check(const ray_batch_config *cfg, bo_error *err);

/* The same queries as a loop over every stored triangle (the fallback when no stack
 * can be had, and a reference for tests). */
bool ray__intersect_all(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray_hit *hit,
                        ray_counters *cnt);
bool ray__occluded_all(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray_counters *cnt);

static inline void ray__hit_miss(ray_hit *hit) {
    hit->t = (float)INFINITY;
    hit->u = 0.0f;
    hit->v = 0.0f;
    hit->prim_idx = RAY_NO_HIT;
}

#endif
