/* The prepared scene of render.h, shared by render.c (preparation) and render_trace.c
 * (tracing and shading). Private to core. */
#ifndef CORE_RENDER_INTERNAL_H
#define CORE_RENDER_INTERNAL_H

#include "core/camera.h"
#include "core/mat4.h"
#include "core/raycast.h"
#include "core/render.h"
#include "core/scene.h"
#include "raycast_internal.h"
#include "tri_povray.h"

#include <stdbool.h>
#include <stdint.h>

/* POV-Ray's triangle window, in the triangle's own (object) space: a hit counts for its
 * mesh only at DEPTH_TOLERANCE < t < MAX_DISTANCE (docs/povray-rules.md). */
#define RENDER__DEPTH_TOLERANCE 1e-6
#define RENDER__MAX_DISTANCE    1e7

/* Objects with at most this many shadow-casting triangles are tested by a loop. */
#define RENDER__OBJECT_LOOP_MAX 16u

typedef struct render__object {
    uint32_t first, count; /* range of render_scene.obj_tris, when looped */
    uint32_t key;          /* its casters' key in camera_bvh (UINT32_MAX: none cast) */
    bool looped;           /* at most RENDER__OBJECT_LOOP_MAX casters: a loop tests them */
} render__object;

struct render_scene {
    const scene *s;
    uint32_t n_tris;
    /* Per world triangle, its slot in camera_bvh->tris, which holds its corners;
     * RENDER__NO_SLOT for a degenerate one (never hit, so
     * left out of the flattened tree). One index instead of a second copy of the 9
     * corners: a first touch of a page costs 10-20 us on the shared machines. */
    uint32_t *tri_slot;
    uint32_t *inst_first;    /* n_instances + 1: each instance's first world triangle */
    mat4 *inv;               /* per instance: the inverse transform */
    bool *inv_identity;      /* per instance: no transform (a ray's object space is world) */
    /* World distances along a unit ray outside which no instance can have a hit inside
     * POV-Ray's object-space window (DEPTH_TOLERANCE, MAX_DISTANCE): every traversal
     * starts at depth_lo and ends at depth_hi; each hit is then checked exactly. */
    float depth_lo, depth_hi;
    /* RENDER_INTERSECT_POVRAY: POV-Ray's record of every triangle of every mesh
     * (pov_first[mesh] + local index), and the box slack its hits need; else NULL. */
    pov_tri *pov;
    uint32_t *pov_first;
    /* POV-Ray's box tree of every mesh (not of plain triangles), and per record the
     * tree node holding its face (POV_TREE_NONE: none). */
    pov_tree pov_tree;
    uint32_t *pov_up;
    /* POV-Ray's scene-level tree over the objects (one per instance), when it builds
     * one: each object's world box, infinite flag and node; pov_obj_up NULL: no tree. */
    pov_tree pov_scene_tree;
    pov_box *pov_obj_box;
    bool *pov_obj_infinite;
    uint32_t *pov_obj_up;
    float pov_slack;
    aabb pov_bounds; /* the world mesh's: no ray travels farther than its far corner */
    ray_bvh *camera_bvh;     /* all triangles */
    bool shadows;            /* some light casts shadows */
    /* Shadow rays: camera_bvh keyed by object (render.c, prepare_shadows). The casters
     * have keys [0, n_shadow_keys); casters_keyed: some triangle does not cast, so the
     * main shadow query is keyed by that range. */
    uint32_t n_shadow_keys;
    bool casters_keyed;
    render__object *objects; /* n_objects of the scene, when shadows */
    uint32_t *obj_tris;      /* casting world triangles of each looped object */
};

#define RENDER__NO_SLOT UINT32_MAX

/* POV-Ray's block size: renders go block by block (render_trace.c). */
#define RENDER__BLOCK 32u

/* One thread's tracing state: the scene, the resolved camera, the image and the
 * per-light cache of the last blocking object. */
typedef struct render__tracer {
    const render_scene *rs;
    scene_camera_view view;
    uint32_t w, h, blocks_x, n_blocks;
    float *rgb;       /* w x h x 3 */
    uint32_t *cache;  /* n_lights entries (at least 1) */
    bool keep_cache;  /* render_image with povray_cache_order: not emptied per block */
    render_stats st;  /* counts only */
    render_pixel_probe *probe; /* filled for the pixel `last` of render__trace_block */
} render__tracer;

/* Traces block b (block rows top to bottom, blocks left to right, pixels row by row)
 * into tr->rgb from an empty shadow cache; stops after pixel `last` (y * w + x) when it
 * is in the block, recording it into tr->probe (RENDER_NONE: the whole block, no
 * record). */
void render__trace_block(render__tracer *tr, uint32_t b, uint32_t last);

/* The triangles pixel (x, y)'s camera ray meets within 1e-5 x depth of its hit (0 when
 * it hits nothing): the camera ray alone, no shading. */
uint32_t render__camera_ties(const render__tracer *tr, uint32_t x, uint32_t y);

/* The corners of world triangle t as traced (9 floats), or NULL when it is degenerate. */
static inline const float *render__corners(const render_scene *rs, uint32_t t) {
    uint32_t slot = rs->tri_slot[t];
    return slot == RENDER__NO_SLOT ? NULL : rs->camera_bvh->tris[slot].v;
}

/* The instance holding world triangle t: the last one whose first triangle is <= t. */
static inline uint32_t render__instance_of(const render_scene *rs, uint32_t t) {
    uint32_t lo = 0, hi = rs->s->n_instances; /* the answer is in [lo, hi) */
    while (hi - lo > 1) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (rs->inst_first[mid] <= t) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

#endif
