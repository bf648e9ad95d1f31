/* Rendering a triangle scene with primary and shadow rays, the way POV-Ray 3.7 does
 * (povray-reference.md sections 3 to 7). No I/O: the image goes to a caller buffer.
 *
 * render_scene_create takes a parsed scene, the world mesh scene_flatten made of it and
 * a BVH over that mesh (built, optimized or collapsed: any valid tree), and prepares:
 * - the flattened ray_bvh of the tree, for camera and shadow rays;
 * - for shadow rays, keys on the camera tree's triangles (their object's rank; none for
 *   a no_shadow instance's), so that the casters' query skips the others;
 * - per-triangle data (instance, local triangle, object) and, per instance, the inverse
 *   transform, to shade in POV-Ray's way: the geometric normal from the object-space
 *   corners, or the barycentric interpolation of the unit vertex normals, both taken to
 *   world space as normals (n * (M^-1)^T) and normalized;
 * - for POV-Ray's per-light "last blocker" shadow cache, a way to test one top-level
 *   object alone (a query keyed by the object on the camera tree, or a loop over the
 *   triangles of an object with at most 16).
 * Nothing is built for shadows when no light casts them.
 *
 * render_image then traces one ray through each pixel centre (section 3), shades the hit
 * (section 6: ambient with ambient_light, diffuse with brilliance, phong, specular, fade,
 * shadowless lights; no clamping) and writes linear RGB floats, row 0 at the top.
 *
 * Which hits count (docs/povray-rules.md section 2): a triangle hit counts for its mesh
 * only at an object-space depth in (1e-6, 1e7) (DEPTH_TOLERANCE, MAX_DISTANCE: the world
 * depth times the length of the ray's direction in the mesh's space). POV-Ray then
 * takes each mesh's nearest such hit and applies the ray's window to it: a camera ray
 * keeps it at depth >= 1e-4; a shadow ray, at depth in (1e-3, dist - 1e-3). A mesh whose
 * nearest hit falls before the window gives the ray nothing, so its farther hits do not
 * count either (a box hovering 0.5 mm above the ground casts no shadow just beside its
 * footprint). POV-Ray's walk of its own mesh tree can push a few more hits than the
 * nearest one (from boxes entered before that hit); RENDER_INTERSECT_POVRAY replays that
 * walk for shadow rays, where a mesh's nearest hit falls before the window.
 *
 * Shadow rays (section 7) start at the hit point itself, in double, with no offset
 * (ray_precise), so the surface's own triangle is hit at depth ~0, below 1e-6. Per light,
 * a cache of the last blocking object is tried first (window [1e-4, dist)); otherwise
 * the first mesh whose nearest hit lies in the window blocks, and its object goes into
 * the cache. The triangles keep their world float corners however far from the origin.
 * POV-Ray's own float plane constants and float box tests give it shadow acne and holes
 * far away, which the watertight test does not reproduce (`bvhopt generate far`: ~500
 * differing pixels at 320x240) and RENDER_INTERSECT_POVRAY does (0-3 left, seeds 1-5).
 *
 * Pixel order and threads: the image is cut into POV-Ray's 32x32 blocks (block rows top
 * to bottom, blocks left to right, pixels row by row inside a block). Threads take whole
 * blocks from an atomic counter. The shadow cache is per thread and is emptied at the
 * start of every block, so each pixel's value depends only on its block, never on
 * which thread rendered what: the image is bit-for-bit the same for any thread count.
 * POV-Ray (one thread) keeps its cache across blocks instead, so the two can differ only
 * where the cache matters: a shadow ray whose nearest blocker lies between 1e-4 and 1e-3
 * (a smooth object's terminator), on a pixel whose block had not yet cached that object.
 *
 * The hits do not depend on the tree's shape (raycast.h), so the image is the same for
 * every valid tree over the same mesh.
 *
 * Thread safety: a render_scene is immutable after creation; render_image may run on
 * several threads at once with different outputs. */
#ifndef CORE_RENDER_H
#define CORE_RENDER_H

