/* The prepared scene of render.h, shared by render.c (preparation) and render_trace.c
 * (tracing and shading). Private to core. */
#ifndef CORE_RENDER_INTERNAL_H
#define CORE_RENDER_INTERNAL_H

#include "core/mat4.h"
#include "core/raycast.h"
#include "core/render.h"
#include "core/scene.h"

#include <stdbool.h>
#include <stdint.h>

/* Objects with at most this many shadow-casting triangles are tested by a loop. */
#define RENDER__OBJECT_LOOP_MAX 16u

typedef struct render__object {
    uint32_t first, count; /* range of render_scene.obj_tris */
    ray_bvh *bvh;          /* over those triangles when count > RENDER__OBJECT_LOOP_MAX */
    bool all_casters;      /* the only casting object: shadow_bvh serves, bvh stays NULL */
} render__object;

struct render_scene {
    const scene *s;
    double base[3]; /* every coordinate below is world minus base (render_rebase.c) */
    uint32_t n_tris;
    float *corners;          /* 9 floats per world triangle */
    uint32_t *tri_inst;      /* instance of each world triangle */
    uint32_t *tri_local;     /* its index in the instance's mesh */
    mat4 *inv;               /* per instance: the inverse transform */
    ray_bvh *camera_bvh;     /* all triangles */
    bool shadows;            /* some light casts shadows */
    ray_bvh *shadow_bvh;     /* casters only; == camera_bvh when every object casts */
    uint32_t *shadow_map;    /* shadow_bvh prim -> world triangle; NULL when identity */
    render__object *objects; /* n_objects of the scene, when shadows */
    uint32_t *obj_tris;      /* world triangles of each object, casters only */
};

/* The base point for a world mesh far from the origin (on each axis, the median vertex
 * coordinate rounded to an integer when it is farther than 1024 from 0, else 0); false
 * when it is the origin. */
bool render__rebase_point(const mesh *world, double base[3]);

/* Moves a triangle's 9 corner coordinates by -base, rounded to float as
 * ray__bvh_create_moved moves the flattened tree's (so corners and tree agree). */
void render__rebase_corners(float v[9], const double base[3]);

#endif
