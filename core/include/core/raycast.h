/* Ray casting against triangle meshes on a compact, read-only copy of a BVH.
 *
 * ray_bvh_create flattens any valid bvh_tree (built, optimized, collapsed: leaves need
 * not hold contiguous primitive ranges) in one preorder pass into nodes that carry their
 * children's boxes (8-wide by default, 4-wide or binary; the first child right after its
 * parent) and a triangle array holding each leaf's corners in place, so that a leaf is
 * one contiguous read. The copy does not reference the tree or the mesh afterwards.
 * The 8-wide kernels run with AVX2 where the CPU has it (the box tests of all eight
 * children at once, the triangle tests four at a time in double lanes), with SSE2
 * otherwise; raycast_packet.h traces coherent rays eight at a time. Every width,
 * instruction set and packet gives the same hits, bit for bit.
 *
 * Queries, for a ray org + t * dir with t in the closed window [tmin, tmax]:
 * - ray_bvh_intersect: the closest hit (ordered traversal, nearer child first);
 * - ray_bvh_occluded: whether any hit exists (early exit), for shadow rays.
 *
 * Guarantees:
 * - Triangle test: watertight (Woop, Benthin, Wald 2013), evaluated in double precision
 *   from the float vertices, relative to the ray origin. Points on an edge or a vertex
 *   count as inside, so a ray through a shared edge or vertex of a closed mesh never
 *   slips through. Both faces are hit (nothing is culled). Triangles whose cross product
 *   is exactly zero (computed in double) are never hit.
 * - The reported t is the double-precision t rounded to float, and tmin <= t <= tmax.
 *   Hits whose t overflows float are misses.
 * - The closest hit is the one with the smallest t; on an exact tie, the lowest
 *   triangle id. So the result depends only on the ray and the mesh, never on the
 *   tree's shape or the traversal order: the sweep and the optimized tree give bit-for-bit
 *   identical hits, and so does a brute-force loop over ray_triangle_intersect.
 * - Box tests are conservative (Ize 2013: the far distance is widened by 4 gamma_3) and
 *   NaN-free by construction: 1/dir uses signed infinities and the slab bounds are
 *   folded with a max/min that ignores the NaN of 0 * inf (a ray lying in a box's face
 *   plane counts as inside). Axis-parallel rays, rays starting on a box face, and
 *   coordinates from 1e-30 to 1e30 are supported.
 * - Any depth of tree is safe: the traversal stack is sized from the tree depth at
 *   flatten time (a 256-entry stack on the C stack covers depth <= 36 at width 8, <= 85
 *   at width 4 and <= 254 at width 2; deeper trees use a heap stack, one per call for
 *   the single-ray functions, one per thread for batches; a single-ray call falls back
 *   to a loop over all triangles, with the same result, if that allocation fails).
 *
 * Rays are float: the box and triangle tests see exactly the same ray. A ray with a
 * non-finite origin or direction, a zero direction, or a NaN window never hits.
 * tmin < 0 is treated as 0.
 *
 * Thread safety: a ray_bvh is immutable after creation; any number of threads may query
 * it at once.
 *
 * For POV-Ray's rules (povray-reference.md sections 4, 5, 7): pass tmin = 1e-4
 * (MIN_ISECT_DEPTH) for camera rays; POV-Ray's open shadow window (1e-3, dist - 1e-3)
 * is [nextafterf(1e-3f, INFINITY), nextafterf(dist - 1e-3f, 0)] here. A ray lying in a
 * triangle's plane misses it (POV-Ray: |N.D| < EPS). On an exact tie POV-Ray keeps the
 * first hit its own tree finds; we keep the lowest id, which no tree can change. */
#ifndef CORE_RAYCAST_H
#define CORE_RAYCAST_H

#include "core/bvh.h"
#include "core/mesh.h"
#include "core/status.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* prim_idx of a miss. */
#define RAY_NO_HIT UINT32_MAX

typedef struct ray {
    float org[3];
    float tmin; /* hits at t < tmin are rejected */
    float dir[3];
    float tmax; /* hits at t > tmax are rejected; INFINITY for none */
} ray;

typedef struct ray_hit {
    float t;           /* INFINITY on a miss */
    float u, v;        /* barycentric weights of the 2nd and 3rd corner: the hit point is
                          (1-u-v)*v0 + u*v1 + v*v2; 0 on a miss */
    uint32_t prim_idx; /* the mesh's triangle id; RAY_NO_HIT on a miss */
} ray_hit;