#include "core/bvh.h"
#include "core/mesh.h"
#include "core/raycast.h"
#include "core/scene.h"
#include "core/status.h"

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct render_scene render_scene;

/* The triangle test. WATERTIGHT (default): exact in double from the float corners, no
 * ray slips through a shared edge or vertex. POVRAY: POV-Ray 3.7's own test with its
 * stored precision (float plane normals and constants of mesh faces; the ray taken
 * into each mesh's space; each face's leaf box tested as POV-Ray's box walk does, with
 * the ray's origin in float; docs/povray-rules.md sections 3 and 3.6), so the image has
 * POV-Ray's own precision artefacts (specks far from the origin, rays lost between
 * faces). Both follow the same hit rules and give the same image for any tree and
 * thread count. */
typedef enum render_intersect {
    RENDER_INTERSECT_WATERTIGHT,
    RENDER_INTERSECT_POVRAY,
} render_intersect;

typedef struct render_config {
    uint32_t width, height; /* pixels, >= 1 each; default 320 x 240 */
    render_intersect intersect; /* default RENDER_INTERSECT_WATERTIGHT; set at
                                   render_scene_create (render_image ignores it) */
    uint32_t n_threads;     /* >= 1, at most 1024; threads are started per call (the caller
                               is one of them); default 1 */
    uint32_t bvh_width;     /* ray_bvh_config.width: 2, 4 or 8; default 8 */
    /* render_image only: one thread takes the blocks in order and keeps the shadow cache
     * from block to block, as POV-Ray's single render thread does, instead of emptying
     * it per block (n_threads is then ignored). Default false. For reproducing POV-Ray's
     * pixels where its cache decides them (the explaining verdict). */
    bool povray_cache_order;
    /* Asked by the calling thread only, after each of its blocks; true stops every
     * thread after its current block and render_image returns BO_ERR_CANCELLED (the
     * image is then partial). NULL (default) = never. */
    bool (*cancel)(void *user);
    void *cancel_user;
} render_config;

void render_config_defaults(render_config *cfg);

typedef struct render_stats {
    uint64_t primary_rays;
    uint64_t primary_hits;
    uint64_t shadow_rays;    /* full shadow tests (closest blocker search) */
    uint64_t shadow_blocked; /* lights found blocked, by either test */
    uint64_t cache_tests;    /* cached-object tests */
    uint64_t cache_hits;     /* cached-object tests that found the light blocked */
    ray_counters primary;    /* node visits and triangle tests of camera rays */
    ray_counters shadow;     /* of shadow rays, cache tests included */
    double prepare_seconds;  /* render_scene_create: flattening, shadow-ray keys */
    double trace_seconds;    /* render_image: tracing and shading, wall clock */
} render_stats;

/* Prepares `s` for rendering. `world` must be scene_flatten(s) and `tree` a valid BVH over
 * it (prim i = triangle i of world). cfg NULL means defaults (only bvh_width is used
 * here). Borrows s for the lifetime of the result (s must outlive it), tree and world for
 * the call only. stats NULL allowed (prepare_seconds is set). Fails with
 * BO_ERR_INVALID_ARG when the triangle counts of s, world and tree disagree, when an
 * instance transform cannot be inverted, or as ray_bvh_create; BO_ERR_NOMEM. */
bo_status render_scene_create(const scene *s, const mesh *world, const bvh_tree *tree,
                              const render_config *cfg, render_scene **out /* out */,
                              render_stats *stats, bo_error *err);
/* NULL-safe. */
void render_scene_destroy(render_scene *rs);

/* The flattened tree the scene's camera and shadow rays are traced through (borrowed for
 * the scene's lifetime; its keys, when it has some, affect only keyed queries). */
const ray_bvh *render_scene_ray_bvh(const render_scene *rs);

/* Renders cfg->width x cfg->height pixels into rgb (3 floats a pixel, row-major, row 0
 * at the top). cfg NULL means defaults. stats (NULL allowed) gets the ray counts and
 * trace_seconds (the counts are added; trace_seconds is set). Fails with
 * BO_ERR_INVALID_ARG for a bad config, a NULL buffer or a camera that does not resolve,
 * BO_ERR_LIMIT for more than 1024 threads or more than 2^32 pixels, BO_ERR_NOMEM. If the
 * system refuses to start a thread, the threads that did start do all the work. */
