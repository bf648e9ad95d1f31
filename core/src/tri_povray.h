/* POV-Ray 3.7's own triangle numerics (docs/povray-rules.md sections 3 and 5): the
 * per-triangle record POV-Ray keeps, its set-up for each scene_mesh kind, the
 * ray/triangle test, the ray taken into a mesh's object space, and the smooth-normal
 * interpolation. Private to core; the base of `--intersect povray`.
 *
 * The point is bit-for-bit agreement with POV-Ray, so every expression keeps POV-Ray's
 * operand order and precision (float where POV-Ray stores float), and tri_povray.c is
 * compiled without FMA contraction. Meshes are traced in object space: depths returned
 * here for mesh triangles are object-space distances; the world depth is t / len, with
 * len from core__pov_ray_to_object (rule 2.1.3). */
#ifndef CORE_TRI_POVRAY_H
#define CORE_TRI_POVRAY_H

#include "core/mat4.h"
#include "core/scene.h"
#include "core/status.h"

#include <stdbool.h>
#include <stdint.h>

/* POV-Ray's constants (rules section 1). */
#define POV_TRI_EPSILON         1e-10 /* parallel test, smooth-normal u test, hash merge */
#define POV_TRI_BOUND_HUGE      2e10  /* the box test's unbounded interval */
#define POV_TRI_DEPTH_TOLERANCE 1e-6  /* smallest triangle t */
#define POV_TRI_MAX_DISTANCE    1e7   /* largest triangle t */

/* Dominant_Axis and vAxis values. */
enum { POV_TRI_X = 0, POV_TRI_Y = 1, POV_TRI_Z = 2 };

/* pov_tri.precision: which member of the union holds the triangle. */
enum {
    POV_TRI_F32 = 0, /* mesh and mesh2 faces: MESH_TRIANGLE, float data */
    POV_TRI_F64 = 1  /* plain triangle and smooth_triangle: double data */
};

/* pov_tri.flags */
enum {
    /* DEGENERATE_FLAG of a plain triangle: never intersected. Mesh faces never carry it:
     * POV-Ray leaves a zero-area face with a zero normal, which the parallel test
     * rejects. */
    POV_TRI_DEGENERATE = 1u << 0,
};

/* What POV-Ray stores for one triangle, in POV-Ray's types. n is the unit plane normal
 * and d the plane constant (n.P + d = 0 on the plane); p holds the corners P1, P2, P3 in
 * POV-Ray's order after its P1/P2 swap, and perp is the smooth-normal helper vector
 * (zero for a plain flat triangle and for a zero-area face). */
typedef struct pov_tri_f32 {
    float n[3];
    float d;
    float p[3][3];
    float perp[3];
} pov_tri_f32;

typedef struct pov_tri_f64 {
    double n[3];
    double d;
    double p[3][3];
    double perp[3];
} pov_tri_f64;

typedef struct pov_tri {
    union {
        pov_tri_f32 f32; /* precision == POV_TRI_F32 */
        pov_tri_f64 f64; /* precision == POV_TRI_F64 */
    };
    uint8_t precision; /* POV_TRI_F32 / POV_TRI_F64 */
    uint8_t axis;      /* Dominant_Axis: the projection of the edge tests */
    uint8_t v_axis;    /* vAxis of the smooth-normal interpolation */
    uint8_t flags;     /* POV_TRI_* */
    /* The scene corner (0..2 of the scene triangle) that is P1, P2 and P3: {0,1,2}, or
     * {1,0,2} after the swap. Vertex normals are taken in this order. */
    uint8_t corner[3];
} pov_tri;

/* Fills out[0 .. m->n_triangles-1], one record per scene triangle, with the rules of
 * the mesh's kind (rules 3.2.1-3.2.5, 5.2, 5.4):
 * - mesh2: cross product (P3-P1)x(P2-P1) on the float vertices, face normals unmerged;
 * - mesh: the same formulas, with POV-Ray's merging of vertices and of normals (equal
 *   within 1e-10 in float, same hash bucket) replayed in parse order. POV-Ray sets a
 *   mesh{} triangle up from the double corners it parsed; the scene keeps only their
 *   floats, so this sets up from those (see tri_povray.c);
 * - triangle / smooth_triangle: (P1-P2)x(P3-P2) in double on positions_f64; zero area,
 *   SCENE_TRI_DEGENERATE or, for smooth_triangle, vertex normals not strictly on one
 *   side of the plane give POV_TRI_DEGENERATE.
 * The mesh is borrowed for the call. Fails with BO_ERR_NOMEM (mesh{} needs scratch
 * memory for its hash tables) or BO_ERR_LIMIT past 2^32-1 hash entries; out is then
 * unspecified. */
bo_status core__pov_tri_setup_mesh(const scene_mesh *m, pov_tri *out /* out */, bo_error *err);

/* POV-Ray's intersect_mesh_triangle / Triangle::Intersect for the ray org + t*dir (dir
 * need not be unit length; POV-Ray's is): the parallel test |n.dir| < 1e-10, then
 * t = -(d + n.org) / n.dir and the window 1e-6 <= t <= 1e7, then the three edge tests in
 * the projection that drops `axis`, where a point on an edge counts as inside (so a ray
 * through a shared edge or vertex hits every triangle that has it). Returns true and
 * sets *depth on a hit; *depth is left alone on a miss. */