/* Work counters, added to (never reset) by the calls that take them. */
typedef struct ray_counters {
    uint64_t node_visits; /* inner nodes fetched (each tests all its children's boxes) */
    uint64_t tri_tests;   /* ray/triangle tests */
} ray_counters;

typedef struct ray_bvh ray_bvh;

/* The instruction set of the 8-wide kernels. AUTO: AVX2 where the CPU has it (the
 * AVX-512 kernels measured 0.90x the AVX2 ones, bench/results/isa_compare.md), else
 * SSE2. Another value asks for that set (one the CPU lacks falls back to the next lower
 * one), for tests and benchmarks; every set gives the same hits. */
typedef enum ray_isa {
    RAY_ISA_AUTO,
    RAY_ISA_SSE2, /* the x86-64 baseline (plain C elsewhere) */
    RAY_ISA_AVX2,
    RAY_ISA_AVX512, /* F and VL */
} ray_isa;

typedef struct ray_bvh_config {
    /* Children per flattened node: 8 (AVX2 or AVX-512 box tests of eight children at
     * once, two SSE halves without them), 4 (SSE box tests of four children) or 2 (one
     * node per inner node of the tree, as it is). All give the same hits. Default 8,
     * the fastest on the benchmark scenes (bench/results/raycaster.md). */
    uint32_t width;
    ray_isa isa; /* width 8 only; default AUTO */
    /* Threads that copy the triangles' corners (large trees only; the result is the same
     * for any count). 0 or 1: the caller's alone (the default); at most 8 are used. */
    uint32_t n_threads;
} ray_bvh_config;

void ray_bvh_config_defaults(ray_bvh_config *cfg);

/* Flattens `tree`, whose primitive i is triangle i of `m`, into a new ray_bvh (*out,
 * owned by the caller, released with ray_bvh_destroy). With width 4 or 8, each flattened node
 * takes the children of a tree node and, while there is room, replaces its largest inner
 * child by that child's children (the leaves stay the tree's leaves). cfg NULL means
 * defaults. Borrows tree and m for the call only. Fails with BO_ERR_INVALID_ARG for a
 * width other than 2, 4 or 8, when the tree has no root, when its primitive count differs
 * from the mesh's triangle count, or when a triangle lies outside the box of the leaf
 * holding it (a tree built over another mesh); BO_ERR_NOMEM. */
bo_status ray_bvh_create(const bvh_tree *tree, const mesh *m, const ray_bvh_config *cfg,
                         ray_bvh **out /* out */, bo_error *err);
/* NULL-safe. */
void ray_bvh_destroy(ray_bvh *rb);

typedef struct ray_bvh_info {
    uint32_t width;   /* children per node: 2, 4 or 8 */
    ray_isa isa;      /* the kernels' instruction set (SSE2 for widths 2 and 4) */
    uint32_t n_nodes; /* flattened inner nodes (a root leaf gets one) */
    uint32_t n_leaves;
    uint32_t n_tris; /* triangles stored: the mesh's minus the degenerate ones */
    uint32_t depth;  /* edges on the longest root-to-leaf path of the flattened tree */
    size_t bytes;    /* memory held by the flattened copy */
} ray_bvh_info;

void ray_bvh_get_info(const ray_bvh *rb, ray_bvh_info *out /* out */);

/* The closest hit of r in [tmin, tmax] (see above); returns whether there is one.
 * *hit is always written. cnt may be NULL. */
bool ray_bvh_intersect(const ray_bvh *rb, const ray *r, ray_hit *hit /* out */, ray_counters *cnt);

/* Whether r has any hit in [tmin, tmax]; stops at the first one found. cnt may be NULL. */
bool ray_bvh_occluded(const ray_bvh *rb, const ray *r, ray_counters *cnt);

/* The watertight test on one triangle, with the same arithmetic as the BVH queries
 * (degenerate triangles never hit). On a hit, fills t, u, v and sets prim_idx to 0;
 * on a miss, *hit is the miss record. */
bool ray_triangle_intersect(const ray *r, const float v0[3], const float v1[3], const float v2[3],
                            ray_hit *hit /* out */);

/* A ray whose origin is known in double precision: a shadow ray from a hit point far
 * from the origin, which float would move by more than POV-Ray's tolerances. The
 * direction is float, as in `ray`. The triangle tests run from the double origin; the
 * box tests from its float rounding, with every box widened by that rounding error, so
 * no hit of the exact ray is lost. A ray whose origin is a float gives exactly the hits
 * of the plain query. */
