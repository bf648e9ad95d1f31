/* The scene model: what a POV-Ray 3.7 triangle scene describes, as plain data.
 *
 * A scene owns every array it points to; scene_destroy frees them all. Fields are public
 * so that readers (renderers, exporters, tests) use them directly; writers go through the
 * scene_add_* functions, which keep the counts and capacities consistent.
 *
 * Geometry comes in meshes, placed by instances:
 * - `mesh` and `mesh2` objects give one scene_mesh each (float32 data, as POV-Ray stores
 *   it) and one instance per placement (`object { Name ... }` shares the mesh), with the
 *   object's transform kept in the instance (POV-Ray traces meshes in object space).
 * - A plain `triangle` or `smooth_triangle` gives a one-triangle mesh whose corners and
 *   normals are already in world space, in double precision (positions_f64, normals_f64)
 *   as POV-Ray keeps them; its instance transform is the identity. The float positions
 *   are the same corners rounded to float, for BVH building.
 * Each triangle's POV-Ray shading rule is resolved at parse time into tri_flags, so that
 * consumers need not know which statement it came from.
 *
 * Materials are POV-Ray textures reduced to what triangle scenes use: an rgb pigment and
 * the finish terms of povray-reference.md section 6. */
#ifndef CORE_SCENE_H
#define CORE_SCENE_H

#include <stdbool.h>
#include <stdint.h>

#include "core/camera.h"
#include "core/mat4.h"
#include "core/mesh.h"
#include "core/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A texture. Defaults (scene_material_defaults) are POV-Ray's: pigment black, ambient
 * 0.1 (a colour), diffuse 0.6, brilliance 1, phong 0, phong_size 40, specular 0,
 * roughness 0.05 stored as its inverse (20). */
typedef struct scene_material {
    double pigment[3];
    double ambient[3];
    double diffuse;
    double brilliance;
    double phong;
    double phong_size;
    double specular;
    /* 1/roughness, the exponent of the specular highlight, as POV-Ray stores it
     * (`roughness 0` stores 0 here, with a parser warning, as POV-Ray does). */
    double roughness_inv;
} scene_material;

/* Per-triangle flags: POV-Ray's rules, resolved. */
enum {
    /* Shade with the geometric normal: always for `triangle` and for mesh/mesh2 faces
     * without normals; for mesh/mesh2 faces whose three unit normals are equal (squared
     * differences <= 1e-10). Never set for a standalone `smooth_triangle`. */
    SCENE_TRI_FLAT = 1u << 0,
    /* Kept but never hit: a mesh2 face whose cross product is exactly zero, and a plain
     * triangle or smooth_triangle that only its transform made degenerate. (The parser
     * drops plain triangles degenerate as written, as POV-Ray does, and mesh{} drops
     * degenerate triangles.) */
    SCENE_TRI_DEGENERATE = 1u << 1,
};

typedef enum scene_mesh_kind {
    SCENE_MESH_MESH2,          /* mesh2 { ... } */
    SCENE_MESH_MESH,           /* mesh { triangle / smooth_triangle ... } */
    SCENE_MESH_TRIANGLE,       /* a plain triangle, world space, double precision */
    SCENE_MESH_SMOOTH_TRIANGLE /* a plain smooth_triangle, world space, double precision */
} scene_mesh_kind;

/* scene_mesh.materials entry meaning "the instance's material". */
#define SCENE_MATERIAL_INHERIT UINT32_MAX

typedef struct scene_mesh {
    scene_mesh_kind kind;
    uint32_t n_vertices;
    uint32_t n_triangles;
    uint32_t n_normals;
    float *positions;          /* 3 * n_vertices */
    uint32_t *indices;         /* 3 * n_triangles, each < n_vertices */
    float *normals;            /* 3 * n_normals, unit length (a plain smooth_triangle's:
                                  finite, not zero, see normals_f64); NULL when
                                  n_normals == 0 */
    uint32_t *normal_indices;  /* 3 * n_triangles, each < n_normals; NULL when no normals */
    uint32_t *materials;       /* n_triangles: scene material index or SCENE_MATERIAL_INHERIT;
                                  NULL when no triangle has its own texture */
    uint8_t *tri_flags;        /* n_triangles: SCENE_TRI_* */
    double *positions_f64;     /* plain triangles only: 9 doubles (world space), else NULL */
    double *normals_f64;       /* plain smooth_triangle only: 9 doubles, else NULL; unit
                                  unless a rotate or matrix changed their length, which
                                  POV-Ray keeps (povray-rules.md rule 3.2.6) */
} scene_mesh;

