/* A mesh as a POV-Ray 3.7 scene: the header, a perspective camera framing the mesh's
 * bounding box, one light, a background, and the mesh as one mesh2 with a default
 * texture (optionally with area-weighted vertex normals). What `bvhopt convert` writes.
 * Private to the jobs module. */
#ifndef JOBS_POV_CONVERT_H
#define JOBS_POV_CONVERT_H

#include "core/aabb.h"
#include "core/mesh.h"
#include "core/status.h"

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

typedef struct pov__convert_options {
    bool normals;            /* write normal_vectors (smooth shading) */
    uint32_t width, height;  /* the image the camera is framed for: right x*width/height */
    const char *source_name; /* for the comment at the top; NULL for none */
} pov__convert_options;

/* No normals, 640 x 480, no source name. */
void pov__convert_options_defaults(pov__convert_options *o);

/* The camera and light that frame a box. */
typedef struct pov__framing {
    double location[3];
    double look_at[3]; /* the box centre */
    double angle;      /* horizontal field of view, degrees */
    double light[3];
} pov__framing;

/* Frames `box` for a width x height image: the camera looks at the box centre from
 * 3 r along the fixed diagonal <1, 1, -1> (r = half the box diagonal; 1 for a box
 * that is a point), so it is outside the box's bounding sphere, and the angle makes
 * that sphere, hence the box, fit both ways with a 5% margin. The light sits at 4 r
 * from the centre towards <-1, 2, -1.5> (up, left, in front). */
void pov__frame_box(const aabb *box, uint32_t width, uint32_t height, pov__framing *out /* out */);

typedef struct pov__convert_stats {
    uint32_t n_triangles;
    uint32_t n_vertices;       /* written: after welding */
    uint32_t n_input_vertices; /* the mesh's */
} pov__convert_stats;

/* Writes the scene for m to f (not checked: the caller checks the stream). Vertices are
 * welded (job__mesh_weld: the triangles keep their corner values exactly), so the
 * scene's triangles read back as the mesh's. stats may be NULL. BO_ERR_NOMEM. */
bo_status pov__write_mesh_scene(FILE *f, const mesh *m, const pov__convert_options *o,
                                pov__convert_stats *stats, bo_error *err);

#endif