typedef struct ray_precise {
    double org[3];
    float dir[3];
    float tmin, tmax; /* as in ray */
} ray_precise;

bool ray_bvh_intersect_precise(const ray_bvh *rb, const ray_precise *r, ray_hit *hit /* out */,
                               ray_counters *cnt);

/* Another triangle test in place of the watertight one: whether triangle prim_idx has a
 * hit at t in [tmin, tmax] (*t set then). The traversal keeps the nearest hit, the
 * lowest id on a tie, as for the built-in test; u and v of the result are 0. */
typedef bool (*ray_tri_test)(void *ctx, uint32_t prim_idx, float tmin, float tmax, float *t);

/* ray_bvh_intersect_precise with `test` for the triangles, each box widened by `slack`
 * (world units, >= 0) besides the origin's rounding: room for a test whose hits may lie
 * a little outside the corners the tree was built over. */
bool ray_bvh_intersect_with(const ray_bvh *rb, const ray_precise *r, ray_tri_test test, void *ctx,
                            float slack, ray_hit *hit /* out */, ray_counters *cnt);

/* Keys for filtered queries: triangle i of the mesh gets key prim_key[i] (any values;
 * prim_key has the mesh's triangle count). A keyed query then sees only the triangles
 * whose key is in its range and skips every subtree with no such key, so one tree
 * serves queries over any subset (an object's triangles, the shadow casters) at about
 * the cost of a tree over that subset alone when the keys of a subset lie together in
 * space. Replaces earlier keys; the only call that changes a ray_bvh, so it must not
 * run while another thread queries it. BO_ERR_NOMEM. */
bo_status ray_bvh_set_keys(ray_bvh *rb, const uint32_t *prim_key, bo_error *err);

/* The options of a general closest-hit query. */
typedef struct ray_query {
    ray_tri_test test; /* NULL: the watertight test */
    void *test_ctx;
    float slack; /* as in ray_bvh_intersect_with; the boxes are widened when test is set */
    bool keyed;  /* only triangles whose key (ray_bvh_set_keys) is in [key_lo, key_hi] */
    uint32_t key_lo, key_hi;
} ray_query;

/* test NULL, slack 0, not keyed. */
void ray_query_defaults(ray_query *q);

/* ray_bvh_intersect_precise or _with, by q (NULL: defaults); a keyed query on a ray_bvh
 * without keys hits nothing. */
bool ray_bvh_intersect_query(const ray_bvh *rb, const ray_precise *r, const ray_query *q,
                             ray_hit *hit /* out */, ray_counters *cnt);
bool ray_triangle_intersect_precise(const ray_precise *r, const float v0[3], const float v1[3],
                                    const float v2[3], ray_hit *hit /* out */);

/* Batches of rays on several threads. */
typedef struct ray_batch_config {
    uint32_t n_threads;  /* >= 1; threads are started per call (the caller's thread is
                            one of them), none when 1; default 1 */
    uint32_t chunk_rays; /* rays per work item handed out through an atomic counter;
                            >= 1; default 256 */
} ray_batch_config;

void ray_batch_config_defaults(ray_batch_config *cfg);

/* Traces rays[0..n_rays) like ray_bvh_intersect into hits[0..n_rays). cfg NULL means
 * defaults. per_ray (NULL, or n_rays entries) receives each ray's counters (overwritten);
 * total (NULL allowed) has the batch's sums added. The results do not depend on the
 * thread count or the chunk size. Fails with BO_ERR_INVALID_ARG for a bad config or
 * NULL arrays with n_rays > 0, BO_ERR_LIMIT for more than 1024 threads, BO_ERR_NOMEM.
 * If the system refuses to start a thread, the threads that did start do all the work. */
bo_status ray_bvh_intersect_batch(const ray_bvh *rb, const ray *rays, size_t n_rays,
                                  const ray_batch_config *cfg, ray_hit *hits /* out */,
                                  ray_counters *per_ray /* out */, ray_counters *total,
                                  bo_error *err);

/* Like ray_bvh_intersect_batch, for ray_bvh_occluded: occluded[i] = 1 or 0. */
bo_status ray_bvh_occluded_batch(const ray_bvh *rb, const ray *rays, size_t n_rays,
                                 const ray_batch_config *cfg, uint8_t *occluded /* out */,
                                 ray_counters *per_ray /* out */, ray_counters *total,
                                 bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
