/* What the generator files share (pov_generate.c dispatches to one function per kind):
 * the state of one generation and the helpers every kind uses. Private to the jobs
 * module. */
#ifndef JOBS_POV_GEN_INTERNAL_H
#define JOBS_POV_GEN_INTERNAL_H

#include "core/status.h"
#include "pov_gen_mesh.h"
#include "pov_write.h"

#include <stdint.h>
#include <stdio.h>

#define POV_GEN_PI 3.14159265358979323846

/* The state of one generation: the stream, the random sequence, the size, and the mesh
 * being built (emptied after each mesh2 is written). */
typedef struct pov__gen_ctx {
    FILE *f;
    pov__rng rng;
    uint64_t seed;
    uint32_t size;
    pov__gen_mesh m;
} pov__gen_ctx;

/* Writes the mesh built so far as a mesh2 (preceded by "#declare <declare> =" when not
 * NULL) and empties it; BO_ERR_NOMEM when building it failed. */
bo_status pov__gen_flush(pov__gen_ctx *g, const char *declare, const pov__texture *tex,
                         const char *modifiers, bo_error *err);

/* A regular octahedron around `centre` with corner distance r: 6 vertices, 8 triangles. */
void pov__gen_octahedron(pov__gen_mesh *m, const double centre[3], double r);

/* A random texture: colour in [0.15, 0.95], ambient, diffuse, and now and then phong,
 * specular and brilliance. */
pov__texture pov__gen_random_texture(pov__rng *rng);

/* The kinds that live in their own files (pov_gen_<kind>.c). */
bo_status pov__gen_contact(pov__gen_ctx *g, bo_error *err);
bo_status pov__gen_nearlight(pov__gen_ctx *g, bo_error *err);
bo_status pov__gen_sharedvert(pov__gen_ctx *g, bo_error *err);
bo_status pov__gen_scaledclose(pov__gen_ctx *g, bo_error *err);
bo_status pov__gen_coplanarcolor(pov__gen_ctx *g, bo_error *err);
bo_status pov__gen_smoothnormals(pov__gen_ctx *g, bo_error *err);
bo_status pov__gen_distant(pov__gen_ctx *g, bo_error *err);
bo_status pov__gen_deepunion(pov__gen_ctx *g, bo_error *err);
bo_status pov__gen_random(pov__gen_ctx *g, bo_error *err);
/* Triangles of the random scene for this seed and size (it replays the seed's plan). */
uint64_t pov__gen_random_triangles(uint64_t seed, uint32_t size);

#endif