typedef struct scene_instance {
    uint32_t mesh_idx;
    uint32_t material_idx; /* the object's texture; the default material when it has none */
    /* The top-level statement (mesh, mesh2, union, object or plain triangle) this
     * instance came from: POV-Ray's unit for the shadow cache. */
    uint32_t object_idx;
    bool no_shadow;
    mat4 transform; /* object to world, p' = p*M; identity for plain triangles */
} scene_instance;

typedef struct scene_light {
    double position[3];
    double colour[3];     /* a light written without a colour is black */
    double fade_distance; /* 0 = not given */
    double fade_power;    /* 0 = not given (no fading) */
    bool shadowless;
} scene_light;

typedef struct scene {
    scene_camera camera; /* POV-Ray's default camera when the scene has none */
    bool has_camera;

    double background[3];
    bool has_background; /* without one the background is transparent black */
    double ambient_light[3]; /* global_settings ambient_light, default <1,1,1> */
    double assumed_gamma;    /* 0 when not given */
    bool has_assumed_gamma;
    double version;          /* #version, 0 when not given */
    bool has_version;

    scene_light *lights;
    uint32_t n_lights, cap_lights;
    scene_material *materials;
    uint32_t n_materials, cap_materials;
    scene_mesh *meshes;
    uint32_t n_meshes, cap_meshes;
    scene_instance *instances;
    uint32_t n_instances, cap_instances;
    uint32_t n_objects; /* top-level objects; instance.object_idx < n_objects */

    /* Private to scene.c: hash of materials for scene_add_material. */
    uint32_t *material_hash;
    uint32_t material_hash_cap;
} scene;

void scene_material_defaults(scene_material *m);

/* An empty scene: default camera, black background (not set), ambient_light <1,1,1>. */
bo_status scene_create(scene **out /* out */, bo_error *err);
/* NULL-safe. */
void scene_destroy(scene *s);

/* Appends a copy of *l. */
bo_status scene_add_light(scene *s, const scene_light *l, bo_error *err);
/* Returns the index of a material equal (bitwise) to *m, appending it when there is none,
 * so a texture used by many objects or triangles is stored once. */
bo_status scene_add_material(scene *s, const scene_material *m, uint32_t *idx /* out */,
                             bo_error *err);
/* Takes ownership of the arrays in *m (also on failure, when they are freed) and zeroes
 * *m. The mesh is not validated here; scene_check does that. */
bo_status scene_add_mesh(scene *s, scene_mesh *m, uint32_t *idx /* out */, bo_error *err);
bo_status scene_add_instance(scene *s, const scene_instance *inst, bo_error *err);

/* Frees the arrays of one mesh (not the struct). NULL-safe. */
void scene_mesh_free(scene_mesh *m);

/* Checks every invariant stated above: indices in range, flags known, finite values,
 * unit normals (to 1e-6; a plain triangle's finite and not zero), plain-triangle meshes with one triangle and f64 data, instance
 * references valid, invertible transforms. BO_ERR_INVALID_ARG naming the first problem. */
bo_status scene_check(const scene *s, bo_error *err);

/* Total number of triangles over all instances (degenerate ones included). */
uint64_t scene_count_triangles(const scene *s);

/* One world-space mesh with every triangle of every instance, in instance order, then
 * triangle order, so a BVH can be built over the whole scene. Vertices are transformed
 * in double and rounded to float; plain triangles use their exact f64 corners.
 * Degenerate (never hit) triangles are included. tri_instance, when not NULL, receives
 * scene_count_triangles(s) entries: the instance each triangle came from.
 * Fails with BO_ERR_LIMIT past 2^32-1 vertices or triangles, BO_ERR_INVALID_ARG when a
 * transformed vertex is not finite, BO_ERR_NOMEM. */
bo_status scene_flatten(const scene *s, mesh **out /* out */, uint32_t *tri_instance /* out */,
                        bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
