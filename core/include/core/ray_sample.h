/* A fixed sample of the rays a render traces, and what a tree costs for them.
 *
 * The SAH prices a tree for rays from far away. A job's camera rays all start at one
 * point and its shadow rays start on surfaces, so two trees the SAH ranks one way can
 * trace the job's rays the other way round. This measures the job's own rays instead.
 *
 * ray_sample_create takes, at every stride-th pixel in x and y (the pixels stride/2,
 * stride/2 + stride, ... of each row and column), the camera ray of render.h's pinhole
 * camera (window [1e-4, inf), as a camera ray's), its nearest hit, and from that hit one
 * shadow ray to every light that casts shadows and lies on the side of the hit triangle
 * the camera ray came from (window [1e-3, dist - 1e-3], as a shadow ray's). The hits do
 * not depend on the tree (raycast.h), so one sample serves every tree over the mesh.
 * Approximations, for a cost model only: the plain nearest hit (not render.h's per-mesh
 * windows), the triangle's own side (not the interpolated normal), no shadow cache and
 * every triangle casting (no_shadow ignored).
 *
 * ray_sample_cost traces the sample through a bvh_tree (any valid tree: a collapsed one,
 * or the optimizer's) the way a render does: flattened into the renderer's own ray_bvh
 * (raycast.h: its default width, 8, and kernels; camera rays nearest child first to the
 * nearest hit, shadow rays in slot order to the first hit), and prices each ray as the
 * SAH prices work: C_T for every flattened node visited (all of its child boxes tested
 * at once) and C_I for every triangle tested. A flattened node stands for up to 7 inner
 * nodes of the binary tree, so the numbers are below the SAH's; they rank trees by the
 * work the render's traversal does on the job's rays. The counts are exact integers
 * summed per chunk of rays, so the cost does not depend on the thread count.
 *
 * Thread safety: a ray_sample is immutable after creation. */
#ifndef CORE_RAY_SAMPLE_H
#define CORE_RAY_SAMPLE_H

#include "core/bvh.h"
#include "core/cost.h"
#include "core/mesh.h"
#include "core/raycast.h"
#include "core/scene.h"
#include "core/status.h"

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ray_sample ray_sample;

typedef struct ray_sample_config {
    uint32_t width, height; /* the render's image, >= 1 each; default 320 x 240 */
    uint32_t stride;        /* every stride-th pixel in x and y, >= 1; default 8 */
    uint32_t n_threads;     /* 1..1024; default 1 */
} ray_sample_config;

void ray_sample_config_defaults(ray_sample_config *cfg);

/* Traces the sample's camera rays through `tree` (any valid tree over `world`, the mesh
 * scene_flatten made of s) for their hits and makes the shadow rays. cfg NULL means
 * defaults. Fails with BO_ERR_INVALID_ARG for a bad config, a camera that does not
 * resolve, or a tree whose primitive count differs from the mesh's triangle count;
 * BO_ERR_LIMIT for more than 1024 threads; BO_ERR_NOMEM. */
bo_status ray_sample_create(const scene *s, const mesh *world, const bvh_tree *tree,
                            const ray_sample_config *cfg, ray_sample **out /* out */,
                            bo_error *err);
/* NULL-safe. */
void ray_sample_destroy(ray_sample *rs);

uint32_t ray_sample_primary_count(const ray_sample *rs); /* camera rays */
uint32_t ray_sample_hit_count(const ray_sample *rs);     /* camera rays that hit */
uint32_t ray_sample_shadow_count(const ray_sample *rs);  /* shadow rays */

/* Where the sample's rays end: the camera rays' hits (where the shadow rays start),
 * each weighted 1 + its shadow rays, then the position of each light that casts,
 * weighted by the shadow rays that end there (lights with none are left out). xyz has
 * 3 floats a point; both arrays are borrowed for the sample's lifetime. */
void ray_sample_end_points(const ray_sample *rs, const float **xyz, const float **weight,
                           uint32_t *n);

typedef struct ray_sample_cost {
    double primary; /* per camera ray: C_T * nodes visited + C_I * triangles tested */
    double shadow;  /* per shadow ray; 0 when there are none */
    double total;   /* all of it per sampled pixel (its camera ray and shadow rays): what
                       a render's tracing time follows, the number to rank trees by */
    uint64_t primary_nodes, primary_tris; /* the counts */
    uint64_t shadow_nodes, shadow_tris;
    uint32_t n_primary, n_shadow;
} ray_sample_cost;

/* Prices `tree` for the sample (see above). tree must be a valid tree over the mesh the
 * sample was made with (`world`); its leaves may hold several triangles. cp NULL means
 * bvh_cost_params_defaults. n_threads 0 means the sample's. Fails with
 * BO_ERR_INVALID_ARG when the primitive counts differ, as ray_bvh_create, BO_ERR_NOMEM. */
bo_status ray_sample_cost_of(const ray_sample *rs, const bvh_tree *tree, const mesh *world,
                             const bvh_cost_params *cp, uint32_t n_threads,
                             ray_sample_cost *out /* out */, bo_error *err);

/* The same price on a tree already flattened (a ray_bvh over the sample's mesh, e.g. the
 * one a render_scene traces: render_scene_ray_bvh), so that pricing the tree a render
 * prepared costs no second flattening. Its width and kernels are the caller's. */
bo_status ray_sample_cost_of_flat(const ray_sample *rs, const ray_bvh *rb,
                                  const bvh_cost_params *cp, uint32_t n_threads,
                                  ray_sample_cost *out /* out */, bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
