/* Generators of stiff and extreme POV-Ray scenes, for testing builders, the optimizer and
 * the renderers against POV-Ray. Every scene starts with "#version 3.7;" and
 * "global_settings { assumed_gamma 1.0 }", has a camera and at least one light, and is
 * the same for the same kind, seed and size. The kinds (size is the detail knob):
 * - room:     a small detailed object (a bumpy sphere, size segments, radius 1) in a
 *             huge room (a box 10^4 across): 12 + 2 size (size - 1) triangles;
 * - far:      a terrain patch of size x size cells and four instanced octahedra, all
 *             at 10^5 from the origin (<60000, 0, 80000>): 2 size^2 + 32 triangles;
 * - slivers:  size needle triangles of height 1e-5 times their length, at random:
 *             size triangles;
 * - coplanar: size random triangles in the plane y = 0, overlapping, every fourth an
 *             exact copy of the one before: size triangles;
 * - hairball: size random thin strands (width 2e-3) in a unit ball: size triangles;
 * - axis:     an axis-aligned corridor along +z of size segments with an axis-aligned
 *             box in each, camera and light on the z axis: 20 size triangles;
 * - far6:     far at 10^6 (<600000, 0, 800000>; float steps of 1/16): 2 size^2 + 32;
 * - contact:  size objects (boxes and octahedra, 2-8 mm, alternating) resting on or
 *             hovering 0.1-1 mm above a 6 cm ground mesh of 4 x 4 cells, lit from 3-15
 *             degrees above the horizon: 32 + 12 ceil(size / 2) + 8 floor(size / 2);
 * - nearlight: a ground grid of size x size cells and a box, one normal light and four
 *             lights on or 1e-4..1e-2 off their faces: 2 size^2 + 12;
 * - sharedvert: a grid of size x size cells, a fan of 2 size triangles and a back wall,
 *             with every vertex (and the grid's edges) on a pixel-centre ray at
 *             320 x 240: 2 size^2 + 4 size + 2;
 * - scaledclose: a unit grid of size x size cells scaled by 10^4..10^6, the camera
 *             0.01-0.1 above it, and a small box on it: 2 size^2 + 12;
 * - coplanarcolor: size quads in one plane, each its own object and colour, every
 *             third an exact copy of the one before, some placed by transforms: 2 size;
 * - smoothnormals: a mesh of smooth_triangles and a mesh2 with normal_vectors, each
 *             size x size cells, with zero, flipped and plane-straddling normals among
 *             the true ones: 4 size^2;
 * - distant:  walls of size x size cells just inside and beyond 10^7 from the camera, one
 *             crossing it, and two scaled meshes whose object-space depth crosses 10^7
 *             while the world depth does not and the reverse, plus an octahedron near
 *             the camera: 10 size^2 + 8;
 * - deepunion: unions nested size deep, each with a transform and an octahedron, the
 *             innermost with a second one: 8 size + 8;
 * - random:   a random mix (1-4 meshes: bumpy spheres, boxes, terrains, strands, their
 *             detail from size) instanced with random transforms, 1-3 lights, random
 *             finishes and camera: the count depends on the seed (pov__gen_triangles).
 * Private to the jobs module. */
#ifndef JOBS_POV_GENERATE_H
#define JOBS_POV_GENERATE_H

#include "core/status.h"

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

typedef enum pov__gen_kind {
    POV_GEN_ROOM,
    POV_GEN_FAR,
    POV_GEN_SLIVERS,
    POV_GEN_COPLANAR,
    POV_GEN_HAIRBALL,
    POV_GEN_AXIS,
    POV_GEN_FAR6,
    POV_GEN_CONTACT,
    POV_GEN_NEARLIGHT,
    POV_GEN_SHAREDVERT,
    POV_GEN_SCALEDCLOSE,
    POV_GEN_COPLANARCOLOR,
    POV_GEN_SMOOTHNORMALS,
    POV_GEN_DISTANT,
    POV_GEN_DEEPUNION,
    POV_GEN_RANDOM,
    POV_GEN_COUNT
} pov__gen_kind;

/* "room", ... to a kind; false for an unknown name. */
bool pov__gen_kind_parse(const char *name, pov__gen_kind *out /* out */);
const char *pov__gen_kind_name(pov__gen_kind kind);

/* The sizes a kind accepts, and its default. */
void pov__gen_size_range(pov__gen_kind kind, uint32_t *min_size /* out */,
                         uint32_t *max_size /* out */, uint32_t *default_size /* out */);

/* Triangles in the scene of `kind` at `seed` and `size` (the formulas above; only random
 * depends on the seed). */
uint64_t pov__gen_triangles(pov__gen_kind kind, uint64_t seed, uint32_t size);

/* Writes the scene to f (the stream is not checked: the caller checks it). BO_ERR_INVALID_ARG
 * for a size out of range, BO_ERR_NOMEM. */
bo_status pov__generate(FILE *f, pov__gen_kind kind, uint64_t seed, uint32_t size, bo_error *err);

#endif