bool core__pov_tri_intersect(const pov_tri *t, const double org[3], const double dir[3],
                             double *depth /* out */);

/* The box-test view of a ray (Rayinfo, backend/bounding/bbox.h, in the POV-Ray 3.7.0.x
 * that Debian ships): the origin and 1/direction of each axis rounded to float, so
 * boxes are tested against a ray moved by up to half a float ulp of its origin (rule
 * 3.6.2). */
typedef struct pov_rayinfo {
    float num[3], den[3];
    bool nonzero[3], positive[3];
} pov_rayinfo;

void core__pov_rayinfo(const double org[3], const double dir[3], pov_rayinfo *out /* out */);

/* Check_And_Enqueue's slab test (rule 3.6.2) of the box ll + [0, len] (floats): whether
 * the mesh's box walk enters it. Products in float, sums of the entry and the size term
 * in double, as POV-Ray's. */
bool core__pov_box_entered(const pov_rayinfo *ri, const float ll[3], const float len[3]);
/* The same, and *entry = the walk's key for the box: the entry distance along the ray
 * (negative when the origin is inside). */
bool core__pov_box_entry(const pov_rayinfo *ri, const float ll[3], const float len[3],
                         double *entry /* out */);

/* A mesh face's leaf box (rule 3.6.1): the float minimum of its corners, and the size
 * max - min taken in double and rounded to float. Only for POV_TRI_F32 records. */
void core__pov_tri_leaf_box(const pov_tri *t, float ll[3] /* out */, float len[3] /* out */);

/* POV-Ray's own box tree over a mesh's faces (rule 3.6.3): its inner nodes, each with
 * its float box and its parent. The faces' leaf boxes are not stored (their records
 * give them). */
typedef struct pov_box {
    float ll[3], len[3];
} pov_box;

#define POV_TREE_NONE UINT32_MAX

typedef struct pov_tree {
    pov_box *box;
    uint32_t *parent; /* POV_TREE_NONE for a root */
    bool *infinite;   /* the node is never box-tested (the scene tree's infinite nodes) */
    uint32_t n, cap;
} pov_tree;

/* Adds to tree the inner nodes that POV-Ray's Build_BBox_Tree makes over the faces
 * recs[0..n) (POV_TRI_F32 records; their leaf boxes by core__pov_tri_leaf_box), and sets
 * up[i] to the node holding face i. BO_ERR_NOMEM. */
bo_status core__pov_tree_add_mesh(pov_tree *tree, const pov_tri *recs, uint32_t n,
                                  uint32_t *up /* out */, bo_error *err);

/* The scene-level tree over the objects (rule 3.6.4): box[i] the world box of object i,
 * infinite[i] POV-Ray's infinite flag (box volume, in float, above 2e10). The finite ones
 * go through Build_BBox_Tree in order; the infinite ones into one node under the root,
 * which is then never tested either. Sets up[i] to the node holding object i. Adds to an
 * empty tree. BO_ERR_NOMEM. */
bo_status core__pov_tree_build_scene(pov_tree *tree, const pov_box *box, const bool *infinite,
                                     uint32_t n, uint32_t *up /* out */, bo_error *err);

/* Whether node and each of its ancestors pass core__pov_box_entered (infinite nodes
 * pass untested): POV-Ray's walk reaches the faces or objects below node. */
bool core__pov_tree_reaches(const pov_tree *tree, uint32_t node, const pov_rayinfo *ri);

/* Frees the nodes; the tree is then empty. */
void core__pov_tree_release(pov_tree *tree);

/* A world ray taken into a mesh's object space as Mesh::Intersect does (rule 3.4.1):
 * MInvTransPoint and MInvTransDirection with `inverse` (POV-Ray's TRANSFORM inverse, row
 * vectors, each sum left to right), then the direction scaled by 1.0/len. inverse NULL
 * means the object has no transform (POV-Ray's Trans == NULL): the ray is copied and
 * len is 1.0. Bit-faithful only when inverse is the one POV-Ray composes (rule 3.4.2),
 * not a numerical inverse of the forward matrix. Outputs may not alias inputs. */
void core__pov_ray_to_object(const mat4 *inverse, const double org[3], const double dir[3],
                             double obj_org[3] /* out */, double obj_dir[3] /* out */,
                             double *len /* out */);

/* The interpolated, unnormalized smooth normal at ip (object space for mesh faces, world
 * space for a plain smooth_triangle), as Smooth_Mesh_Normal / SmoothTriangle::Normal:
 * u = (ip - P1).perp; u < 1e-10 gives N1, else
 * v = ((ip - P1)[v_axis] / u + P1[v_axis] - P2[v_axis]) / (P3[v_axis] - P2[v_axis]) and
 * N1 + u (N2 - N1 + v (N3 - N2)). N1, N2, N3 are in POV-Ray's order: the scene normals
 * of corners t->corner[0], [1], [2] (as double; mesh normals are floats). The caller
 * applies MTransNormal for a transformed mesh, then normalizes. */
void core__pov_tri_smooth_normal(const pov_tri *t, const double n1[3], const double n2[3],
                                 const double n3[3], const double ip[3], double out[3] /* out */);

#endif