bo_status render_image(const render_scene *rs, const render_config *cfg, float *rgb /* out */,
                       render_stats *stats, bo_error *err);

/* Renders only the 32x32 blocks that hold the listed pixels (indices y * width + x,
 * each < width x height, any order, repeats allowed) into rgb, a full width x height x 3
 * image: those blocks get exactly the values render_image gives them (each block is
 * traced whole, from its own empty shadow cache), the other pixels are left as they
 * were. For re-tracing a few pixels, e.g. with another triangle test. Same failures and
 * stats as render_image (trace_seconds: these blocks only). */
bo_status render_image_pixels(const render_scene *rs, const render_config *cfg,
                              const uint32_t *pixels, uint32_t n_pixels, float *rgb /* out */,
                              render_stats *stats, bo_error *err);

#define RENDER_NONE UINT32_MAX

/* What one light did at a pixel's hit (render_inspect_pixel). */
typedef struct render_light_probe {
    double dist;             /* from the hit point to the light */
    double cos_angle;        /* shading normal . unit direction to the light */
    bool lit_side;           /* cos_angle >= 1e-10: else the light adds nothing */
    bool shadowless;         /* the light casts no shadows (its shadow ray is not traced) */
    bool blocked;            /* the shadow ray found a blocker: the light adds nothing */
    bool by_cache;           /* found by the per-light cache of the last blocker */
    /* The blocker, when blocked: its scene object and instance, the world triangle of
     * its nearest hit and that hit's depth along the shadow ray (world units). */
    uint32_t blocker_object, blocker_instance, blocker_triangle;
    double blocker_depth;
    double diffuse[3], phong[3], specular[3]; /* the terms this light added */
} render_light_probe;

/* One pixel's camera ray and everything that made its colour. */
typedef struct render_pixel_probe {
    uint32_t x, y;
    double origin[3], dir[3]; /* the camera ray, dir unit */
    bool hit;                 /* else the pixel is the background */
    uint32_t triangle;        /* the world triangle hit (scene_flatten's numbering) */
    uint32_t instance, object, mesh, mesh_triangle; /* scene indices; the mesh's own index */
    double depth;             /* world distance along dir */
    double point[3];          /* the hit point, where shadow rays start */
    double normal[3];         /* the unit shading normal, turned to face the ray */
    bool smooth;              /* interpolated vertex normals, else the face normal */
    /* Triangles of counting meshes the ray meets within 1e-5 x depth of the hit: 2 or more
     * is a tie (coplanar faces; which one POV-Ray's own tree finds first decides). */
    uint32_t n_same_depth;
    double ambient[3];        /* pigment x ambient x ambient_light */
    float rgb[3];             /* the pixel, as render_image writes it */
    uint32_t n_lights;
    render_light_probe *lights; /* n_lights entries; render_pixel_probe_release */
} render_pixel_probe;

/* Traces pixel (x, y) of a cfg->width x cfg->height render again, as render_image does
 * (the pixels of its block before it are traced first, for the shadow cache), and
 * records into *out what its ray met. Same failures as render_image, and
 * BO_ERR_INVALID_ARG for a pixel outside the image. On success release *out. */
bo_status render_inspect_pixel(const render_scene *rs, const render_config *cfg, uint32_t x,
                               uint32_t y, render_pixel_probe *out /* out */, bo_error *err);
/* *n = render_inspect_pixel's n_same_depth for pixel (x, y), from its camera ray alone
 * (no shading, no shadow rays): 0 when the ray hits nothing, 2 or more for a tie. Same
 * failures as render_inspect_pixel. */
bo_status render_pixel_ties(const render_scene *rs, const render_config *cfg, uint32_t x,
                            uint32_t y, uint32_t *n /* out */, bo_error *err);

/* Frees out->lights; NULL-safe. */
void render_pixel_probe_release(render_pixel_probe *p);

#ifdef __cplusplus
}
#endif

#endif
