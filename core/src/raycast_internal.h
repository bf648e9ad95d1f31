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
#define RAY__STACK_LOCAL 128u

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

/* A leaf slot: the triangle's corners as the mesh has them, and its id. */
typedef struct ray__tri {
    float v[9];
    uint32_t prim_idx;
} ray__tri;

struct ray_bvh {
    uint32_t width;     /* 2: nodes; 4: nodes4 */
    ray__node *nodes;   /* nodes[0] is the root (always an inner node) */
    ray__node4 *nodes4; /* likewise */
    ray__tri *tris;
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
} ray__aux;

/* Closest-hit update over a leaf, by aux->test when set, else ray__tri_closest. */
bool ray__leaf_closest(const ray__aux *aux, const ray__tri *tris, uint32_t n, float tmin,
                       ray_hit *best);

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

static inline bool ray__intersect_stack(const ray_bvh *rb, const ray *r, const ray__aux *aux,
                                        ray__entry *stack, ray_hit *hit, ray_counters *cnt) {
    return rb->width == 4 ? ray__intersect4(rb, r, aux, stack, hit, cnt)
                          : ray__intersect2(rb, r, aux, stack, hit, cnt);
}

static inline bool ray__occluded_stack(const ray_bvh *rb, const ray *r, const ray__aux *aux,
                                       ray__entry *stack, ray_counters *cnt) {
    return rb->width == 4 ? ray__occluded4(rb, r, aux, stack, cnt)
                          : ray__occluded2(rb, r, aux, stack, cnt);
}

/* 1 + 4 gamma_3 (Ize 2013): the widening of a box's far distance that makes the float
 * slab test conservative. */
#define RAY__GAMMA3 (3.0f * 0x1p-24f / (1.0f - 3.0f * 0x1p-24f))
#define RAY__PAD    (1.0f + 4.0f * RAY__GAMMA3)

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
